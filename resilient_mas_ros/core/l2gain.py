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
What the H-infinity certificate bounds, and measuring it (Theorems 2 and 4).

Per follower, the errors of the paper's eq. (29), ``e_i = xbar_i - xhat_i - delta_hat_i`` (the
measurable error (22)) and ``delta_tilde_i = delta_s_i - delta_hat_i``, obey

    [e; delta_tilde]' = A_F1 [e; delta_tilde] + d,   d = [ddelta_s/dt + B delta_a; ddelta_s/dt]

(Theorem 2: ``delta_a = 0``). Lemma 1 with the output feedback ``u_T = -[F2; -F1] e``
certifies ``int |w|^2 <= gamma^2 int |d|^2 + x_T(0)^T P x_T(0)`` with the performance output
``|w|^2 = x_T^T Qbar x_T + u_T^T Rbar u_T``, ``x_T = [e; delta_tilde]``, ``P`` the stabilizing
bounded-real Riccati solution at gamma (the Lemma 1 matrix). That is :data:`STATEMENT`:
a bound on fault-estimation errors, driven by the fault's *derivative*, not on the tracking
error ``x_i - x_0`` and not on the fault itself.

Only some ``d`` are fault signals: the input *channel* ``d = D p`` with ``p = ddelta_s/dt``
(``sensor``, ``D = [I; I]``), ``p = delta_a`` (``actuator``, ``D = [B; 0]``) or both (``both``).
:func:`channel_gain` computes the H-infinity norm of a channel per unit of ``|d|`` (at most
gamma), its peak frequency and direction; :func:`worst_input` builds that input, windowed;
:func:`empirical_ratio` measures ``sqrt(int |w|^2 / int |d|^2)`` from sampled signals (used by
``resilient-mas certify`` and by the report of a recording).
"""
from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple, TYPE_CHECKING

import numpy as np
from scipy.linalg import orth, solve_continuous_are
from scipy.optimize import minimize_scalar

from .certificate import closed_loop_f1, hinf_norm
from .protocols import certifiable_protocols, protocol_class

if TYPE_CHECKING:
    from .design import Design
    from .scenario import Scenario
    from .simulator import SimResult

STATEMENT = (
    'gamma bounds, per follower and from zero initial error, the L2 gain from the disturbance '
    "d_i = [d(delta_s_i)/dt + B delta_a_i; d(delta_s_i)/dt] of eq. (29) (the sensor fault's "
    'derivative and the actuator fault) to the estimation errors of (29), '
    'e_i = xbar_i - xhat_i - delta_hat_i and delta_tilde_i = delta_s_i - delta_hat_i '
    "(|w|^2 = x_T' Qbar x_T + u_T' Rbar u_T, x_T = [e_i; delta_tilde_i], u_T = -[F2; -F1] e_i); "
    'it bounds neither the gain from the fault itself nor the tracking error x_i - x_0.')

CHANNELS = ('sensor', 'actuator', 'both')


def performance_weight(F1: np.ndarray, F2: np.ndarray, Qbar: np.ndarray,
                       Rbar: np.ndarray) -> np.ndarray:
    """``Qt`` with ``|w|^2 = x_T^T Qt x_T`` (``Qbar + Cbar^T Kbar^T Rbar Kbar Cbar``)."""
    n = F1.shape[0]
    Kbar = np.vstack([F2, -F1])
    KC = np.hstack([Kbar, np.zeros((2 * n, n))])
    Qt = Qbar + KC.T @ Rbar @ KC
    return 0.5 * (Qt + Qt.T)


def storage_matrix(Acl: np.ndarray, Qt: np.ndarray, gamma: float) -> np.ndarray:
    """Stabilizing solution P of ``Acl^T P + P Acl + Qt + P P / gamma^2 = 0`` (Dbar = I)."""
    m = Acl.shape[0]
    P = solve_continuous_are(Acl, np.eye(m), Qt, -gamma ** 2 * np.eye(m))
    return 0.5 * (P + P.T)


def channel_matrix(channel: str, B: np.ndarray) -> np.ndarray:
    """``D`` with ``d = D p``: the physical input p of a channel enters eq. (29) through D."""
    n, m = B.shape
    I, Z = np.eye(n), np.zeros((n, m))
    if channel == 'sensor':
        return np.vstack([I, I])
    if channel == 'actuator':
        return np.vstack([B, np.zeros((n, m))])
    if channel == 'both':
        return np.block([[I, B], [I, Z]])
    raise ValueError(f'channel must be one of {CHANNELS}, got {channel!r}')


def _sigma(Acl: np.ndarray, Cz: np.ndarray, Q: np.ndarray, w: float) -> Any:
    G = Cz @ np.linalg.solve(1j * w * np.eye(Acl.shape[0]) - Acl, Q)
    return np.linalg.svd(G)


def channel_gain(A: np.ndarray, B: np.ndarray, F1: np.ndarray, F2: np.ndarray, Qbar: np.ndarray,
                 Rbar: np.ndarray, channel: str) -> Dict[str, Any]:
    """
    H-infinity norm of a channel per unit of ``|d|``, with its peak frequency and direction.

    Returns a dict: ``norm`` (Hamiltonian bisection), ``peak_frequency`` (rad/s, from a grid
    refined by a bounded scalar search; the singular value there matches ``norm``),
    ``peak_sigma``, ``d_direction`` (complex unit vector in d space, shape (2n,)).
    """
    Acl = closed_loop_f1(A, F1, F2)
    Qt = performance_weight(F1, F2, Qbar, Rbar)
    Cz = np.linalg.cholesky(Qt).T
    Q = orth(channel_matrix(channel, B))             # orthonormal basis of realizable d
    norm = hinf_norm(Acl, Q, Cz)
    ev = np.abs(np.linalg.eigvals(Acl))
    grid = np.concatenate([[0.0], np.logspace(np.log10(max(ev.min(), 1e-6)) - 3,
                                              np.log10(ev.max()) + 2, 2000)])
    sig = np.array([_sigma(Acl, Cz, Q, w)[1][0] for w in grid])
    k = int(np.argmax(sig))
    w_pk, s_pk = float(grid[k]), float(sig[k])
    if k > 0:
        lo, hi = grid[k - 1], grid[min(k + 1, grid.size - 1)]
        r = minimize_scalar(lambda w: -_sigma(Acl, Cz, Q, w)[1][0], bounds=(lo, hi),
                            method='bounded', options={'xatol': 1e-10 * max(1.0, hi)})
        if -r.fun > s_pk:
            w_pk, s_pk = float(r.x), float(-r.fun)
    _, _, Vh = _sigma(Acl, Cz, Q, w_pk)
    v = Vh[0].conj()
    v = v * np.exp(-1j * np.angle(v[np.argmax(np.abs(v))]))   # real when w = 0
    return {'channel': channel, 'norm': float(norm), 'peak_frequency': w_pk,
            'peak_sigma': s_pk, 'd_direction': Q @ v}


def tukey_window(t: np.ndarray, length: float, rise: float) -> np.ndarray:
    """1 on ``[rise, length - rise]``, raised-cosine ramps of ``rise`` s, 0 outside [0, length]."""
    t = np.asarray(t, dtype=float)
    w = np.ones_like(t)
    up = t < rise
    w[up] = 0.5 * (1 - np.cos(np.pi * t[up] / rise))
    down = t > length - rise
    w[down] = 0.5 * (1 - np.cos(np.pi * (length - t[down]) / rise))
    w[(t < 0) | (t > length)] = 0.0
    return w


def worst_input(gain: Dict[str, Any], B: np.ndarray, t: np.ndarray, length: float, rise: float,
                amplitude: float = 0.2) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return sampled fault signals realizing the channel's worst direction at its peak frequency.

    ``d(t) = amplitude * window(t) * Re(v e^{j w t})`` in the peak direction ``v``; returns
    ``(delta_s, delta_a)`` sampled at ``t`` (shapes (T, n), (T, m)): ``delta_s`` is the
    integral of the sensor part (trapezoid on ``t``), ``delta_a`` the actuator part.
    """
    n, m = B.shape
    D = channel_matrix(gain['channel'], B)
    v = gain['d_direction']
    v = v / np.linalg.norm(v)
    win = tukey_window(t, length, rise)
    phase = np.exp(1j * gain['peak_frequency'] * t)
    d = amplitude * win[:, None] * np.real(v[None, :] * phase[:, None])
    p = d @ np.linalg.pinv(D).T                     # exact: d lies in range(D)
    ds_dot = p[:, :n] if gain['channel'] in ('sensor', 'both') else np.zeros((t.size, n))
    if gain['channel'] == 'actuator':
        da = p
    elif gain['channel'] == 'both':
        da = p[:, n:]
    else:
        da = np.zeros((t.size, m))
    ds = np.zeros((t.size, n))
    ds[1:] = np.cumsum(0.5 * (ds_dot[1:] + ds_dot[:-1]) * np.diff(t)[:, None], axis=0)
    return ds, da


