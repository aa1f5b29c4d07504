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
Sampled-data discretizations of a protocol ``z' = Az z + Bw w`` over one step ``dt``.

Within a step the distributed system holds what it received at the step's start: the own
measurement ``xbar[k]``, the neighbor sum ``nu[k]`` and the leader sample ``x_0[k]``
(``w = [xbar; nu; x_0]``), and the plant gets the input ``u[k]`` held (zero-order hold). What
a protocol does with its own states ``z`` inside the step is the choice made here; every
scheme returns ``(Phi, Gamma)`` with ``z[k+1] = Phi z[k] + Gamma w[k]``, so the agent-by-agent
engine, the batched engine and the ROS nodes all step the same two matrices.

``innovation_hold`` (the default; docs/discretization.md explains the choice)
    Split ``Az = Am + (Az - Am)``: ``Am`` is the protocol's *internal model* (the plant matrix
    ``A`` on every block that models a plant or leader state, the leakage ``-a I`` of an
    adaptive estimate, zero on an integrator); everything else (every innovation and
    coupling term, including the model's input ``B u``) is evaluated at the step's start
    and held, exactly as the plant holds ``u[k]``. Then
    ``z[k+1] = e^{Am dt} z[k] + Psi ((Az - Am) z[k] + Bw w[k])``,
    ``Psi = int_0^dt e^{Am s} ds``. When every innovation is zero at the step's start the
    estimate follows the sampled plant exactly, so no equilibrium of the continuous protocol
    is lost by sampling (no-fault floor at round-off).
``zoh``
    Exact zero-order hold of the whole protocol ODE with ``w`` held: ``Phi = e^{Az dt}``.
    The innovation (e.g. ``xbar - xhat - delta_hat``) drifts inside the step although it is
    zero at its start; that leaves an O(dt) no-fault floor (kept for comparison).
``predictor``
    Exact solution with ``w`` extrapolated over the step by the unforced model,
    ``w(t_k + s) = (I_3 (x) e^{A s}) w[k]`` (exact for the leader, ignores the input for the
    measurement and the neighbors); kept for comparison.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

from .errors import ScenarioError
from .lazy import scipy_linalg
from .plant import zoh_block

SCHEMES = ('innovation_hold', 'zoh', 'predictor')
DEFAULT_SCHEME = 'innovation_hold'


def check_scheme(scheme: str, key: str = 'simulation.discretization') -> str:
    """Return ``scheme`` if known, else raise :class:`ScenarioError` naming ``key``."""
    if scheme not in SCHEMES:
        raise ScenarioError(key, f'must be one of {SCHEMES}, got {scheme!r}')
    return scheme


def discretize(scheme: str, Az: np.ndarray, Bw: np.ndarray, Am: np.ndarray, A: np.ndarray,
               dt: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    ``(Phi, Gamma)`` of ``z' = Az z + Bw w`` over ``dt`` under ``scheme``.

    Parameters
    ----------
    scheme : str
        One of :data:`SCHEMES`.
    Az : (nz, nz)
        Continuous protocol matrix.
    Bw : (nz, 3 n)
        Continuous protocol input matrix.
    Am : (nz, nz)
        Internal model (used by ``innovation_hold``).
    A : (n, n)
        Plant matrix (used by ``predictor``).
    dt : float
        Step [s].

    """
    check_scheme(scheme, 'discretization')
    Az, Bw, Am = (np.asarray(M, dtype=float) for M in (Az, Bw, Am))
    nz = Az.shape[0]
    if nz == 0:
        return Az.copy(), Bw.copy()
    if scheme == 'zoh':
        return zoh_block(Az, Bw, dt)
    if scheme == 'innovation_hold':
        E, Psi = zoh_block(Am, np.eye(nz), dt)
        return E + Psi @ (Az - Am), Psi @ Bw
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    p = Bw.shape[1]
    k = p // n
    W = np.kron(np.eye(k), A)
    big = np.zeros((nz + p, nz + p))
    big[:nz, :nz] = Az
    big[:nz, nz:] = Bw
    big[nz:, nz:] = W
    E = scipy_linalg().expm(big * dt)
    return E[:nz, :nz].copy(), E[:nz, nz:].copy()
