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
Offline gain design (paper sections 2-4; docs/method.md sections 2 and 6).

All agents use identical gains:

* ``K = R^-1 B^T P`` with ``A^T P + P A + Q - P B R^-1 B^T P = 0``            (11), (12)
* ``F_o = P_o R_o^-1`` with ``A P_o + P_o A^T + Q_o - P_o R_o^-1 P_o = 0``      (13)
* H-infinity static output feedback ``Kbar = [F2; -F1]`` for the augmented system (30)
  ``Abar = [[A, -A], [0, 0]]``, ``Bbar = Dbar = I_2n``, ``Cbar = [I_n, 0]`` (Lemma 1), returned
  with a certificate: closed loop ``A_F1 = [[A - F2, -A], [F1, 0]]`` Hurwitz, achieved L2 gain,
  Lemma 1 residuals at a certified gamma.
* Lyapunov matrices ``P_s`` (Theorem 1) and ``P_F2`` (Theorem 3).
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import hashlib
import json
import math
import os
from pathlib import Path
import time
from typing import Any, Callable, Mapping, Optional, Tuple, TYPE_CHECKING, Union
import warnings

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov

from .errors import DesignError, UnsafePathError
from .protocols import protocol_class
from .safe_files import is_within, read_json_file, write_json_file

if TYPE_CHECKING:   # annotations only (importing them here would make cycles)
    from .graph import Graph
    from .plant import Plant
    from .scenario import Scenario

PathLike = Union[str, os.PathLike]

HINF_METHODS = ('pole_placement', 'gamma_min', 'iteration')
# Relative residual below which a Riccati / Lemma 1 equation counts as satisfied.
RESIDUAL_TOL = 1e-8


def _sym(X):
    return 0.5 * (X + X.T)


def _rel_residual(R, *scale):
    den = max([1.0] + [float(np.linalg.norm(S)) for S in scale])
    return float(np.linalg.norm(R) / den)


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray,
             R: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
    """
    Solve the control ARE (12); return ``(K, P, relative_residual)``.

    ``K`` has shape (m, n), ``P`` shape (n, n).
    """
    try:
        P = _sym(solve_continuous_are(A, B, Q, R))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f'control Riccati equation (12) has no stabilizing solution: {exc}. '
                          '(A, B) must be stabilizable and Q > 0') from None
    Rinv = np.linalg.inv(R)
    K = Rinv @ B.T @ P
    res = A.T @ P + P @ A + Q - P @ B @ Rinv @ B.T @ P
    return K, P, _rel_residual(res, P, Q)


def observer_gain(A: np.ndarray, Q_o: np.ndarray,
                  R_o: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
    """Solve the filter ARE (13); return ``(F_o, P_o, relative_residual)``, shapes (n, n)."""
    n = A.shape[0]
    try:
        P = _sym(solve_continuous_are(A.T, np.eye(n), Q_o, R_o))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f'observer Riccati equation (13) has no solution: {exc}') from None
    Rinv = np.linalg.inv(R_o)
    res = A @ P + P @ A.T + Q_o - P @ Rinv @ P
    return P @ Rinv, P, _rel_residual(res, P, Q_o)


def hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, tol: float = 1e-9) -> float:
    """
    H-infinity norm of ``C (sI - A)^-1 B`` for Hurwitz ``A`` (Hamiltonian bisection).

    The norm is < g iff ``[[A, B B^T / g^2], [-C^T C, -A^T]]`` has no imaginary-axis
    eigenvalue (Boyd, Balakrishnan & Kabamba 1989).
    """
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return math.inf
    BB = B @ B.T
    CC = C.T @ C

    def has_imag(g):
        H = np.block([[A, BB / g ** 2], [-CC, -A.T]])
        ev = np.linalg.eigvals(H)
        return bool(np.any(np.abs(ev.real) < 1e-7 * max(1.0, float(np.max(np.abs(ev))))))

    G0 = C @ np.linalg.solve(-A, B)
    lo = max(float(np.linalg.norm(G0, 2)), 1e-12)
    hi = 2.0 * lo
    while has_imag(hi):
        lo = hi
        hi *= 2.0
        if hi > 1e12:
            return math.inf
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        if has_imag(mid):
            lo = mid
        else:
            hi = mid
    return hi