def empirical_ratio(t: np.ndarray, xbar: np.ndarray, xhat: np.ndarray, delta_hat: np.ndarray,
                    delta_s: np.ndarray, delta_a: np.ndarray, B: np.ndarray, Qt: np.ndarray,
                    gamma: Optional[float] = None,
                    P: Optional[np.ndarray] = None) -> Dict[str, Any]:
    """
    Measured L2 ratio of a run's own signals; arrays (N, T, n) / (N, T, m), t (T,).

    ``d`` on each interval [t_k, t_k+1] from the samples: ``(delta_s[k+1] - delta_s[k]) / dt``
    (the sensor fault linear between samples) and ``delta_a[k]`` (held, as the actuator
    applies it); ``int |w|^2`` by the trapezoid rule. Steps with a missing (NaN) sample are
    left out. With ``gamma`` and ``P`` also the certified bound
    ``sqrt(gamma^2 int |d|^2 + sum_i x_T,i(0)^T P x_T,i(0))`` on ``sqrt(int |w|^2)``.
    """
    t = np.asarray(t, dtype=float)
    e = xbar - xhat - delta_hat
    dtil = delta_s - delta_hat
    xT = np.concatenate([e, dtil], axis=-1)
    ok = np.all(np.isfinite(xT), axis=(0, 2)) & np.all(np.isfinite(delta_a), axis=(0, 2))
    seg = ok[:-1] & ok[1:]
    h = np.diff(t)
    w2 = np.einsum('ati,ij,atj->at', np.nan_to_num(xT), Qt, np.nan_to_num(xT))
    Ew = (0.5 * (w2[:, :-1] + w2[:, 1:]) * h)[:, seg].sum(axis=1)
    dds = np.diff(np.nan_to_num(delta_s), axis=1) / h[None, :, None]
    d1 = dds + np.einsum('ij,atj->ati', B, np.nan_to_num(delta_a)[:, :-1])
    d2 = np.einsum('ati,ati->at', d1, d1) + np.einsum('ati,ati->at', dds, dds)
    Ed = (d2 * h)[:, seg].sum(axis=1)
    out = {'energy_w': float(Ew.sum()), 'energy_d': float(Ed.sum()),
           'ratio': math.sqrt(Ew.sum() / Ed.sum()) if Ed.sum() > 0 else math.inf,
           'per_agent': [math.sqrt(a / b) if b > 0 else math.inf for a, b in zip(Ew, Ed)],
           'steps_used': int(seg.sum())}
    if gamma is not None and P is not None:
        first = int(np.argmax(ok)) if ok.any() else 0
        x0 = np.nan_to_num(xT[:, first])
        init = float(np.einsum('ai,ij,aj->', x0, P, x0))
        out['initial_term'] = init
        out['bound_w'] = math.sqrt(gamma ** 2 * Ed.sum() + init)
        out['measured_w'] = math.sqrt(Ew.sum())
    return out


