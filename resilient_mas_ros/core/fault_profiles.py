# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The fault profiles (paper eqs. 3, 4): one class each, in a registry, as the protocols are.

A profile gives a fault's contribution ``delta(t, y)`` on the selected components of a channel
(:class:`~.faults.Fault`, :mod:`.faults`).

Profiles (classes registered in :data:`PROFILES`; parameters in brackets, times in scenario
seconds):

* ``bias`` [value]: constant offset.
* ``step`` [value]: a step of height ``value`` at the onset (same shape as ``bias``; named for
  what a user means).
* ``ramp`` [slope, offset=0]: ``offset + slope (t - t0)`` (drift).
* ``sinusoid`` [amplitude, frequency (rad/s) = 1, phase (rad) = 0, offset = 0, relative = False]:
  ``offset + amplitude sin(frequency * t' + phase)`` with ``t' = t - t0`` if relative else ``t``
  (the paper's ``0.5 sin(t)`` from t = 0 is ``relative: false`` or onset 0).
* ``stuck`` []: the channel holds the value it had at onset: ``delta = y(t0) - y(t)``.
* ``loss_of_effectiveness`` [effectiveness in [0, 1]]: ``y -> effectiveness * y``,
  i.e. ``delta = (effectiveness - 1) y``.
* ``noise`` [std, mean = 0, seed]: Gaussian, one draw per component per evaluation from
  ``numpy.random.default_rng(seed)``; deterministic when evaluated once per step. (A scenario
  entry for several agents gives each agent its own seed, see :func:`.faults.agent_noise_seed`.)
* ``samples`` [times, values]: a signal given by samples, linear between them and held
  beyond the last: ``times`` (s after the onset, increasing), ``values`` one row per time
  (one number per selected component, or one number for all). Used by ``certify`` for its
  worst-case input; any measured fault signal can be played this way.

``value``, ``slope``, ``amplitude``, ``offset``, ``std`` and ``mean`` may be scalars (same on
every selected component) or one number per selected component.
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
import math
from typing import Any, Dict, Optional, Tuple, TypeVar

import numpy as np

from .errors import ResilientMasError

#: a :class:`~.faults.Fault` (its module imports this one: no import back, not even for types)
Fault = Any

# Physically sane bounds: a fault parameter (value, slope, amplitude, frequency, std, ...) of
# magnitude up to FAULT_VALUE_LIMIT (a scenario may set another with limits.fault_value), times
# (onset, duration) up to TIME_LIMIT seconds. Beyond them a run only overflows.
FAULT_VALUE_LIMIT = 1e6
TIME_LIMIT = 1e9


class FaultSpecError(ResilientMasError, ValueError):
    """A fault specification is invalid; the message says which field and why."""


class FaultProfile:
    """
    Base of the fault profiles: a subclass is one profile, added with :func:`register_profile`.

    Class attributes: ``name`` (scenario files, commands, ``inject --profile``), ``required``
    (parameter names), ``optional`` (``{name: default}``), ``per_component`` (parameters that
    may be one number per selected component instead of one for all) and ``time_only`` (the
    contribution depends on t alone: no signal, no state; the batched engine then evaluates it
    once per group through :meth:`series`) and ``seeded`` (random: it has an integer ``seed``
    parameter; each agent of a scenario entry draws its own stream from it unless the entry is
    ``shared``, and a sweep's seed re-seeds it). Two more let the batched engine's compiled
    loop take a fault that is not ``time_only``: ``stream`` (one term of a fixed sequence per
    evaluation, independent of the signal and of t, such as a seeded generator's draws:
    :meth:`draws` gives the next terms ahead) and ``gain`` (``delta = gain * y`` on the
    components, ``gain`` from the parameters alone: :meth:`gain_of`).

    :meth:`value` is the contribution; :meth:`parse` and :meth:`check` validate parameters
    (numbers within the limit by default). Per-fault state (a held value, a generator) lives in
    ``fault.state``.
    """

    name: str = ''
    required: Tuple[str, ...] = ()
    optional: Mapping[str, Any] = {}
    per_component: Tuple[str, ...] = ()
    time_only: bool = True
    seeded: bool = False
    stream: bool = False
    gain: bool = False

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Contribution on ``fault.components`` at time t: a number or an array of that length."""
        raise NotImplementedError

    @classmethod
    def series(cls, fault: Fault, t: np.ndarray) -> np.ndarray:
        """
        Contribution at every time of ``t``: shape (T,) or (T, len(components)).

        Only called when ``time_only``. This default evaluates :meth:`value` at each time (exact
        by construction); a profile may override it with array operations giving the same floats.
        """
        return np.array([np.broadcast_to(cls.value(fault, float(ti), None),
                                         (len(fault.components),)) for ti in t], dtype=float)

    @classmethod
    def draws(cls, fault: Fault, count: int) -> np.ndarray:
        """
        Return the next ``count`` contributions, (count, len(components)); ``stream`` only.

        Equal, float for float, to ``count`` calls of :meth:`value` (it advances the same
        state): a run that evaluates the fault once per step in its active window can draw them
        all before the loop.
        """
        raise NotImplementedError

    @staticmethod
    def gain_of(fault: Fault) -> Any:
        """Return ``g`` of ``delta = g * y[components]`` (a number or one per component)."""
        raise NotImplementedError

    @classmethod
    def parse(cls, key: str, v: Any, ncomp: int, where: str, limit: float) -> Any:
        """Validate parameter ``key`` (value ``v``) for ``ncomp`` selected components."""
        if key in cls.per_component and isinstance(v, (list, tuple)):
            if len(v) != ncomp:
                raise FaultSpecError(f'{where}{key} has {len(v)} entries but {ncomp} '
                                     'components are selected')
            return np.array([number(key, x, where, limit) for x in v])
        return number(key, v, where, limit)

    @classmethod
    def check(cls, params: Dict[str, Any], ncomp: int, where: str) -> Dict[str, Any]:
        """Check the parameters together (after :meth:`parse`); return them, maybe reshaped."""
        return params


_PROFILE_REGISTRY: Dict[str, 'type[FaultProfile]'] = {}
F = TypeVar('F', bound='type[FaultProfile]')


def register_profile(cls: F) -> F:
    """Class decorator: add a fault profile to the registry (its ``name`` must be new)."""
    if not isinstance(cls.name, str) or not cls.name:
        raise TypeError(f'fault profile class {cls.__name__} needs a non-empty name')
    known = _PROFILE_REGISTRY.get(cls.name)
    if known is not None and known is not cls:
        raise ValueError(f'fault profile {cls.name!r} is registered already ({known.__name__})')
    _PROFILE_REGISTRY[cls.name] = cls
    return cls


def unregister_profile(name: str) -> None:
    """Remove a fault profile from the registry (for profiles registered at test time)."""
    _PROFILE_REGISTRY.pop(name, None)


class _Profiles(Mapping):
    """Live view ``{profile name: profile class}`` of the registry, in registration order."""

    def __getitem__(self, name: str) -> 'type[FaultProfile]':
        return _PROFILE_REGISTRY[name]

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(_PROFILE_REGISTRY))

    def __len__(self) -> int:
        return len(_PROFILE_REGISTRY)

    def __repr__(self) -> str:
        return repr(tuple(_PROFILE_REGISTRY))


#: the registered fault profiles, ``{name: class}`` (a live view: one registered later is in it)
PROFILES: Mapping[str, 'type[FaultProfile]'] = _Profiles()


def is_seeded(profile: Any) -> bool:
    """Return True when ``profile`` names a registered random profile (``seeded``)."""
    kind = _PROFILE_REGISTRY.get(profile) if isinstance(profile, str) else None
    return kind is not None and kind.seeded


@register_profile
class Bias(FaultProfile):
    """Constant offset ``value``."""

    name = 'bias'
    required = ('value',)
    per_component = ('value',)

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return ``value``."""
        return fault.params['value']

    @classmethod
    def series(cls, fault: Fault, t: np.ndarray) -> np.ndarray:
        """Return ``value`` at every time."""
        v = fault.params['value']
        return np.broadcast_to(np.asarray(v, dtype=float), (len(t),) + np.shape(v))


@register_profile
class Step(Bias):
    """A step of height ``value`` at the onset (a bias, named for what a user means)."""

    name = 'step'


@register_profile
class Ramp(FaultProfile):
    """Drift ``offset + slope (t - t0)``."""

    name = 'ramp'
    required = ('slope',)
    optional = {'offset': 0.0}
    per_component = ('slope', 'offset')

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return ``offset + slope (t - t0)``."""
        p = fault.params
        return p['offset'] + p['slope'] * (t - fault.onset)

    @classmethod
    def series(cls, fault: Fault, t: np.ndarray) -> np.ndarray:
        """Return the ramp at every time."""
        p = fault.params
        return p['offset'] + np.multiply.outer(t - fault.onset, p['slope'])


@register_profile
class Sinusoid(FaultProfile):
    """``offset + amplitude sin(frequency t' + phase)``, t' = t - t0 if relative else t."""

    name = 'sinusoid'
    required = ('amplitude',)
    optional = {'frequency': 1.0, 'phase': 0.0, 'offset': 0.0, 'relative': False}
    per_component = ('amplitude', 'offset')

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return the sinusoid at t."""
        p = fault.params
        tt = t - fault.onset if p['relative'] else t
        return p['offset'] + p['amplitude'] * math.sin(p['frequency'] * tt + p['phase'])

    @classmethod
    def series(cls, fault: Fault, t: np.ndarray) -> np.ndarray:
        """Return the sinusoid at every time (``sin`` from numpy)."""
        p = fault.params
        tt = t - fault.onset if p['relative'] else t
        return p['offset'] + np.multiply.outer(np.sin(p['frequency'] * tt + p['phase']),
                                               p['amplitude'])

    @classmethod
    def parse(cls, key: str, v: Any, ncomp: int, where: str, limit: float) -> Any:
        """Check ``relative`` (a boolean) and the numbers."""
        if key == 'relative':
            if not isinstance(v, bool):
                raise FaultSpecError(f'{where}relative must be true or false, got {v!r}')
            return v
        return super().parse(key, v, ncomp, where, limit)


@register_profile
class Stuck(FaultProfile):
    """The channel holds the value it had at the onset: ``delta = y(t0) - y(t)``."""

    name = 'stuck'
    time_only = False

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return ``y(t0) - y(t)`` (``y(t0)`` is held from the first evaluation on)."""
        assert y is not None, 'a stuck fault depends on the signal'
        held = fault.state.get('held')
        if held is None:
            held = fault.state['held'] = np.array(y[fault.idx], dtype=float)
        return held - y[fault.idx]


@register_profile
class LossOfEffectiveness(FaultProfile):
    """``y -> effectiveness * y``, i.e. ``delta = (effectiveness - 1) y``."""

    name = 'loss_of_effectiveness'
    required = ('effectiveness',)
    per_component = ('effectiveness',)
    time_only = False
    gain = True

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return ``(effectiveness - 1) y``."""
        assert y is not None, 'a loss of effectiveness depends on the signal'
        return LossOfEffectiveness.gain_of(fault) * y[fault.idx]

    @staticmethod
    def gain_of(fault: Fault) -> Any:
        """Return ``effectiveness - 1``."""
        return fault.params['effectiveness'] - 1.0

    @classmethod
    def check(cls, params: Dict[str, Any], ncomp: int, where: str) -> Dict[str, Any]:
        """Check that the effectiveness lies in [0, 1]."""
        e = np.asarray(params['effectiveness'])
        if np.any(e < 0) or np.any(e > 1):
            raise FaultSpecError(f'{where}effectiveness must lie in [0, 1], got {e.tolist()}')
        return params


@register_profile
class Noise(FaultProfile):
    """Gaussian ``mean + std N(0, 1)``, one draw per component per evaluation."""

    name = 'noise'
    required = ('std',)
    optional = {'mean': 0.0, 'seed': 0}
    per_component = ('std', 'mean')
    time_only = False
    seeded = True
    stream = True

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return the next draw of the fault's generator (``default_rng(seed)``)."""
        p = fault.params
        return p['mean'] + p['std'] * Noise._generator(fault).standard_normal(len(fault.idx))

    @classmethod
    def draws(cls, fault: Fault, count: int) -> np.ndarray:
        """
        Return the next ``count`` draws, one row each.

        A generator's standard normals come out the same whether drawn one row at a time or
        ``count`` rows at once (tested), so the rows equal ``count`` calls of :meth:`value`.
        """
        p = fault.params
        return p['mean'] + p['std'] * cls._generator(fault).standard_normal(
            (count, len(fault.idx)))

    @staticmethod
    def _generator(fault: Fault) -> np.random.Generator:
        rng = fault.state.get('rng')
        if rng is None:
            rng = fault.state['rng'] = np.random.default_rng(int(fault.params['seed']))
        return rng

    @classmethod
    def parse(cls, key: str, v: Any, ncomp: int, where: str, limit: float) -> Any:
        """Check ``seed`` (a non-negative integer) and the numbers."""
        if key == 'seed':
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise FaultSpecError(f'{where}seed must be a non-negative integer, got {v!r}')
            return v
        return super().parse(key, v, ncomp, where, limit)

    @classmethod
    def check(cls, params: Dict[str, Any], ncomp: int, where: str) -> Dict[str, Any]:
        """Check ``std`` >= 0."""
        if np.any(np.asarray(params['std']) < 0):
            raise FaultSpecError(f'{where}std must be >= 0')
        return params


@register_profile
class Samples(FaultProfile):
    """A sampled signal: linear between ``times`` (s after the onset), held beyond the last."""

    name = 'samples'
    required = ('times', 'values')

    @staticmethod
    def value(fault: Fault, t: float, y: Optional[np.ndarray]) -> Any:
        """Return the interpolated sample at t."""
        tt, vv = fault.params['times'], fault.params['values']
        s = t - fault.onset
        k = int(np.searchsorted(tt, s, side='right'))
        if k == 0:
            return vv[0]
        if k == tt.size:
            return vv[-1]
        a = (s - tt[k - 1]) / (tt[k] - tt[k - 1])
        return (1.0 - a) * vv[k - 1] + a * vv[k]

    @classmethod
    def series(cls, fault: Fault, t: np.ndarray) -> np.ndarray:
        """Return the interpolated samples at every time."""
        tt, vv = fault.params['times'], fault.params['values']
        s = t - fault.onset
        k = np.searchsorted(tt, s, side='right')
        inner = (k > 0) & (k < tt.size)
        v = np.where((k == 0)[:, None], vv[0], vv[-1])
        ki = k[inner]
        a = (s[inner] - tt[ki - 1]) / (tt[ki] - tt[ki - 1])
        v[inner] = (1.0 - a)[:, None] * vv[ki - 1] + a[:, None] * vv[ki]
        return v

    @classmethod
    def parse(cls, key: str, v: Any, ncomp: int, where: str, limit: float) -> Any:
        """Check ``times`` (increasing from 0) and ``values`` (one row per time)."""
        try:
            a = np.array(v, dtype=float)
        except (TypeError, ValueError):
            raise FaultSpecError(f'{where}{key} must be a list of numbers') from None
        if not a.size or not np.all(np.isfinite(a)):
            raise FaultSpecError(f'{where}{key} must be a non-empty list of finite numbers')
        if key == 'values' and np.max(np.abs(a)) > limit:
            raise FaultSpecError(f'{where}values must not exceed {limit:g} in magnitude')
        if key == 'times':
            if a.ndim != 1 or a[0] < 0 or np.any(np.diff(a) <= 0):
                raise FaultSpecError(f'{where}times must be >= 0 and strictly increasing')
            return a
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2 or a.shape[1] not in (1, ncomp):
            raise FaultSpecError(f'{where}values rows must have 1 or {ncomp} entries (one per '
                                 'selected component)')
        return a

    @classmethod
    def check(cls, params: Dict[str, Any], ncomp: int, where: str) -> Dict[str, Any]:
        """Check as many rows as times; spread one column to every component."""
        tt, vv = params['times'], params['values']
        if vv.shape[0] != tt.size:
            raise FaultSpecError(f'{where}values has {vv.shape[0]} rows but times has '
                                 f'{tt.size} entries')
        if vv.shape[1] == 1 and ncomp > 1:
            params['values'] = np.repeat(vv, ncomp, axis=1)
        return params


def number(name: str, v: Any, where: str, limit: float = TIME_LIMIT) -> float:
    """Return ``v`` as a finite float within ``limit`` in magnitude; FaultSpecError otherwise."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise FaultSpecError(f'{where}{name} must be a number, got {v!r}')
    try:
        f = float(v)
    except OverflowError:
        raise FaultSpecError(f'{where}{name} must be at most {limit:g} in magnitude') from None
    if not math.isfinite(f):
        raise FaultSpecError(f'{where}{name} must be finite, got {v!r}')
    if abs(f) > limit:
        raise FaultSpecError(f'{where}{name} must be at most {limit:g} in magnitude, got {f:g}')
    return f
