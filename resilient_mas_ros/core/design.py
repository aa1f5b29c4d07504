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
The gains every protocol uses (paper sections 2-4; docs/method.md sections 2 and 6).

All agents use identical gains:

* ``K = R^-1 B^T P`` with ``A^T P + P A + Q - P B R^-1 B^T P = 0``            (11), (12)
* ``F_o = P_o R_o^-1`` with ``A P_o + P_o A^T + Q_o - P_o R_o^-1 P_o = 0``      (13)
* H-infinity static output feedback ``Kbar = [F2; -F1]`` (Lemma 1; found and certified in
  :mod:`.certificate`)
* Lyapunov matrices ``P_s`` (Theorem 1) and ``P_F2`` (Theorem 3).

:class:`Design` holds them with their evidence, :class:`DesignSettings` the weights they come
from; :mod:`.design_files` computes (and caches) the design of a scenario and reads and writes
design files.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import hashlib
import json
from typing import Any, Iterator, Mapping, Optional, Tuple
import warnings

import numpy as np
from numpy.typing import ArrayLike

from .certificate import closed_loop_f1, HinfCertificate, relative_residual, symmetric
from .errors import DesignError
from .lazy import scipy_linalg


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray,
             R: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
    """
    Solve the control ARE (12); return ``(K, P, relative_residual)``.

    ``K`` has shape (m, n), ``P`` shape (n, n).
    """
    try:
        P = symmetric(scipy_linalg().solve_continuous_are(A, B, Q, R))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f'control Riccati equation (12) has no stabilizing solution: {exc}. '
                          '(A, B) must be stabilizable and Q > 0') from None
    Rinv = np.linalg.inv(R)
    K = Rinv @ B.T @ P
    res = A.T @ P + P @ A + Q - P @ B @ Rinv @ B.T @ P
    return K, P, relative_residual(res, P, Q)


def observer_gain(A: np.ndarray, Q_o: np.ndarray,
                  R_o: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
    """Solve the filter ARE (13); return ``(F_o, P_o, relative_residual)``, shapes (n, n)."""
    n = A.shape[0]
    try:
        P = symmetric(scipy_linalg().solve_continuous_are(A.T, np.eye(n), Q_o, R_o))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f'observer Riccati equation (13) has no solution: {exc}') from None
    Rinv = np.linalg.inv(R_o)
    res = A @ P + P @ A.T + Q_o - P @ Rinv @ P
    return P @ Rinv, P, relative_residual(res, P, Q_o)


def adaptive_lyapunov(A: np.ndarray, B: np.ndarray, K: np.ndarray, F: np.ndarray,
                      Q_s: np.ndarray) -> Tuple[np.ndarray, float]:
    """``P_s > 0`` with ``P_s A_s + A_s^T P_s = -Q_s``, ``A_s = [[A, -BK], [F, A - BK - F]]``."""
    As = np.block([[A, -B @ K], [F, A - B @ K - F]])
    if np.max(np.linalg.eigvals(As).real) >= 0:
        raise DesignError('A_s of Theorem 1 is not Hurwitz; check Q, R, Q_o, R_o')
    Ps = symmetric(scipy_linalg().solve_continuous_lyapunov(As.T, -Q_s))
    return Ps, relative_residual(Ps @ As + As.T @ Ps + Q_s, Ps, Q_s)


def f2_lyapunov(A: np.ndarray, F1: np.ndarray, F2: np.ndarray,
                Q_F2: np.ndarray) -> Tuple[np.ndarray, float]:
    """``P_F2 > 0`` with ``P_F2 A_F1 + A_F1^T P_F2 = -Q_F2`` (Theorem 3)."""
    Acl = closed_loop_f1(A, F1, F2)
    P = symmetric(scipy_linalg().solve_continuous_lyapunov(Acl.T, -Q_F2))
    return P, relative_residual(P @ Acl + Acl.T @ P + Q_F2, P, Q_F2)