def augmented_system(A: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(Abar, Bbar, Cbar, Dbar)`` of the augmented system (30), state ``[e; delta~]``."""
    n = A.shape[0]
    Z = np.zeros((n, n))
    Abar = np.block([[A, -A], [Z, Z]])
    I2 = np.eye(2 * n)
    Cbar = np.hstack([np.eye(n), Z])
    return Abar, I2, Cbar, I2.copy()


def closed_loop_f1(A: np.ndarray, F1: np.ndarray, F2: np.ndarray) -> np.ndarray:
    """``A_F1 = [[A - F2, -A], [F1, 0]]``, shape (2n, 2n)."""
    n = A.shape[0]
    return np.block([[A - F2, -A], [F1, np.zeros((n, n))]])


@dataclass
class HinfCertificate:
    """
    Evidence that ``Kbar = [F2; -F1]`` solves Lemma 1.

    Attributes
    ----------
    certified : bool
        True iff A_F1 is Hurwitz, P > 0 and both Lemma 1 residuals are below RESIDUAL_TOL.
    gamma_achieved : float
        L2 gain of the closed loop (H-infinity norm, performance ``x^T Qbar x + u^T Rbar u``).
    gamma : float
        The bound at which Lemma 1 was verified (slightly above ``gamma_achieved``).
    max_real_eig : float
        max Re lambda(A_F1); negative when Hurwitz.
    residual_20, residual_21 : float
        Relative residuals of Lemma 1 equations (20) and (21). (20) holds by construction of
        ``M`` (a check of the arithmetic); (21) is the real condition.
    p_min_eig : float
        Smallest eigenvalue of the Lemma 1 matrix P.
    riccati_max_real_eig : float
        max Re lambda(A_cl + Dbar Dbar^T P / gamma^2): negative iff P is the stabilizing
        solution of the bounded-real Riccati equation, which is what bounds the L2 gain.
    reasons : list of str
        Why certification failed (empty when certified).

    """

    certified: bool
    gamma_achieved: float
    gamma: float
    max_real_eig: float
    residual_20: float
    residual_21: float
    p_min_eig: float
    reasons: list = field(default_factory=list)
    riccati_max_real_eig: float = float('nan')

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return dict(self.__dict__)


def certify_sof(A: np.ndarray, F1: np.ndarray, F2: np.ndarray, Qbar: np.ndarray, Rbar: np.ndarray,
                margin: float = 0.01) -> HinfCertificate:
    """
    Certify the SOF gains ``(F1, F2)`` through Lemma 1; never raises for a bad gain.

    With ``A_cl`` Hurwitz and ``gamma > ||G||_inf``, the stabilizing solution ``P`` of the
    closed-loop bounded-real Riccati equation
    ``A_cl^T P + P A_cl + Qbar + Cbar^T Kbar^T Rbar Kbar Cbar + P Dbar Dbar^T P / gamma^2 = 0``
    and ``M = Rbar Kbar Cbar - Bbar^T P`` satisfy Lemma 1 (20), (21). Both residuals are
    evaluated on the Lemma 1 equations themselves, not on the closed-loop form.
    """
    n = A.shape[0]
    Abar, Bbar, Cbar, Dbar = augmented_system(A)
    Kbar = np.vstack([F2, -F1])
    Acl = Abar - Bbar @ Kbar @ Cbar
    max_re = float(np.max(np.linalg.eigvals(Acl).real))
    reasons = []
    nan = float('nan')
    if not max_re < 0:
        reasons.append(f'closed loop A_F1 is not Hurwitz (max Re eig = {max_re:.3g})')
        return HinfCertificate(False, math.inf, math.inf, max_re, nan, nan, nan, reasons)
    Qt = Qbar + Cbar.T @ Kbar.T @ Rbar @ Kbar @ Cbar
    Cz = np.linalg.cholesky(_sym(Qt)).T
    g_ach = hinf_norm(Acl, Dbar, Cz)
    gamma = g_ach * (1.0 + margin)
    try:
        P = _sym(solve_continuous_are(Acl, Dbar, Qt, -gamma ** 2 * np.eye(2 * n)))
    except (np.linalg.LinAlgError, ValueError) as exc:
        reasons.append(f'bounded-real Riccati equation at gamma={gamma:.4g} failed: {exc}')
        return HinfCertificate(False, g_ach, gamma, max_re, nan, nan, nan, reasons)
    M = Rbar @ Kbar @ Cbar - Bbar.T @ P
    Rinv = np.linalg.inv(Rbar)
    r20 = _rel_residual(Kbar @ Cbar - Rinv @ (Bbar.T @ P + M), Kbar)
    lhs = (P @ Abar + Abar.T @ P + Qbar + P @ Dbar @ Dbar.T @ P / gamma ** 2
           + M.T @ Rinv @ M - P @ Bbar @ Rinv @ Bbar.T @ P)
    r21 = _rel_residual(lhs, P, Qbar)
    p_min = float(np.min(np.linalg.eigvalsh(P)))
    ric = float(np.max(np.linalg.eigvals(Acl + Dbar @ Dbar.T @ P / gamma ** 2).real))
    if not ric < 0:
        reasons.append('P is not the stabilizing bounded-real Riccati solution (max Re eig of '
                       f'A_cl + D D^T P / gamma^2 = {ric:.3g})')
    if not p_min > 0:
        reasons.append(f'Lemma 1 matrix P is not positive definite (min eig {p_min:.3g})')
    if not r20 < RESIDUAL_TOL:
        reasons.append(f'Lemma 1 eq. (20) residual {r20:.3g} too large')
    if not r21 < RESIDUAL_TOL:
        reasons.append(f'Lemma 1 eq. (21) residual {r21:.3g} too large')
    return HinfCertificate(not reasons, g_ach, gamma, max_re, r20, r21, p_min, reasons, ric)


def _require_nonsingular(A):
    cond = np.linalg.cond(A)
    if not np.isfinite(cond) or cond > 1e12:
        raise DesignError('the H-infinity design (Theorems 2-4) requires A nonsingular: '
                          '(Abar, Cbar) of system (30) is not detectable otherwise '
                          f'(cond(A) = {cond:.3g})')


def pole_placement_start(A: np.ndarray, omega: float,
                         zeta: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Certified-start SOF gains ``F2 = A + 2 zeta omega I``, ``F1 = omega^2 A^-1``.

    Each direction of A_F1 then behaves as ``s^2 + 2 zeta omega s + omega^2``
    (docs/method.md section 2).
    """
    _require_nonsingular(A)
    if not (omega > 0 and zeta > 0):
        raise DesignError(f'pole placement needs omega > 0 and zeta > 0, got {omega}, {zeta}')
    n = A.shape[0]
    return omega ** 2 * np.linalg.inv(A), A + 2.0 * zeta * omega * np.eye(n)


def lemma1_iteration(A: np.ndarray, Qbar: np.ndarray, Rbar: np.ndarray, gamma: float,
                     M0: np.ndarray,
                     max_iter: int = 200, tol: float = 1e-10,
                     deadline: Any = None) -> Tuple[np.ndarray, np.ndarray, int, bool]:
    """
    Return the textbook Lemma 1 iteration (Gadewadikar, Lewis & Abu-Khalaf 2006).

    Repeats: solve the ARE of (21) for P given M; ``Kbar C = R^-1 (B^T P + M)`` projected on the
    output; ``M = R Kbar C - B^T P``. Returns ``(F1, F2, iterations, converged)``; the caller
    certifies.
    """
    n = A.shape[0]
    Abar, Bbar, Cbar, Dbar = augmented_system(A)
    Rinv = np.linalg.inv(Rbar)
    S = Bbar @ Rinv @ Bbar.T - Dbar @ Dbar.T / gamma ** 2
    try:
        Reff = np.linalg.inv(S)
        np.linalg.cholesky(_sym(Reff))
    except np.linalg.LinAlgError:
        raise DesignError(f'iteration: gamma={gamma} too small (B R^-1 B^T - D D^T / gamma^2 '
                          'must be positive definite)') from None
    M = np.array(M0, dtype=float)
    Kbar = np.zeros((2 * n, n))
    done = False
    Cpinv = Cbar.T @ np.linalg.inv(Cbar @ Cbar.T)
    for it in range(1, max_iter + 1):
        _check_deadline(deadline, 'the Lemma 1 iteration')
        try:
            P = _sym(solve_continuous_are(Abar, np.eye(2 * n), Qbar + M.T @ Rinv @ M, Reff))
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise DesignError(f'iteration {it}: Riccati equation (21) unsolvable: {exc}') from None
        Knew = Rinv @ (Bbar.T @ P + M) @ Cpinv
        M = Rbar @ Knew @ Cbar - Bbar.T @ P
        done = bool(np.linalg.norm(Knew - Kbar) < tol * max(1.0, float(np.linalg.norm(Knew))))
        Kbar = Knew
        if done:
            break
    return -Kbar[n:], Kbar[:n], it, bool(done)


def _check_deadline(deadline, what):
    if deadline is not None and time.monotonic() > deadline[0]:
        raise DesignError(f'{what} exceeded its time budget of {deadline[1]:g} s '
                          '(design.hinf.time_budget); raise it or lower design.hinf.maxiter')


def gamma_min(A: np.ndarray, Qbar: np.ndarray, Rbar: np.ndarray, F1: np.ndarray,
              F2: np.ndarray, maxiter: int = 4000,
              progress: Optional[Callable[[int, float], None]] = None,
              deadline: Any = None) -> Tuple[np.ndarray, np.ndarray]:
    """
    Minimize the certified L2 gain over ``Kbar`` from a stabilizing start (Nelder-Mead).

    Deterministic for a given start. ``progress(k, gamma)`` is called per iteration if given.
    ``deadline``: ``(monotonic time, budget s)``; past it a :class:`DesignError` is raised (never
    a result that depends on the machine's speed).
    """
    n = A.shape[0]
    Abar, Bbar, Cbar, Dbar = augmented_system(A)

    def gain(v):
        _check_deadline(deadline, 'gamma_min')
        Kb = v.reshape(2 * n, n)
        Acl = Abar - Kb @ Cbar
        if np.max(np.linalg.eigvals(Acl).real) >= -1e-6:
            return 1e9
        Qt = Qbar + Cbar.T @ Kb.T @ Rbar @ Kb @ Cbar
        return hinf_norm(Acl, Dbar, np.linalg.cholesky(_sym(Qt)).T, tol=1e-6)

    count = [0]

    def cb(v):
        count[0] += 1
        if progress is not None:
            progress(count[0], gain(v))

    from scipy.optimize import minimize    # here: a node's start does not pay for scipy.optimize

    v0 = np.vstack([F2, -F1]).ravel()
    res = minimize(gain, v0, method='Nelder-Mead', callback=cb,
                   options={'maxiter': maxiter, 'xatol': 1e-8, 'fatol': 1e-8, 'adaptive': True})
    Kb = res.x.reshape(2 * n, n)
    return -Kb[n:], Kb[:n]


def hinf_design(A: np.ndarray, Qbar: np.ndarray, Rbar: np.ndarray, method: str = 'pole_placement',
                omega: float = 1.0, zeta: float = 0.9, gamma: Optional[float] = None,
                start: str = 'pole_placement', maxiter: int = 4000, margin: float = 0.01,
                progress: Optional[Callable[[int, float], None]] = None,
                time_budget: Optional[float] = None
                ) -> Tuple[np.ndarray, np.ndarray, HinfCertificate, dict]:
    """
    Design and certify H-infinity SOF gains; raise :class:`DesignError` if uncertifiable.

    Returns ``(F1, F2, certificate, info)``. A solver failure (scipy's Riccati or Schur
    reordering) is a :class:`DesignError` too, and so is a search past ``time_budget`` seconds.
    """
    deadline = None if time_budget is None else (time.monotonic() + time_budget, time_budget)
    try:
        return _hinf_design(A, Qbar, Rbar, method, omega, zeta, gamma, start, maxiter, margin,
                            progress, deadline)
    except DesignError:
        raise
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError) as exc:
        msg = ' '.join(str(exc).split())
        raise DesignError(f'H-infinity method {method!r} failed in the solver: {msg}') from None


