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
Independent exact continuous-time reference of the paper example (docs/method.md 3, 5).

The centralized closed loop (leader, followers, protocol states and a fault exosystem
w = [sin t, cos t, t, 1]) is linear and autonomous, so it is solved exactly with expm. Used by
the simulator tests and by benchmarks/discretization_study.py.
"""
import numpy as np
from scipy.linalg import expm

NBLOCKS = {'standard': 0, 'theorem1': 3, 'theorem2': 2, 'theorem3': 3, 'theorem4': 2}


def exo_faults(name):
    """(delta_s(w), delta_a(w)) of the scenario as linear maps of w = [sin t, cos t, t, 1]."""
    if name in ('paper_theorem3', 'paper_theorem1'):
        amp_a = 0.5 if name == 'paper_theorem3' else 0.0
        return (lambda w: 0.5 * w[0] * np.ones(4)), (lambda w: np.array([amp_a * w[0]]))
    if name in ('paper_theorem4', 'paper_theorem2'):
        amp_a = 0.1 if name == 'paper_theorem4' else 0.0
        return (lambda w: np.array([0.2 * w[2], 0.0, 0.0, 0.0])), \
            (lambda w: np.array([amp_a * w[0]]))
    assert name == 'no_faults'
    return (lambda w: np.zeros(4)), (lambda w: np.zeros(1))


def central_matrix(proto, d, sc, sens, act):
    """State matrix of the whole network, from the docs/method.md section 3 equations."""
    A, B = sc.plant.A, sc.plant.B
    adj, g = sc.graph.adjacency, sc.graph.pinning
    n, N = A.shape[0], len(g)
    nz = NBLOCKS[proto] * n
    K, c = d.K, d.c
    Ps2, Ps4 = d.P_s[:n, n:], d.P_s[n:, n:]
    PF21, PF23 = d.P_F2[:n, :n], d.P_F2[n:, :n]

    def f(X):
        x0 = X[:n]
        xs = X[n:n + N * n].reshape(N, n)
        zs = X[n + N * n:n + N * n + N * nz].reshape(N, nz)
        w = X[-4:]
        xbar = xs + sens(w)
        dX = np.zeros_like(X)
        dX[:n] = A @ x0
        dxs = dX[n:n + N * n].reshape(N, n)
        dzs = dX[n + N * n:n + N * n + N * nz].reshape(N, nz)
        for i in range(N):
            if proto == 'standard':
                u = c * K @ (sum(adj[i, j] * (xbar[j] - xbar[i]) for j in range(N))
                             + g[i] * (x0 - xbar[i]))
            elif proto == 'theorem1':
                xh, r, dh = zs[i, :n], zs[i, n:2 * n], zs[i, 2 * n:]
                xt = xbar[i] - r
                u = -K @ xh
                dzs[i, :n] = d.F_o @ (xt - xh) + (A - B @ K) @ xh - dh
                dzs[i, n:2 * n] = A @ r + c * d.F_o @ (
                    sum(adj[i, j] * (zs[j, n:2 * n] - r) for j in range(N)) + g[i] * (x0 - r))
                dzs[i, 2 * n:] = Ps4 @ xh + Ps2.T @ xt - d.a_s * dh
            else:
                xh, dl = zs[i, :n], zs[i, n:2 * n]
                eh = sum(adj[i, j] * (zs[j, :n] - xh) for j in range(N)) + g[i] * (x0 - xh)
                e = xbar[i] - xh - dl
                u = c * K @ eh
                dzs[i, :n] = A @ xh + c * B @ K @ eh + (d.F1 + d.F2) @ e
                dzs[i, n:2 * n] = -d.F1 @ e
                if proto == 'theorem3':
                    dzs[i, :n] += zs[i, 2 * n:]
                    dzs[i, 2 * n:] = PF21 @ e - PF23.T @ dl - d.a_d * zs[i, 2 * n:]
            dxs[i] = A @ xs[i] + B @ (u + act(w))
        dX[-4:] = [w[1], -w[0], w[3], 0.0]
        return dX

    dim = n + N * n + N * nz + 4
    return np.column_stack([f(col) for col in np.eye(dim)])


def continuous_index(proto, d, sc, name, duration, h=0.01):
    """Exact continuous-time Index(t) at t = 0, h, 2h, ... (protocol states start at zero)."""
    sens, act = exo_faults(name)
    M = central_matrix(proto, d, sc, sens, act)
    n, N = sc.plant.n, sc.num_followers
    nz = NBLOCKS[proto] * n
    X = np.concatenate([sc.leader_x0, sc.followers_x0.ravel(), np.zeros(N * nz),
                        [0.0, 1.0, 0.0, 1.0]])
    E = expm(M * h)
    T = int(round(duration / h)) + 1
    comps = list(sc.index_components)
    idx = np.empty(T)
    states = np.empty((N, T, n))
    for k in range(T):
        states[:, k] = X[n:n + N * n].reshape(N, n)
        idx[k] = np.abs(states[:, k][:, comps] - X[:n][comps]).sum()
        X = E @ X
    return np.arange(T) * h, idx, error_abscissa(M, proto, n, N), states


def error_abscissa(M, proto, n, N):
    """
    Return the max Re eig of the tracking-error dynamics (leader and fault exosystem removed).

    Coordinates: x_i - x_0, and x_0 subtracted from the protocol blocks that estimate
    absolute states (r of Theorem 1, xhat of Theorems 2-4). The error dynamics must not
    depend on x_0 at all (that is what makes tracking exact without faults); checked here.
    """
    nb = NBLOCKS[proto]
    absolute = {'theorem1': (1,), 'theorem2': (0,), 'theorem3': (0,), 'theorem4': (0,)}
    dim = M.shape[0]
    T = np.eye(dim)
    for i in range(N):
        T[n + i * n:n + (i + 1) * n, :n] = -np.eye(n)
        for b in absolute.get(proto, ()):
            r0 = n + N * n + i * nb * n + b * n
            T[r0:r0 + n, :n] = -np.eye(n)
    Mt = T @ M @ np.linalg.inv(T)
    err = slice(n, dim - 4)
    leak = np.linalg.norm(Mt[err, :n]) / np.linalg.norm(M)
    assert leak < 1e-12, f'{proto}: error dynamics depend on the leader state ({leak:.2e})'
    return float(np.max(np.linalg.eigvals(Mt[err, err]).real))


def window_mean(t, index, a, b):
    sel = (t >= a - 1e-9) & (t <= b + 1e-9)
    return float(np.mean(index[sel]))
