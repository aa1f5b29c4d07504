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
Sensor and actuator fault profiles (paper eqs. 3, 4).

A channel signal ``y`` (the true state x_i for the sensor channel, the commanded input u_i for
the actuator channel) reaches its destination as ``y + delta(t, y)``. Each :class:`Fault`
contributes to chosen components from its onset ``t0`` until ``t0 + duration`` (forever when
``duration`` is None); the channel's fault is the sum of its faults' contributions.

The profiles (``bias``, ``step``, ``ramp``, ``sinusoid``, ``stuck``,
``loss_of_effectiveness``, ``noise``, ``samples``) and their registry live in
:mod:`.fault_profiles`; :func:`make_fault` validates a fault dict against them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
import math

from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .fault_profiles import FAULT_VALUE_LIMIT, FaultSpecError, number, PROFILES

CHANNELS = ('sensor', 'actuator')


@dataclass
class Fault:
    """
    One fault on one channel of one agent.

    Attributes
    ----------
    profile : str
        A registered profile's name (:data:`PROFILES`).
    components : tuple of int
        0-based indices into the channel vector.
    params : dict
        Profile parameters (per-component ones as float arrays of len(components)).
    onset : float
    duration : float or None
    state : dict
        The profile's memory (a held value, a generator), kept while the fault lives.

    """

    profile: str
    components: tuple
    params: dict
    onset: float = 0.0
    duration: Optional[float] = None
    dim: Optional[int] = None
    state: Dict[str, Any] = field(default_factory=dict, repr=False)
    idx: Any = field(default=None, repr=False)

    def __post_init__(self):
        self.kind = PROFILES[self.profile]
        self.components = tuple(int(c) for c in self.components)
        self.idx = np.array(self.components, dtype=np.intp)
        #: end of the active interval [onset, end) in scenario seconds (inf: forever)
        self.end = math.inf if self.duration is None else self.onset + self.duration
        dim = self.dim if self.dim is not None else int(self.idx.max()) + 1
        # scatter matrix: full vector = sel @ per-component values (cheaper than indexing)
        self._sel = np.zeros((dim, len(self.idx)))
        self._sel[self.idx, np.arange(len(self.idx))] = 1.0
        self._mask = self._sel.sum(axis=1)

    @property
    def time_only(self) -> bool:
        """Return True when the contribution depends on t alone (not on the signal, no state)."""
        return self.kind.time_only

    @property
    def ahead(self) -> bool:
        """Return True when :meth:`dense_series` can give the contribution before a run."""
        return self.kind.time_only or self.kind.stream

    def _active_mask(self, t: np.ndarray) -> np.ndarray:
        return (self.onset - 1e-12 <= t) & (t < self.end - 1e-12)

    def dense(self, t: float, y: np.ndarray) -> np.ndarray:
        """Contribution on the whole channel vector (shape (dim,)) at time t."""
        v = self.kind.value(self, t, y)
        if np.ndim(v) == 0:
            return v * self._mask
        return self._sel @ v

    def active(self, t: float) -> bool:
        """Return True when ``t`` lies in ``[onset, onset + duration)``."""
        return self.onset - 1e-12 <= t < self.end - 1e-12

    def value(self, t: float, y: np.ndarray) -> Any:
        """Contribution ``delta`` on ``self.components`` (array len(components)) at time t."""
        return self.kind.value(self, t, y)

    def dense_series(self, t: ArrayLike) -> np.ndarray:
        """
        Contribution on the whole channel vector at every time of ``t`` (shape (T,)).

        Only for :attr:`ahead` faults; returns (T, dim), zero outside the active window, with
        the same float operations as :meth:`dense` at each time (``sin`` from numpy). A
        ``stream`` fault (noise) draws its terms for the active times now, in their order, as
        evaluating it once at each of them would: call this instead of :meth:`dense`, once.
        """
        if not self.ahead:
            raise ValueError(f'{self.profile} depends on the signal: no series ahead of time')
        t = np.asarray(t, dtype=float)
        active = self._active_mask(t)
        if self.kind.stream:
            v = np.zeros((len(t), len(self.idx)))
            v[active] = self.kind.draws(self, int(np.count_nonzero(active)))
        else:
            v = np.asarray(self.kind.series(self, t), dtype=float)
        if v.ndim == 1:
            out = v[:, None] * self._mask
        else:
            out = v @ self._sel.T
        out[~active] = 0.0
        return out

    def gain_series(self, t: ArrayLike) -> np.ndarray:
        """
        ``g`` of ``delta = g * y`` on the whole channel vector at every time of ``t``: (T, dim).

        Only for ``gain`` profiles (loss of effectiveness); zero outside the active window and
        on the components the fault does not select.
        """
        if not self.kind.gain:
            raise ValueError(f'{self.profile} is not a gain on the signal')
        t = np.asarray(t, dtype=float)
        out = np.zeros((len(t), len(self._mask)))
        out[np.ix_(self._active_mask(t), self.idx)] = self.kind.gain_of(self)
        return out

    def to_dict(self) -> dict:
        """Return the specification as a plain dict (inverse of :func:`make_fault`)."""
        d = {'profile': self.profile, 'components': list(self.components),
             'onset': self.onset, 'duration': self.duration}
        for k, v in self.params.items():
            d[k] = v.tolist() if isinstance(v, np.ndarray) else v
        return d