def _hinf_design(A, Qbar, Rbar, method, omega, zeta, gamma, start, maxiter, margin, progress,
                 deadline):
    _require_nonsingular(A)
    if method not in HINF_METHODS:
        raise DesignError(f'unknown H-infinity method {method!r}; choose one of {HINF_METHODS}')
    info = {'method': method}
    F1, F2 = pole_placement_start(A, omega, zeta)
    if method == 'gamma_min':
        F1, F2 = gamma_min(A, Qbar, Rbar, F1, F2, maxiter=maxiter, progress=progress,
                           deadline=deadline)
    elif method == 'iteration':
        n = A.shape[0]
        if start == 'zero':
            M0 = np.zeros((2 * n, 2 * n))
            g = gamma if gamma is not None else 20.0
        elif start == 'pole_placement':
            c0 = certify_sof(A, F1, F2, Qbar, Rbar, margin)
            g = gamma if gamma is not None else c0.gamma
            Abar, Bbar, Cbar, _ = augmented_system(A)
            Kbar = np.vstack([F2, -F1])
            Acl = Abar - Kbar @ Cbar
            Qt = Qbar + Cbar.T @ Kbar.T @ Rbar @ Kbar @ Cbar
            P = _sym(solve_continuous_are(Acl, np.eye(2 * n), Qt, -g ** 2 * np.eye(2 * n)))
            M0 = Rbar @ Kbar @ Cbar - P
        else:
            raise DesignError(f"iteration start must be 'zero' or 'pole_placement', got {start!r}")
        F1, F2, its, converged = lemma1_iteration(A, Qbar, Rbar, g, M0, max_iter=maxiter,
                                                  deadline=deadline)
        info.update(start=start, iterations=its, gamma_target=g)
        if not converged:
            raise DesignError(f'Lemma 1 iteration from start {start!r} did not converge in {its} '
                              'iterations (docs/method.md section 6: from M0 = 0 it drifts to '
                              "F1 ~ 0); use hinf.method 'pole_placement' or start "
                              "'pole_placement'")
    cert = certify_sof(A, F1, F2, Qbar, Rbar, margin)
    if method == 'iteration' and cert.certified and cert.gamma_achieved > info['gamma_target']:
        raise DesignError(f'Lemma 1 iteration reached L2 gain {cert.gamma_achieved:.4g}, above '
                          f"its target gamma {info['gamma_target']:.4g}")
    if not cert.certified:
        raise DesignError(f'H-infinity gains from method {method!r} are not certified: '
                          + '; '.join(cert.reasons))
    return F1, F2, cert, info