def run_signals(res: SimResult, B: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray, np.ndarray]:
    """``(xbar, xhat, delta_hat, delta_s, delta_a)`` of a Theorem 2/4 :class:`SimResult`."""
    n = B.shape[0]
    blocks = list(res.protocol_blocks)
    z = res.protocol_state
    assert z is not None, 'the result holds no protocol states'
    xhat = z[:, :, blocks.index('xhat') * n:(blocks.index('xhat') + 1) * n]
    dhat = z[:, :, blocks.index('delta_hat') * n:(blocks.index('delta_hat') + 1) * n]
    return res.xbar, xhat, dhat, res.delta_s, res.delta_a


def certify(scenario: Scenario, design: Design, channel: Optional[str] = None,
            length: float = 60.0, rise: float = 10.0, tail: float = 30.0,
            progress: Any = None) -> Dict[str, Any]:
    """
    Measure the L2 ratio of the sampled closed loop for ``channel``.

    Drive the sampled closed loop (the in-process simulator, every follower) with the
    worst-direction input of ``channel`` and measure the L2 ratio it achieves.

    The protocol is the scenario's, one with ``hinf_channels`` (theorem2, theorem4); the
    default channel is its :meth:`~.protocols.LinearProtocol.certify_channel` (``sensor`` for
    theorem2, ``both`` for theorem4). Followers and leader start at zero, so the
    errors start at zero (the certificate's setting). Returns a JSON-ready dict.
    """
    from .errors import ScenarioError
    from .scenario import parse_scenario
    from .simulator import simulate

    protocol = scenario.protocol
    if protocol not in certifiable_protocols():
        raise ScenarioError('protocol', f'certify needs an H-infinity protocol '
                            f'{certifiable_protocols()}, the scenario runs {protocol!r}')
    channel = channel or protocol_class(protocol).certify_channel()
    if channel not in CHANNELS:
        raise ValueError(f'channel must be one of {CHANNELS}, got {channel!r}')
    if not 0 < 2 * rise <= length:
        raise ValueError(f'need 0 < 2 rise <= length, got rise {rise}, length {length}')
    design.require_hinf(protocol)
    F1, F2, cert = design.F1, design.F2, design.hinf_certificate
    assert F1 is not None and F2 is not None and cert is not None    # require_hinf checked it
    plant, st = scenario.plant, scenario.design
    A, B = plant.A, plant.B
    n, m, N = plant.n, plant.m, scenario.num_followers
    gain = channel_gain(A, B, F1, F2, st.Qbar, st.Rbar, channel)
    dt = scenario.dt
    K = int(round((length + tail) / dt))
    t = np.arange(K + 1) * dt
    ds, da = worst_input(gain, B, t, length, rise)
    raw = dict(scenario.raw)
    raw['faults'] = [
        {'agents': 'all', 'channel': 'sensor', 'profile': 'samples', 'times': t.tolist(),
         'values': ds.tolist()},
        {'agents': 'all', 'channel': 'actuator', 'profile': 'samples', 'times': t.tolist(),
         'values': da.tolist()}]
    raw['initial'] = dict(raw.get('initial') or {}, leader=[0.0] * n,
                          followers=[[0.0] * n] * N)
    raw['simulation'] = dict(raw.get('simulation') or {}, duration=K * dt)
    sc = parse_scenario(raw, scenario.source)
    res = simulate(sc, design, progress=progress)
    Qt = performance_weight(F1, F2, st.Qbar, st.Rbar)
    meas = empirical_ratio(res.t, *run_signals(res, B), B, Qt)
    return {'scenario': scenario.name, 'protocol': protocol, 'channel': channel,
            'dt': dt, 'window_length': length, 'window_rise': rise, 'tail': tail,
            'peak_frequency': gain['peak_frequency'],
            'direction': [complex(c) for c in gain['d_direction']],
            'channel_norm': gain['norm'], 'gamma_achieved': cert.gamma_achieved,
            'gamma_certified': cert.gamma, 'measured_ratio': meas['ratio'],
            'measured_per_agent': meas['per_agent'], 'statement': STATEMENT, 'm': m}
