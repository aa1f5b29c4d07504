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
Checks of the values of a scenario file, used by :mod:`.scenario`.

Each returns the value or raises ScenarioError naming the key and why (one short line).
"""
from __future__ import annotations

import math
from typing import Any, Tuple

import numpy as np

from .errors import ScenarioError

MAX_ABS = 1e9                    # any number in a scenario file (weights, gains, c, ...)
MAX_INITIAL_ABS = 1e6            # initial-state bounds and vectors


def mapping(d: Any, key: str) -> dict:
    """Return the mapping ``d`` ({} for None); ScenarioError naming ``key`` otherwise."""
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise ScenarioError(key, f'must be a mapping, got {type(d).__name__}')
    return d


def check_keys(d: dict, key: str, allowed: Any) -> None:
    """Refuse keys of ``d`` not in ``allowed`` (ScenarioError naming them and the allowed)."""
    extra = sorted(set(d) - set(allowed))
    if extra:
        raise ScenarioError(key, f'unknown key(s) {extra}; allowed: {sorted(allowed)}')


def short(v: Any, limit: int = 60) -> str:
    """Return the repr of ``v`` cut to ``limit`` characters (errors stay one short line)."""
    r = repr(v)
    return r if len(r) <= limit else r[:limit] + '...'


def number(v: Any, key: str, positive: bool = False, nonneg: bool = False,
           max_abs: float = MAX_ABS) -> float:
    """Return ``v`` as a finite float within ``max_abs`` (and > 0 / >= 0 when asked)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(key, f'must be a number, got {short(v)}')
    try:
        v = float(v)
    except OverflowError:
        raise ScenarioError(key, f'must be at most {max_abs:g} in magnitude, got an integer of '
                            f'{len(str(abs(v)))} digits') from None
    if not math.isfinite(v):
        raise ScenarioError(key, f'must be finite, got {v}')
    if abs(v) > max_abs:
        raise ScenarioError(key, f'must be at most {max_abs:g} in magnitude, got {v:g}')
    if positive and v <= 0:
        raise ScenarioError(key, f'must be > 0, got {v}')
    if nonneg and v < 0:
        raise ScenarioError(key, f'must be >= 0, got {v}')
    return v


def matrix(v: Any, key: str, shape: Tuple[int, int], spd: bool = False) -> np.ndarray:
    """Return a matrix from 'identity', a scalar (times identity), a list (diagonal) or rows."""
    r, c = shape
    M: np.ndarray
    if v == 'identity' or v is None:
        M = np.eye(r, c)
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        M = number(v, key) * np.eye(r, c)
    else:
        try:
            M = np.array(v, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ScenarioError(key, 'must be a matrix of finite numbers, a number or '
                                f'"identity", got {short(v)}') from None
        if M.ndim == 1 and r == c and M.shape == (r,):
            M = np.diag(M)
        if M.shape != (r, c):
            raise ScenarioError(key, f'must have shape {shape}, got {M.shape}')
    finite_bounded(M, key)
    if spd:
        if not np.allclose(M, M.T):
            raise ScenarioError(key, 'must be symmetric')
        if np.min(np.linalg.eigvalsh(0.5 * (M + M.T))) <= 0:
            raise ScenarioError(key, 'must be positive definite')
    return M


def finite_bounded(M: np.ndarray, key: str, max_abs: float = MAX_ABS) -> None:
    """Refuse non-finite entries and entries beyond ``max_abs`` in magnitude."""
    if not np.all(np.isfinite(M)):
        raise ScenarioError(key, 'entries must be finite')
    if M.size and np.max(np.abs(M)) > max_abs:
        raise ScenarioError(key, f'entries must be at most {max_abs:g} in magnitude, got '
                            f'{np.max(np.abs(M)):g}')


def vector(v: Any, key: str, n: int) -> np.ndarray:
    """Return ``v`` as ``n`` finite numbers within MAX_INITIAL_ABS."""
    try:
        x = np.array(v, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(key, f'must be a list of {n} numbers') from None
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise ScenarioError(key, f'must be {n} finite numbers, got shape {x.shape}')
    finite_bounded(x, key, MAX_INITIAL_ABS)
    return x


def target_agents(v: Any, key: str, N: int) -> list:
    """Return the follower ids of a fault entry: 'all', an id, a list, ``{random: N, seed: S}``."""
    if v == 'all' or v is None:
        return list(range(1, N + 1))
    if isinstance(v, dict):
        return random_agents(v, key, N)
    if isinstance(v, int) and not isinstance(v, bool):
        v = [v]
    if not isinstance(v, list) or not v:
        raise ScenarioError(key, "must be 'all', an agent id, a list of agent ids or "
                            '{random: COUNT, seed: S}')
    for a in v:
        if isinstance(a, bool) or not isinstance(a, int) or not 1 <= a <= N:
            raise ScenarioError(key, f'agent id {a!r} out of range 1..{N}')
    if len(set(v)) != len(v):
        raise ScenarioError(key, f'lists an agent twice: {v}')
    return v


def random_agents(v: dict, key: str, N: int) -> list:
    """``{random: COUNT, seed: S}``: COUNT distinct followers drawn by ``default_rng(S)``."""
    check_keys(v, key, ('random', 'seed'))
    count, seed = v.get('random'), v.get('seed', 0)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= N:
        raise ScenarioError(f'{key}.random', f'must be a number of followers in 1..{N}, '
                            f'got {count!r}')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f'{key}.seed', f'must be a non-negative integer, got {seed!r}')
    picked = np.random.default_rng(seed).choice(N, size=count, replace=False)
    return sorted(int(a) + 1 for a in picked)
