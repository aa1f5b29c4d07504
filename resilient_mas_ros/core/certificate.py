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
The H-infinity part of the design (paper Lemma 1; docs/method.md section 6).

Static output feedback ``Kbar = [F2; -F1]`` for the augmented system (30)
``Abar = [[A, -A], [0, 0]]``, ``Bbar = Dbar = I_2n``, ``Cbar = [I_n, 0]``, found by one of
:data:`HINF_METHODS` and returned with a certificate (:class:`HinfCertificate`): closed loop
``A_F1 = [[A - F2, -A], [F1, 0]]`` Hurwitz, achieved L2 gain, Lemma 1 residuals at a certified
gamma. Pure numerics: no files, no scenario.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any, Callable, Optional, Tuple

import numpy as np

from .errors import DesignError
from .lazy import scipy_linalg

HINF_METHODS = ('pole_placement', 'gamma_min', 'iteration')
# Relative residual below which a Riccati / Lemma 1 equation counts as satisfied.
RESIDUAL_TOL = 1e-8


def symmetric(X: np.ndarray) -> np.ndarray:
    """Return the symmetric part of ``X``."""
    return 0.5 * (X + X.T)


def relative_residual(R: np.ndarray, *scale: np.ndarray) -> float:
    """Return ``|R| / max(1, |S| for S in scale)`` (Frobenius norms)."""
    den = max([1.0] + [float(np.linalg.norm(S)) for S in scale])
    return float(np.linalg.norm(R) / den)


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
    Cz = np.linalg.cholesky(symmetric(Qt)).T
    g_ach = hinf_norm(Acl, Dbar, Cz)
    gamma = g_ach * (1.0 + margin)
    try:
        P = symmetric(scipy_linalg().solve_continuous_are(Acl, Dbar, Qt,
                                                          -gamma ** 2 * np.eye(2 * n)))
    except (np.linalg.LinAlgError, ValueError) as exc:
        reasons.append(f'bounded-real Riccati equation at gamma={gamma:.4g} failed: {exc}')
        return HinfCertificate(False, g_ach, gamma, max_re, nan, nan, nan, reasons)
    M = Rbar @ Kbar @ Cbar - Bbar.T @ P
    Rinv = np.linalg.inv(Rbar)
    r20 = relative_residual(Kbar @ Cbar - Rinv @ (Bbar.T @ P + M), Kbar)
    lhs = (P @ Abar + Abar.T @ P + Qbar + P @ Dbar @ Dbar.T @ P / gamma ** 2
           + M.T @ Rinv @ M - P @ Bbar @ Rinv @ Bbar.T @ P)
    r21 = relative_residual(lhs, P, Qbar)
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
        np.linalg.cholesky(symmetric(Reff))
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
            P = symmetric(scipy_linalg().solve_continuous_are(
                Abar, np.eye(2 * n), Qbar + M.T @ Rinv @ M, Reff))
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
        return hinf_norm(Acl, Dbar, np.linalg.cholesky(symmetric(Qt)).T, tol=1e-6)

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
            P = symmetric(scipy_linalg().solve_continuous_are(
                Acl, np.eye(2 * n), Qt, -g ** 2 * np.eye(2 * n)))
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