def adaptive_lyapunov(A: np.ndarray, B: np.ndarray, K: np.ndarray, F: np.ndarray,
                      Q_s: np.ndarray) -> Tuple[np.ndarray, float]:
    """``P_s > 0`` with ``P_s A_s + A_s^T P_s = -Q_s``, ``A_s = [[A, -BK], [F, A - BK - F]]``."""
    As = np.block([[A, -B @ K], [F, A - B @ K - F]])
    if np.max(np.linalg.eigvals(As).real) >= 0:
        raise DesignError('A_s of Theorem 1 is not Hurwitz; check Q, R, Q_o, R_o')
    Ps = _sym(solve_continuous_lyapunov(As.T, -Q_s))
    return Ps, _rel_residual(Ps @ As + As.T @ Ps + Q_s, Ps, Q_s)


def f2_lyapunov(A: np.ndarray, F1: np.ndarray, F2: np.ndarray,
                Q_F2: np.ndarray) -> Tuple[np.ndarray, float]:
    """``P_F2 > 0`` with ``P_F2 A_F1 + A_F1^T P_F2 = -Q_F2`` (Theorem 3)."""
    Acl = closed_loop_f1(A, F1, F2)
    P = _sym(solve_continuous_lyapunov(Acl.T, -Q_F2))
    return P, _rel_residual(P @ Acl + Acl.T @ P + Q_F2, P, Q_F2)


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
def _quiet_numerics():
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


