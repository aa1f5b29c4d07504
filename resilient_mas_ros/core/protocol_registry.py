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
The one registry of protocol classes, and the truths their fault estimates are judged against.

A protocol class (:class:`.protocols.LinearProtocol`) states its ``name``, what its shared
vector means (``shared_meaning``: neighbors refuse a mismatch), the fault estimates it
publishes (``estimates``), which true signal each tracks (``truths``) and the fault channels the
H-infinity bound certifies (``hinf_channels``); :func:`register_protocol` checks those and adds
it. :data:`PROTOCOLS` and :data:`SHARED_MEANING` are live views of the registry.
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any, Dict, Optional, Tuple, TypeVar

import numpy as np

P = TypeVar('P', bound=type)
_REGISTRY: Dict[str, Any] = {}


def register_protocol(cls: P) -> P:
    """Class decorator: add a protocol class to the registry (its ``name`` must be new)."""
    c: Any = cls   # a protocol class: its attributes are checked here
    for attr in ('name', 'shared_meaning'):
        if not isinstance(getattr(cls, attr, None), str) or not getattr(cls, attr):
            raise TypeError(f'protocol class {cls.__name__} needs a non-empty {attr!r}')
    bad = sorted(set(c.truths) - set(c.estimates.values()))
    if bad:
        raise TypeError(f'protocol class {cls.__name__}: truths of unknown estimates {bad}')
    for label, expr in c.truths.items():
        words = expr.split()
        if not 1 <= len(words) <= 2 or words[-1] not in TRUTH_SIGNALS:
            raise TypeError(f'protocol class {cls.__name__}: truth of {label} must be '
                            f"'delta_s', 'delta_a' or 'M delta_s' / 'M delta_a', got {expr!r}")
    if not set(c.hinf_channels) <= {'sensor', 'actuator'}:
        raise TypeError(f'protocol class {cls.__name__}: hinf_channels must name sensor and/or '
                        f'actuator, got {c.hinf_channels}')
    if c.name in _REGISTRY and _REGISTRY[c.name] is not cls:
        raise ValueError(f'protocol {c.name!r} is registered already '
                         f'({_REGISTRY[c.name].__name__})')
    _REGISTRY[c.name] = cls
    return cls


def unregister_protocol(name: str) -> None:
    """Remove a protocol from the registry (for protocols registered at test time)."""
    _REGISTRY.pop(name, None)


def protocol_class(name: str) -> Any:
    """
    Return the registered class of protocol ``name``.

    ValueError naming the choices otherwise.
    """
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f'unknown protocol {name!r}; choose one of {tuple(_REGISTRY)}') \
            from None


def certifiable_protocols() -> Tuple[str, ...]:
    """Names of the registered protocols the H-infinity bound certifies (``hinf_channels``)."""
    return tuple(name for name, cls in _REGISTRY.items() if cls.hinf_channels)


def registered_class(name: Any) -> Optional[Any]:
    """Return the class of protocol ``name``, or None when no protocol of that name is known."""
    return _REGISTRY.get(name) if isinstance(name, str) else None


#: the fault signals a truth names (the applied sensor and actuator faults of eqs. 3, 4)
TRUTH_SIGNALS = ('delta_s', 'delta_a')


def true_signal(expr: str, delta_s: np.ndarray, delta_a: np.ndarray,
                matrices: Mapping[str, Optional[np.ndarray]]) -> Optional[np.ndarray]:
    """
    Evaluate a protocol class's truth (``truths``) on recorded faults, shapes (N, T, dim).

    ``'delta_s'`` / ``'delta_a'`` are the faults themselves; ``'M delta_s'`` multiplies each
    sample by ``matrices['M']``. None when ``M`` is missing or its columns do not match.
    """
    words = expr.split()
    signal = delta_s if words[-1] == 'delta_s' else delta_a
    if len(words) == 1:
        return signal
    M = matrices.get(words[0])
    if M is None or M.ndim != 2 or M.shape[1] != signal.shape[-1]:
        return None
    return np.einsum('ij,atj->ati', M, signal)


class _Names(Sequence):
    """Live tuple-like view of the registered protocol names, in registration order."""

    def __getitem__(self, i):
        return tuple(_REGISTRY)[i]

    def __len__(self) -> int:
        return len(_REGISTRY)

    def __contains__(self, name) -> bool:
        return isinstance(name, str) and name in _REGISTRY

    def __repr__(self) -> str:
        return repr(tuple(_REGISTRY))


class _Meanings(Mapping):
    """Live view ``{protocol name: shared_meaning}`` of the registry."""

    def __getitem__(self, name: str) -> str:
        return _REGISTRY[name].shared_meaning

    def __iter__(self) -> Iterator:
        return iter(_REGISTRY)

    def __len__(self) -> int:
        return len(_REGISTRY)


#: the registered protocol names (a live view: a protocol registered later is in it)
PROTOCOLS: Sequence = _Names()
#: what each protocol's shared vector s_i is, so that neighbors can refuse a mismatch
SHARED_MEANING: Mapping = _Meanings()
