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
The compiled step loop of the batched simulator (numba), for teams whose faults are linear.

Linear: every fault known ahead (a function of time, or a seeded stream drawn before the loop)
or a gain on its signal (loss of effectiveness). One call runs a stretch of such a run
(:func:`.simulator._simulate_compiled`): the leader, every follower's protocol and plant, step
after step, in the operations of :meth:`.protocols.Protocol.step` and
:meth:`.plant.DiscretePlant.step` (shared vector, the sum over in-neighbours in the protocol's
order, one step matrix, the plant's ZOH step). Inside, the team is held component-major (one
row of N values per state component), so every product runs over all followers at once in SIMD
lanes; each follower's sums still run in a fixed order over its matrix columns (no fast-math:
no reordering, no fused multiply-add), so the bits do not depend on the CPU and differ from the
agents engine's BLAS products only in rounding (about 1e-13 over the paper runs; tested). The
results go to the agent-major arrays of a SimResult a block of steps at a time, so the writes
stay in cache.

numba compiles the loop on its first call in a process and caches the machine code beside this
file (``__pycache__``): later processes load it in milliseconds. Imported only by the batched
engine: the ROS nodes never pay numba's import.
"""
import numba
import numpy as np

A = np.ndarray
#: steps per block between the component-major work arrays and the agent-major results
BLOCK = 256


@numba.njit(cache=True, nogil=True)
def run_team(k0: int, k1: int, Ml: A, Mc: A, Sc: A, nbr_ptr: A, nbr_idx: A, nbr_w: A,
             pinned: A, Pc: A, ds: A, da: A, gs: A, ga: A, x0: A, x: A, z: A, u: A) -> None:
    """
    Step the leader and the team from step ``k0`` to ``k1`` (rows k0+1 .. k1), in place.

    Parameters
    ----------
    k0 : int
        First step (0 <= k0 <= k1 < T); rows up to k0 must hold the states.
    k1 : int
        Step to stop at: rows k0+1 .. k1 are written.
    Ml : (n, c) array
        The leader's step matrix (its input is zero: only the first n columns act).
    Mc : (w + 2n, nz + m, N) array
        Follower i's protocol step matrix ``M_i[r, c]`` at ``[c, r, i]``
        (``[z'; u] = M [z; xbar; nu; x_0]``, w = nz + n).
    Sc : (w, n, N) array
        Follower i's shared matrix ``S_i[r, c]`` at ``[c, r, i]`` (``s = S [z; xbar]``).
    nbr_ptr : (N + 1,) int array
        Follower i's in-neighbours are ``nbr_idx[nbr_ptr[i]:nbr_ptr[i + 1]]``.
    nbr_idx : int array
        In-neighbours (0-based), in the order follower i's protocol sums them.
    nbr_w : array
        Their weights ``a_ij``.
    pinned : (N,) bool array
        Whether follower i reads the leader.
    Pc : (n + m, n) array
        The plant's ``[Phi, Gamma][r, c]`` at ``[c, r]``.
    ds : (N, T, n) array
        Sensor faults known ahead; with ``gs``, the whole sensor fault is written over them.
    da : (N, T, m) array
        Actuator faults known ahead; with ``ga``, as ``ds``.
    gs : (N, T, n) or (N, 0, n) array
        Gains on the true state (loss of effectiveness): sensor fault ``gs * x + ds``; no
        gains when empty.
    ga : (N, T, m) or (N, 0, m) array
        Gains on the commanded input: actuator fault ``ga * u + da``; none when empty.
    x0 : (T, n) array
        Leader states.
    x : (N, T, n) array
        True states.
    z : (N, T, nz) array
        Protocol states.
    u : (N, T, m) array
        Commanded inputs (row k: the input of step k).

    The measurements ``x + ds`` and applied inputs ``u + da`` are not stored: the result makes
    them from these, the same floats.

    """
    N, n = x.shape[0], x.shape[2]
    nz, m = z.shape[2], u.shape[2]
    has_gs, has_ga = gs.shape[1] > 0, ga.shape[1] > 0
    w = nz + n
    rows = nz + m
    cols = w + 2 * n
    V = np.zeros((cols, N))           # [z; xbar; nu; x_0] of every follower, component-major
    X = np.empty((n, N))
    SH = np.empty((n, N))             # the shared vectors of this step
    OUT = np.empty((rows, N))
    XB = np.empty((n + m, N))         # [x; ubar] of the plant step
    for i in range(N):
        for r in range(n):
            X[r, i] = x[i, k0, r]
        for r in range(nz):
            V[r, i] = z[i, k0, r]
    L = min(BLOCK, max(k1 - k0, 1))
    b_ds = np.empty((L, n, N))
    b_da = np.empty((L, m, N))
    b_gs = np.zeros((L if has_gs else 0, n, N))
    b_ga = np.zeros((L if has_ga else 0, m, N))
    b_x = np.empty((L, n, N))         # x, z of steps k+1 and u of step k
    b_z = np.empty((L, nz, N))
    b_u = np.empty((L, m, N))
    for kb in range(k0, k1, L):
        nb = min(L, k1 - kb)
        for i in range(N):            # this block's faults, component-major
            for q in range(nb):
                for r in range(n):
                    b_ds[q, r, i] = ds[i, kb + q, r]
                for r in range(m):
                    b_da[q, r, i] = da[i, kb + q, r]
                if has_gs:
                    for r in range(n):
                        b_gs[q, r, i] = gs[i, kb + q, r]
                if has_ga:
                    for r in range(m):
                        b_ga[q, r, i] = ga[i, kb + q, r]
        for q in range(nb):
            k = kb + q
            for r in range(n):        # the leader: x_0' = Ml [x_0; 0]
                acc = 0.0
                for c in range(n):
                    acc += Ml[r, c] * x0[k, c]
                x0[k + 1, r] = acc
            if has_gs:                # the sensor fault: g x + the known part
                for r in range(n):
                    for i in range(N):
                        b_ds[q, r, i] = b_gs[q, r, i] * X[r, i] + b_ds[q, r, i]
            for r in range(n):
                for i in range(N):
                    V[nz + r, i] = X[r, i] + b_ds[q, r, i]
            for r in range(n):        # s_i = S_i [z_i; xbar_i]
                for i in range(N):
                    SH[r, i] = 0.0
            for c in range(w):
                for r in range(n):
                    for i in range(N):
                        SH[r, i] += Sc[c, r, i] * V[c, i]
            for i in range(N):        # nu_i = sum_j a_ij s_j; x_0 where pinned
                for r in range(n):
                    V[w + r, i] = 0.0
                for p in range(nbr_ptr[i], nbr_ptr[i + 1]):
                    j = nbr_idx[p]
                    a = nbr_w[p]
                    for r in range(n):
                        V[w + r, i] += a * SH[r, j]
                if pinned[i]:
                    for r in range(n):
                        V[w + n + r, i] = x0[k, r]
            for r in range(rows):     # [z'; u] = M_i [z; xbar; nu; x_0]
                for i in range(N):
                    OUT[r, i] = 0.0
            for c in range(cols):
                for r in range(rows):
                    for i in range(N):
                        OUT[r, i] += Mc[c, r, i] * V[c, i]
            for r in range(n):
                for i in range(N):
                    XB[r, i] = X[r, i]
            if has_ga:                # the actuator fault: g u + the known part
                for r in range(m):
                    for i in range(N):
                        b_da[q, r, i] = b_ga[q, r, i] * OUT[nz + r, i] + b_da[q, r, i]
            for r in range(m):
                for i in range(N):
                    b_u[q, r, i] = OUT[nz + r, i]
                    XB[n + r, i] = OUT[nz + r, i] + b_da[q, r, i]
            for r in range(nz):
                for i in range(N):
                    V[r, i] = OUT[r, i]
                    b_z[q, r, i] = OUT[r, i]
            for r in range(n):        # x' = Phi x + Gamma ubar
                for i in range(N):
                    X[r, i] = 0.0
            for c in range(n + m):
                for r in range(n):
                    p_rc = Pc[c, r]
                    for i in range(N):
                        X[r, i] += p_rc * XB[c, i]
            for r in range(n):
                for i in range(N):
                    b_x[q, r, i] = X[r, i]
        for i in range(N):            # the block, agent-major
            for q in range(nb):
                k = kb + q
                for r in range(n):
                    x[i, k + 1, r] = b_x[q, r, i]
                for r in range(nz):
                    z[i, k + 1, r] = b_z[q, r, i]
                for r in range(m):
                    u[i, k, r] = b_u[q, r, i]
                if has_gs:
                    for r in range(n):
                        ds[i, k, r] = b_ds[q, r, i]
                if has_ga:
                    for r in range(m):
                        da[i, k, r] = b_da[q, r, i]


def warm_up() -> None:
    """
    Compile :func:`run_team` now, for the argument types the simulator passes.

    On a 1-step team of one follower; once per checkout (bootstrap), as the code is cached.
    """
    f, i, b = np.float64, np.int64, np.bool_
    run_team(0, 1, np.eye(1, dtype=f), np.zeros((3, 1, 1), f), np.zeros((1, 1, 1), f),
             np.zeros(2, i), np.zeros(0, i), np.zeros(0, f), np.zeros(1, b), np.zeros((2, 1), f),
             np.zeros((1, 2, 1), f), np.zeros((1, 2, 1), f), np.zeros((1, 0, 1), f),
             np.zeros((1, 0, 1), f), np.zeros((2, 1), f),
             np.zeros((1, 2, 1), f), np.zeros((1, 2, 0), f), np.zeros((1, 2, 1), f))