def default_cache_dir() -> Path:
    """Where expensive designs are cached: $RESILIENT_MAS_CACHE or ~/.cache/resilient_mas_ros."""
    env = os.environ.get('RESILIENT_MAS_CACHE')
    return Path(env) if env else Path.home() / '.cache' / 'resilient_mas_ros'


def compute_design(plant: Plant, graph: Graph, settings: DesignSettings, need_hinf: bool = False,
                   progress: Optional[Callable[[int, float], None]] = None,
                   cache_dir: Optional[PathLike] = None) -> Design:
    """
    Design every gain for ``plant`` on ``graph``; deterministic.

    The H-infinity part is attempted always; if it fails, ``hinf_error`` says why and
    ``need_hinf=True`` turns that into a :class:`DesignError`. Expensive H-infinity methods
    (``gamma_min``, ``iteration``) are cached as a JSON gains file, re-certified on load.
    """
    A, B = plant.A, plant.B
    c_min = graph.coupling_bound()
    if not settings.c > c_min:
        msg = f'coupling gain c = {settings.c} is not above the bound (14) c_min = {c_min:.4g}'
        if not settings.allow_low_coupling:
            raise DesignError(msg + ' (set design.allow_low_coupling: true to run anyway)')
        warnings.warn(msg, CouplingWarning, stacklevel=2)
    fp = settings.fingerprint(A, B, c_min)
    cache_file = None
    if settings.gains_file:
        cache_file = gains_file_path(settings)
    elif settings.hinf_method != 'pole_placement':
        cache_dir = Path(cache_dir or default_cache_dir())
        cache_dir.mkdir(parents=True, exist_ok=True)   # the project's own folder
        cache_file = cache_dir / f'design-{fp}.json'
    with _quiet_numerics():
        K, P, r12 = lqr_gain(A, B, settings.Q, settings.R)
        F_o, P_o, r13 = observer_gain(A, settings.Q_o, settings.R_o)
        P_s, rs = adaptive_lyapunov(A, B, K, F_o, settings.Q_s)
    if cache_file is not None and os.path.lexists(cache_file):
        d = load_design(cache_file)
        if d.fingerprint != fp:
            if settings.gains_file:
                raise DesignError(f'gains file {cache_file} was designed for other settings '
                                  f'(fingerprint {d.fingerprint}, these settings {fp}); remove '
                                  'it or point design.gains_file elsewhere')
        else:
            _verify_loaded(d, cache_file, K, F_o, P_s, A, settings)
            return d
    d = Design(K=K, P=P, c=float(settings.c), c_min=c_min, F_o=F_o, P_o=P_o, P_s=P_s,
               a_s=float(settings.a_s), a_d=float(settings.a_d),
               residuals={'riccati_12': r12, 'riccati_13': r13, 'lyapunov_s': rs},
               fingerprint=fp)
    try:
        with _quiet_numerics():
            F1, F2, cert, info = hinf_design(
                A, settings.Qbar, settings.Rbar, settings.hinf_method, settings.hinf_omega,
                settings.hinf_zeta, settings.hinf_gamma, settings.hinf_start,
                settings.hinf_maxiter, progress=progress, time_budget=settings.hinf_time_budget)
            P_F2, rf = f2_lyapunov(A, F1, F2, settings.Q_F2)
        d.F1, d.F2, d.P_F2, d.hinf_certificate, d.hinf_info = F1, F2, P_F2, cert, info
        d.residuals['lyapunov_f2'] = rf
    except DesignError as exc:
        if need_hinf:
            raise
        d.hinf_error = str(exc)
    if cache_file is not None:
        save_design(d, cache_file)
    return d


