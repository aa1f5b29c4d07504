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
Linear plant models and their exact zero-order-hold discretization.

Every agent (leader and followers) has the dynamics ``x' = A x + B u`` with
``A`` of shape (n, n) and ``B`` of shape (n, m).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike

from .errors import ScenarioError
from .lazy import scipy_linalg


@dataclass(frozen=True)
class Plant:
    """
    Continuous-time LTI plant.

    Attributes
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    state_names : tuple of str, length n
    input_names : tuple of str, length m

    """

    A: np.ndarray
    B: np.ndarray
    state_names: tuple = field(default=())
    input_names: tuple = field(default=())

    def __post_init__(self):
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        B = np.asarray(self.B, dtype=float)
        if B.ndim == 1:
            B = B.reshape(-1, 1)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ScenarioError('plant.A', f'must be square, got shape {A.shape}')
        if B.ndim != 2 or B.shape[0] != A.shape[0]:
            raise ScenarioError('plant.B',
                                f'must have {A.shape[0]} rows (as A), got shape {B.shape}')
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            raise ScenarioError('plant', 'A and B must be finite')
        n, m = B.shape
        names = tuple(self.state_names) or tuple(f'x{k + 1}' for k in range(n))
        inames = tuple(self.input_names) or tuple(f'u{k + 1}' for k in range(m))
        if len(names) != n or len(set(names)) != n:
            raise ScenarioError('plant.state_names', f'need {n} distinct names, got {names}')
        if len(inames) != m or len(set(inames)) != m:
            raise ScenarioError('plant.input_names', f'need {m} distinct names, got {inames}')
        A.setflags(write=False)
        B.setflags(write=False)
        object.__setattr__(self, 'A', A)
        object.__setattr__(self, 'B', B)
        object.__setattr__(self, 'state_names', names)
        object.__setattr__(self, 'input_names', inames)

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.B.shape[1]


def two_mass_spring(k1: float = 3.0, k2: float = 2.0, m1: float = 1.1,
                    m2: float = 0.9) -> Plant:
    """
    Return the paper's two-mass-spring plant, state ``[y1, y1_dot, y2, y2_dot]``.

    Spring k1 ties mass 1 to the wall, spring k2 ties the masses together; the input force acts
    on mass 1. Units: N/m and kg.
    """
    for name, v in (('k1', k1), ('k2', k2), ('m1', m1), ('m2', m2)):
        if not np.isfinite(v) or v <= 0:
            raise ScenarioError(f'plant.params.{name}', f'must be a positive number, got {v!r}')
    A = [[0.0, 1.0, 0.0, 0.0],
         [-(k1 + k2) / m1, 0.0, k2 / m1, 0.0],
         [0.0, 0.0, 0.0, 1.0],
         [k2 / m2, 0.0, -k2 / m2, 0.0]]
    B = [[0.0], [1.0 / m1], [0.0], [0.0]]
    return Plant(np.array(A), np.array(B), ('y1', 'y1_dot', 'y2', 'y2_dot'), ('force1',))


def zoh_block(A: np.ndarray, B: np.ndarray, dt: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Exact zero-order-hold discretization of ``x' = A x + B w`` over a step ``dt``.

    Returns ``(Phi, Gamma)`` with ``x[k+1] = Phi x[k] + Gamma w[k]``; shapes (n, n), (n, p).
    """
    A = np.ascontiguousarray(A, dtype=float)
    B = np.ascontiguousarray(B, dtype=float)
    n, p = B.shape
    key = (A.shape, B.shape, A.tobytes(), B.tobytes(), float(dt))
    hit = _ZOH_CACHE.get(key)
    if hit is None:
        M = np.zeros((n + p, n + p))
        M[:n, :n] = A
        M[:n, n:] = B
        E = scipy_linalg().expm(M * dt)
        hit = (E[:n, :n].copy(), E[:n, n:].copy())
        if len(_ZOH_CACHE) >= 256:
            _ZOH_CACHE.clear()
        _ZOH_CACHE[key] = hit
    return hit[0].copy(), hit[1].copy()


# A team of N followers discretizes the same few matrices N times (same plant; protocols that
# differ only by the in-degree): the exact same result, computed once.
_ZOH_CACHE: dict = {}


class DiscretePlant:
    """
    A plant advanced by exact ZOH steps; holds only its own state.

    ``step(u)`` advances ``x`` by ``dt`` with ``u`` held constant over the step.
    """

    def __init__(self, plant: Plant, dt: float, x0: ArrayLike) -> None:
        self.plant = plant
        self.dt = float(dt)
        Phi, Gam = zoh_block(plant.A, plant.B, dt)
        self._M = np.hstack([Phi, Gam])
        self._v = np.zeros(plant.n + plant.m)
        self.x = np.array(x0, dtype=float).reshape(plant.n)

    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one step with input ``u`` (shape (m,)); returns the new state (n,)."""
        v = self._v
        n = self.plant.n
        v[:n] = self.x
        v[n:] = u
        self.x = self._M @ v
        return self.x

    @property
    def step_matrix(self) -> np.ndarray:
        """``[Phi, Gamma]`` of the exact ZOH step, ``x' = Phi x + Gamma u`` (read-only view)."""
        v = self._M.view()
        v.setflags(write=False)
        return v