def make_fault(spec: Any, dim: int, where: str = '',
               value_limit: Optional[float] = None) -> Fault:
    """
    Validate a fault dict and build a :class:`Fault`.

    ``spec`` keys: ``profile``, ``components`` (list of 0-based ints, or 'all'; default all),
    ``onset`` (default 0), ``duration`` (default None) and the profile's parameters.
    ``dim`` is the channel's dimension (n for sensor, m for actuator). Unknown keys are errors.
    Parameters must not exceed ``value_limit`` (default FAULT_VALUE_LIMIT) in magnitude.
    """
    limit = FAULT_VALUE_LIMIT if value_limit is None else value_limit
    if not isinstance(spec, dict):
        raise FaultSpecError(f'{where}a fault must be a mapping, got {type(spec).__name__}')
    prof = spec.get('profile')
    if not isinstance(prof, str) or prof not in PROFILES:
        raise FaultSpecError(f'{where}profile must be one of {sorted(PROFILES)}, got '
                             f'{prof!r}')
    kind = PROFILES[prof]
    req, opt = kind.required, kind.optional
    allowed = set(req) | set(opt) | {'profile', 'components', 'onset', 'duration'}
    extra = sorted(set(spec) - allowed)
    if extra:
        raise FaultSpecError(f'{where}unknown key(s) {extra} for profile {prof!r}; allowed: '
                             f'{sorted(allowed)}')
    comps = spec.get('components', 'all')
    if comps == 'all' or comps is None:
        comps = list(range(dim))
    if isinstance(comps, int) and not isinstance(comps, bool):
        comps = [comps]
    if not isinstance(comps, (list, tuple)) or not comps:
        raise FaultSpecError(f"{where}components must be 'all' or a non-empty list of indices")
    for k in comps:
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < dim:
            raise FaultSpecError(f'{where}component {k!r} out of range: the channel has {dim} '
                                 f'components (0..{dim - 1})')
    if len(set(comps)) != len(comps):
        raise FaultSpecError(f'{where}components has duplicates: {comps}')
    onset = number('onset', spec.get('onset', 0.0), where)
    if onset < 0:
        raise FaultSpecError(f'{where}onset must be >= 0, got {onset}')
    duration = spec.get('duration')
    if duration is not None:
        duration = number('duration', duration, where)
        if duration <= 0:
            raise FaultSpecError(f'{where}duration must be > 0 (or omitted), got {duration}')
    for k in req:
        if k not in spec:
            raise FaultSpecError(f'{where}profile {prof!r} needs parameter {k!r}')
    params = {k: kind.parse(k, spec.get(k, opt.get(k)), len(comps), where, limit)
              for k in list(req) + list(opt)}
    params = kind.check(params, len(comps), where)
    return Fault(prof, tuple(comps), params, onset, duration, dim)


def agent_noise_seed(seed: int, agent: int) -> int:
    """
    Return the seed of agent ``agent``'s own noise stream, derived from the entry's ``seed``.

    ``numpy.random.SeedSequence([seed, agent])``: distinct, independent streams per agent,
    identical in every process that reads the same scenario.
    """
    return int(np.random.SeedSequence([int(seed), int(agent)]).generate_state(1)[0])


def resolve_components(v: Any, names: Sequence[str], none_is_all: bool = False) -> Any:
    """
    Component names to 0-based indices: one name or index, a list of them, or ``'all'``.

    ``'all'`` (and None when ``none_is_all``) stays ``'all'``; indices pass through unchecked
    (their range is :func:`make_fault`'s to check). Raises FaultSpecError for anything else or
    an unknown name. ``names`` are the channel's component names (plant state or input names).
    """
    if v == 'all' or (v is None and none_is_all):
        return 'all'
    if isinstance(v, (str, int)) and not isinstance(v, bool):
        v = [v]
    if not isinstance(v, list):
        raise FaultSpecError("components must be 'all', a component name or index, or a list of "
                             f'them, got {v!r}')
    out = []
    for c in v:
        if isinstance(c, str):
            if c not in names:
                raise FaultSpecError(f'unknown component {c!r}; names are {list(names)}')
            out.append(names.index(c))
        else:
            out.append(c)
    return out