def gains_file_path(settings: DesignSettings) -> Path:
    """
    Where ``settings.gains_file`` lives; refuses a missing one outside the scenario's folder.

    A relative path is resolved against the scenario's folder (``settings.gains_dir``). An
    existing file is read wherever it is; a missing one is written only inside that folder, so
    a shared scenario file cannot make the tools write anywhere else.
    """
    path = Path(str(settings.gains_file)).expanduser()
    base = settings.gains_dir
    if base is not None and not path.is_absolute():
        path = Path(base) / path
    if base is not None and not os.path.lexists(path) and not is_within(path, base):
        raise UnsafePathError(f'design.gains_file {settings.gains_file} does not exist and lies '
                              f'outside the scenario folder {base}; refusing to write it there '
                              '(write it yourself with `resilient-mas design SCENARIO '
                              '--write-gains FILE`, or name a file inside the scenario folder)')
    return path


def _verify_loaded(d, path, K, F_o, P_s, A, settings):
    """Check that a loaded design matches the cheap parts recomputed here and re-certify."""
    for name, ref in (('K', K), ('F_o', F_o), ('P_s', P_s)):
        got = getattr(d, name)
        if got is None or got.shape != ref.shape or \
                not np.allclose(got, ref, rtol=1e-9, atol=1e-12):
            raise DesignError(f'gains file {path}: {name} does not match the design equations '
                              'for these settings (edited or corrupt file?)')
    if d.F1 is not None:
        cert = certify_sof(A, d.F1, d.F2, settings.Qbar, settings.Rbar)
        if not cert.certified:
            raise DesignError(f'gains file {path} holds uncertified H-infinity gains: '
                              + '; '.join(cert.reasons))