@dataclass
class Design:
    """Every gain the protocols use, with the evidence behind them. Arrays are float64."""

    K: np.ndarray
    P: np.ndarray
    c: float
    c_min: float
    F_o: np.ndarray
    P_o: np.ndarray
    P_s: np.ndarray
    a_s: float
    a_d: float
    F1: Optional[np.ndarray] = None
    F2: Optional[np.ndarray] = None
    P_F2: Optional[np.ndarray] = None
    hinf_certificate: Optional[HinfCertificate] = None
    hinf_info: Optional[dict] = None
    hinf_error: Optional[str] = None
    residuals: dict = field(default_factory=dict)
    fingerprint: str = ''

    @property
    def n(self) -> int:
        """State dimension."""
        return self.K.shape[1]

    def blocks_ps(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(P_s1, P_s2, P_s4)`` blocks of P_s, each (n, n)."""
        n = self.n
        return self.P_s[:n, :n], self.P_s[:n, n:], self.P_s[n:, n:]

    def blocks_pf2(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(P_F21, P_F22, P_F23, P_F24)`` blocks of P_F2, each (n, n)."""
        n = self.n
        P = self.P_F2
        assert P is not None, 'no H-infinity design (P_F2)'
        return P[:n, :n], P[:n, n:], P[n:, :n], P[n:, n:]

    def require_hinf(self, protocol: str) -> None:
        """Raise DesignError if the protocol needs F1, F2 and they are unavailable."""
        if self.F1 is None:
            raise DesignError(f'protocol {protocol} needs the H-infinity gains F1, F2, which '
                              f'could not be designed: {self.hinf_error}')

    def to_dict(self) -> dict:
        """JSON-ready dict (floats round-trip exactly through json)."""
        out = {}
        for k, v in self.__dict__.items():
            if isinstance(v, np.ndarray):
                out[k] = v.tolist()
            elif isinstance(v, HinfCertificate):
                out[k] = v.to_dict()
            else:
                out[k] = v
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> 'Design':
        """Inverse of :meth:`to_dict`."""
        kw = dict(d)
        for k in ('K', 'P', 'F_o', 'P_o', 'P_s', 'F1', 'F2', 'P_F2'):
            if kw.get(k) is not None:
                kw[k] = np.array(kw[k], dtype=float)
        if kw.get('hinf_certificate') is not None:
            kw['hinf_certificate'] = HinfCertificate(**kw['hinf_certificate'])
        return cls(**kw)


@dataclass(frozen=True)
class DesignSettings:
    """Design weights and options; see ``config/*.yaml`` for their meaning and defaults."""

    Q: np.ndarray
    R: np.ndarray
    Q_o: np.ndarray
    R_o: np.ndarray
    Q_s: np.ndarray
    Q_F2: np.ndarray
    Qbar: np.ndarray
    Rbar: np.ndarray
    c: float = 15.0
    allow_low_coupling: bool = False
    a_s: float = 0.1
    a_d: float = 0.1
    hinf_method: str = 'pole_placement'
    hinf_omega: float = 1.0
    hinf_zeta: float = 0.9
    hinf_gamma: Optional[float] = None
    hinf_start: str = 'pole_placement'
    hinf_maxiter: int = 4000
    hinf_time_budget: float = 600.0
    gains_file: Optional[str] = None
    # The folder of the scenario file that named gains_file: a relative gains_file is resolved
    # against it, and a missing one is written only inside it (None: no scenario file; the
    # caller chose the path itself).
    gains_dir: Optional[str] = None

    def fingerprint(self, A: ArrayLike, B: ArrayLike, graph_bound: float) -> str:
        """Stable hash of everything a design depends on."""
        h = hashlib.sha256()
        payload = {'A': np.asarray(A).tolist(), 'B': np.asarray(B).tolist(),
                   'c_min': repr(graph_bound)}
        for k, v in self.__dict__.items():
            if k in ('gains_file', 'gains_dir', 'hinf_time_budget'):   # no effect on gains
                continue
            payload[k] = v.tolist() if isinstance(v, np.ndarray) else v
        h.update(json.dumps(payload, sort_keys=True).encode())
        return h.hexdigest()[:16]


@contextlib.contextmanager
def quiet_numerics() -> Iterator[None]:
    """
    Silence numpy's floating-point warnings and scipy's RuntimeWarnings inside a design.

    A degenerate plant (a mass of 1e-300, say) makes the solvers overflow and warn on their way
    to a failure, which the design turns into one clear DesignError line; a design that succeeds
    is checked anyway (Riccati residuals, the H-infinity certificate). The warnings in between,
    several lines each, say nothing the user can act on.
    """
    with np.errstate(all='ignore'), warnings.catch_warnings():
        warnings.filterwarnings('ignore', category=RuntimeWarning, module=r'scipy\.')
        yield


class CouplingWarning(UserWarning):
    """c is below the bound (14) and the scenario allowed it."""