def replace_or_add(faults: Sequence[Any], new: Any,
                   components: Callable[[Any], Iterable[int]] = lambda f: f.components
                   ) -> List[Any]:
    """
    Return the rule of ``set``.

    ``faults`` without those on the same component set as ``new``, then ``new``. ``components(f)``
    gives a fault's components (Fault objects by default; pass ``lambda s: s['components']`` for
    spec dicts).
    """
    comps = set(components(new))
    return [f for f in faults if set(components(f)) != comps] + [new]


def json_key(spec: Mapping[str, Any]) -> str:
    """Canonical JSON text of a fault spec (for equality of specs)."""
    return json.dumps(spec, sort_keys=True)


class FaultChannel:
    """
    All faults of one channel of one agent; ``apply`` returns ``(y + delta, delta)``.

    ``set`` adds a fault or replaces the one on the same components; ``clear`` removes all.
    """

    def __init__(self, dim: int, faults: Iterable[Fault] = ()) -> None:
        self.dim = dim
        self.faults = list(faults)
        self._zero = np.zeros(dim)
        self._zero.setflags(write=False)

    def set(self, fault: Fault) -> None:  # public API name  # noqa: A003
        """Add ``fault``, replacing any existing fault with the same component set."""
        self.faults = replace_or_add(self.faults, fault)

    def clear(self) -> None:
        """Remove every fault of this channel."""
        self.faults = []

    def replace_all(self, specs: Iterable[Mapping[str, Any]]) -> None:
        """
        Make the channel hold exactly ``specs`` (validated dicts as ``Fault.to_dict``).

        A fault whose spec is unchanged keeps its object, so its state (the value a ``stuck``
        fault holds, a ``noise`` generator) survives an update of the set.
        """
        self.replace_faults([make_fault(spec, self.dim) for spec in specs])

    def replace_faults(self, faults: Iterable[Fault]) -> None:
        """
        Make the channel hold exactly ``faults`` (built :class:`Fault` objects).

        An unchanged fault keeps its old object and state, as in :meth:`replace_all`.
        """
        old = {json_key(f.to_dict()): f for f in self.faults}
        self.faults = [old.get(json_key(f.to_dict()), f) for f in faults]

    @property
    def time_only(self) -> bool:
        """Return True when every fault of the channel depends on t alone."""
        return all(f.time_only for f in self.faults)

    @property
    def ahead(self) -> bool:
        """Return True when :meth:`delta_series` can give every fault's delta before a run."""
        return all(f.ahead for f in self.faults)

    @property
    def linear(self) -> bool:
        """Return True when every fault is :attr:`Fault.ahead` or a gain on the signal."""
        return all(f.ahead or f.kind.gain for f in self.faults)

    def signature(self) -> str:
        """
        Hashable description of the faults.

        Equal signatures of fresh channels give equal :meth:`delta_series` (a stream's state
        starts from its seed); equal signatures + time_only = equal deltas at any time.
        """
        return json.dumps([f.to_dict() for f in self.faults], sort_keys=True)

    def delta_series(self, t: ArrayLike) -> np.ndarray:
        """
        ``delta`` of the :attr:`Fault.ahead` faults at every time of ``t`` (shape (T, dim)).

        Sums them in the order :meth:`apply` does, so each row equals apply's delta when
        :attr:`ahead` (gains, which need the signal, are :meth:`gain_series`). Draws a noise
        fault's terms: once per fresh channel.
        """
        t = np.asarray(t, dtype=float)
        delta = np.zeros((len(t), self.dim))
        for f in self.faults:
            if f.ahead:
                delta = delta + f.dense_series(t)
        return delta

    def gain_series(self, t: ArrayLike) -> Optional[np.ndarray]:
        """
        Return the gain faults' ``g`` (``delta = g * y``) summed at every time of ``t``: (T, dim).

        None when the channel has no gain fault.
        """
        gains = [f for f in self.faults if f.kind.gain]
        if not gains:
            return None
        t = np.asarray(t, dtype=float)
        g = np.zeros((len(t), self.dim))
        for f in gains:
            g = g + f.gain_series(t)
        return g

    def apply(self, t: float, y: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Corrupt ``y`` (shape (dim,)) at time t; returns ``(y + delta, delta)``."""
        if not self.faults:
            return np.array(y, dtype=float), self._zero
        delta = self._zero
        for f in self.faults:
            if f.onset - 1e-12 <= t < f.end - 1e-12:   # f.active(t), inlined: hot loop
                delta = delta + f.dense(t, y)
        return y + delta, delta