def design_for(scenario: Scenario, protocol: Optional[str] = None,
               progress: Optional[Callable[[int, float], None]] = None,
               design_file: Optional[PathLike] = None) -> Design:
    """
    Return the design a run of ``scenario`` needs.

    Return the design a run of ``scenario`` needs (H-infinity gains required when the protocol uses
    them, as its registry entry says).

    With ``design_file`` (the one design of a run, written by the process that started it) the
    design is loaded and checked (:func:`load_run_design`) instead of computed again.
    """
    protocol = protocol or scenario.protocol
    if design_file:
        return load_run_design(design_file, scenario, protocol)
    return compute_design(scenario.plant, scenario.graph, scenario.design,
                          need_hinf=protocol_class(protocol).needs_hinf(), progress=progress)


def load_run_design(path: PathLike, scenario: Scenario, protocol: Optional[str] = None) -> Design:
    """
    Load the design handed to this process and check it belongs to ``scenario``.

    The checks: its fingerprint equals the one of the scenario's design settings (plant,
    coupling bound of the graph, every weight and option), the cheap gains (K, F_o, P_s) match
    the design equations recomputed here, the H-infinity gains re-certify (as a cached gains
    file is checked), and the protocol finds every gain it needs. Raises DesignError otherwise.
    """
    d = load_design(path)
    settings, A, B = scenario.design, scenario.plant.A, scenario.plant.B
    fp = settings.fingerprint(A, B, scenario.graph.coupling_bound())
    if d.fingerprint != fp:
        raise DesignError(f'design file {path} was made for other settings (fingerprint '
                          f'{d.fingerprint}; scenario {scenario.name} has {fp}): start every '
                          'process of a run with the same scenario and design file')
    K, _, _ = lqr_gain(A, B, settings.Q, settings.R)
    F_o, _, _ = observer_gain(A, settings.Q_o, settings.R_o)
    P_s, _ = adaptive_lyapunov(A, B, K, F_o, settings.Q_s)
    _verify_loaded(d, path, K, F_o, P_s, A, settings)
    protocol_class(protocol or scenario.protocol).check_design(d)
    return d


def _is_design_dict(obj):
    """Return True for the JSON of a design this project wrote (the keys every design has)."""
    return isinstance(obj, dict) and {'K', 'c_min', 'fingerprint'} <= obj.keys()


def save_design(design: Design, path: PathLike) -> None:
    """
    Write a design as JSON, atomically, never replacing anything but an earlier design.

    The folder must exist; see :mod:`resilient_mas_ros.core.safe_files` for the rules.
    :raises UnsafePathError: ``path`` is a device, FIFO, directory, symlink or foreign file.
    """
    write_json_file(path, design.to_dict(), _is_design_dict, what='gains file')


def load_design(path: PathLike) -> Design:
    """Read a design written by :func:`save_design` (regular files only)."""
    try:
        return Design.from_dict(read_json_file(path, what='gains file'))
    except UnsafePathError:
        raise
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise DesignError(f'cannot read gains file {path}: {exc}') from None
