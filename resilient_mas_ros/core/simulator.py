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
In-process network simulator: leader + N followers in one process.

The exchange semantics are exactly those of the distributed system (lockstep mode): fixed
step dt; at step k every follower measures, publishes its shared vector, then uses the step-k
shared vectors of its in-neighbors (held over the step) and the leader's x_0[k] if pinned.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Optional, Tuple, TYPE_CHECKING

import numpy as np
from scipy import sparse

from .agents import FollowerAgent, LeaderAgent
from .metrics import index_statistics, performance_index, tracking_statistics

if TYPE_CHECKING:   # annotations only (importing them here would make cycles)
    from .design import Design
    from .scenario import Scenario


@dataclass
class SimResult:
    """
    Time series of one run.

    Shapes: T = steps + 1 samples, N followers, n states, m inputs.

    Attributes
    ----------
    t : (T,)                 x0 : (T, n)
    x, xbar, delta_s : (N, T, n)
    u, ubar, delta_a : (N, T, m)   (the last sample repeats the last step's values)
    estimates : dict label -> (N, T, n)
    index : (T,)
    protocol_state : (N, T, nz)   every protocol state (blocks ``protocol_blocks``, each n)

    ``xbar`` and ``ubar`` are ``x + delta_s`` and ``u + delta_a``, the floats every engine
    computes them as; an engine may leave them out (None: the batched engine's linear path,
    whose largest results they would be) and they are then made when first read.

    """

    protocol: str
    t: np.ndarray
    x0: np.ndarray
    x: np.ndarray
    _xbar: Optional[np.ndarray]
    delta_s: np.ndarray
    u: np.ndarray
    _ubar: Optional[np.ndarray]
    delta_a: np.ndarray
    estimates: dict
    index: np.ndarray
    index_components: tuple
    meta: dict = field(default_factory=dict)
    protocol_state: Optional[np.ndarray] = None
    protocol_blocks: Tuple[str, ...] = ()

    @property
    def xbar(self) -> np.ndarray:
        """Return the corrupted measurements ``x + delta_s`` (N, T, n)."""
        if self._xbar is None:
            self._xbar = self.x + self.delta_s
        return self._xbar

    @property
    def ubar(self) -> np.ndarray:
        """Return the applied inputs ``u + delta_a`` (N, T, m)."""
        if self._ubar is None:
            self._ubar = self.u + self.delta_a
        return self._ubar

    def statistics(self) -> dict:
        """Index statistics and per-agent tracking errors as a JSON-ready dict."""
        s = index_statistics(self.t, self.index)
        s['protocol'] = self.protocol
        s['tracking'] = tracking_statistics(self.t, self.x, self.x0, self.index_components)
        return s

    def arrays(self) -> Dict[str, np.ndarray]:
        """Flat dict of arrays for ``numpy.savez``."""
        d = {'t': self.t, 'x0': self.x0, 'x': self.x, 'xbar': self.xbar, 'delta_s': self.delta_s,
             'u': self.u, 'ubar': self.ubar, 'delta_a': self.delta_a, 'index': self.index}
        for k, v in self.estimates.items():
            d['est_' + k] = v
        return d


ENGINES = ('batched', 'agents')


def simulate(scenario: Scenario, design: Design, protocol: Optional[str] = None,
             progress: Optional[Callable[[int, int], None]] = None, dt: Optional[float] = None,
             steps: Optional[int] = None, engine: str = 'batched',
             compiled: Optional[bool] = None) -> SimResult:
    """
    Run the scenario in one process; returns a :class:`SimResult`.

    ``engine='agents'`` steps one :class:`FollowerAgent` object after the other, exactly as the
    ROS nodes do. ``engine='batched'`` (default, ~4x faster) assembles the same protocol
    objects' discrete-time matrices and the graph weights into one network matrix and steps all
    followers with one product per step; the fault channels are the agents' own. Both give the
    same numbers to rounding (~2e-13 over the 30 s paper runs; tested). When every fault is
    known ahead (a function of time, or noise: its draws made before the loop) the batched
    engine takes its linear path, whose loop is compiled (:mod:`.kernels`, numba) unless
    ``compiled=False`` (the numpy loop; also the one used when numba cannot be imported); the
    compiled loop also takes a loss of effectiveness (a gain on the signal). ``meta['loop']``
    says which loop ran; a stuck fault, or a gain without the compiled loop, takes the general
    per-step path.
    ``progress(k, steps)`` is called about 100 times if given.
    """
    protocol = protocol or scenario.protocol
    dt = float(dt or scenario.dt)
    steps = int(steps if steps is not None else round(scenario.duration / dt))
    if engine == 'batched':
        return _simulate_batched(scenario, design, protocol, dt, steps, progress, compiled)
    if engine != 'agents':
        raise ValueError(f'engine must be one of {ENGINES}, got {engine!r}')
    p = scenario.plant
    n, m, N = p.n, p.m, scenario.num_followers
    leader = LeaderAgent(scenario, dt)
    agents = [FollowerAgent(scenario, design, i, protocol, dt) for i in scenario.graph.agent_ids]
    T = steps + 1
    # Python lists of per-step arrays are cheaper to fill than numpy slice assignment.
    x0: Any
    x: Any
    xbar: Any
    ds: Any
    z: Any
    u: Any
    ub: Any
    da: Any
    x0, x, xbar, ds, z = [], [[] for _ in agents], [[] for _ in agents], \
        [[] for _ in agents], [[] for _ in agents]
    u, ub, da = [[] for _ in agents], [[] for _ in agents], [[] for _ in agents]
    every = max(1, steps // 100)
    pinned = [a.protocol.needs_leader for a in agents]
    rng_agents = list(enumerate(agents))
    for k in range(T):
        xl = leader.x
        x0.append(xl)
        for i, a in rng_agents:
            x[i].append(a.plant.x)
            xbar[i].append(a.measure(k))
            ds[i].append(a.delta_s)
            z[i].append(a.protocol.z)
        if k == steps:
            break
        shared = {a.agent_id: a.shared() for a in agents}
        for i, a in rng_agents:
            uk, ubk, dak = a.advance(k, shared, xl if pinned[i] else None)
            u[i].append(uk)
            ub[i].append(ubk)
            da[i].append(dak)
        leader.advance()
        if progress is not None and k % every == 0:
            progress(k, steps)
    if progress is not None:
        progress(steps, steps)

    def stack(rows, width):
        out = np.empty((N, T, width))
        for i in range(N):
            out[i, :len(rows[i])] = rows[i] if rows[i] else 0.0
        return out

    x0 = np.array(x0)
    x, xbar, ds = stack(x, n), stack(xbar, n), stack(ds, n)
    u, ub, da = stack(u, m), stack(ub, m), stack(da, m)
    # the last sample repeats the last step's input, so every series has T samples
    u[:, steps], ub[:, steps], da[:, steps] = u[:, steps - 1], ub[:, steps - 1], da[:, steps - 1]
    nz = agents[0].protocol.nz
    zz = stack(z, nz) if nz else np.zeros((N, T, 0))
    est = {lb: zz[:, :, sl].copy() for lb, sl in agents[0].protocol.estimate_layout}
    t = np.arange(T) * dt
    idx = performance_index(x, x0, scenario.index_components)
    return SimResult(protocol, t, x0, x, xbar, ds, u, ub, da, est, idx,
                     scenario.index_components,
                     meta={'scenario': scenario.name, 'dt': dt, 'steps': steps,
                           'seed': scenario.seed},
                     protocol_state=zz, protocol_blocks=agents[0].protocol.state_blocks)


def _fault_groups(channels):
    """
    Group channels whose faults depend on time alone and are identical.

    Returns ``[(channel, rows)]`` (one evaluation per group and step serves all its agents), or
    None when some channel depends on its signal or has state (then every agent is evaluated).
    """
    if not all(c.time_only for c in channels):
        return None
    groups = {}
    for i, c in enumerate(channels):
        if c.faults:
            groups.setdefault(c.signature(), (c, []))[1].append(i)
    return [(c, rows if len(rows) < len(channels) else slice(None))
            for c, rows in groups.values()]


def _corrupt(channels, groups, t, Y, D, out):
    """
    Apply every agent's fault channel to the rows of ``Y``: ``D`` = faults, ``out = Y + D``.

    With ``groups`` (see :func:`_fault_groups`) one evaluation serves a whole group.
    """
    if groups is None:
        for i, c in enumerate(channels):
            out[i], D[i] = c.apply(t, Y[i])
    else:
        for c, rows in groups:
            D[rows] = c.apply(t, Y[0])[1]
        np.add(Y, D, out=out)


def _network_matrix(protos, n, nz, m):
    """
    One matrix for the whole network's protocol step, from each agent's own matrices.

    Maps ``[z_1; xbar_1; ...; z_N; xbar_N; x_0]`` to ``[z_1'; u_1; ...; z_N'; u_N]``: agent
    i's ``[z'; u] = M_i [z_i; xbar_i; nu_i; x_0]`` with ``nu_i = sum_j a_ij S_j [z_j; xbar_j]``
    (``S_j`` maps to the vector j shares) and ``x_0`` only where pinned.
    """
    N = len(protos)
    w = nz + n
    big = np.zeros((N * (nz + m), N * w + n))
    for i, q in enumerate(protos):
        rows = slice(i * (nz + m), (i + 1) * (nz + m))
        M = q.step_matrix
        big[rows, i * w:(i + 1) * w] += M[:, :w]
        for j, a in q.in_weights.items():
            big[rows, (j - 1) * w:j * w] += a * (M[:, w:w + n] @ protos[j - 1].shared_matrix)
        if q.needs_leader:
            big[rows, N * w:] = M[:, w + n:]
    return big


#: Above this many network states the step matrices are sparse (scipy CSR); below it a dense
#: product is cheaper than the sparse call overhead.
DENSE_MAX_STATES = 160


def _operator(M):
    """
    Return ``M`` as CSR when it is large, else as a dense array.

    ``M`` (dense or sparse) as CSR when it is large (the graph makes it mostly zeros), else as a
    dense array.
    """
    if max(M.shape) > DENSE_MAX_STATES:
        return sparse.csr_matrix(M)
    return M.toarray() if sparse.issparse(M) else np.asarray(M)


def compiled_loop_available() -> bool:
    """Return True when numba imports (the batched engine's linear path is then compiled)."""
    try:
        from . import kernels  # noqa: F401
    except ImportError:
        return False
    return True


def _simulate_batched(scenario, design, protocol, dt, steps, progress, compiled=None):
    """All followers in one product per step; same agents, faults and matrices as 'agents'."""
    p = scenario.plant
    leader = LeaderAgent(scenario, dt)
    agents = [FollowerAgent(scenario, design, i, protocol, dt) for i in scenario.graph.agent_ids]
    if all(a.sensor.linear and a.actuator.linear for a in agents):
        if compiled is None:
            compiled = compiled_loop_available()
        if compiled and steps > 0:
            return _simulate_compiled(scenario, protocol, dt, steps, progress, leader, agents)
        if all(a.sensor.ahead and a.actuator.ahead for a in agents):
            return _simulate_linear(scenario, protocol, dt, steps, progress, leader, agents)
    n, m, N = p.n, p.m, scenario.num_followers
    protos = [a.protocol for a in agents]
    nz = protos[0].nz
    big = _operator(_network_matrix(protos, n, nz, m))
    v = np.zeros(big.shape[1])                         # [z_1; xbar_1; ...; z_N; xbar_N; x_0]
    vzx = v[:N * (nz + n)].reshape(N, nz + n)          # views into v
    vx0 = v[N * (nz + n):]
    Mp = agents[0].plant.step_matrix                   # [Phi, Gamma] of the ZOH plant
    PhiT, GamT = Mp[:, :n].T.copy(), Mp[:, n:].T.copy()
    X = np.array([a.plant.x for a in agents])
    Z = np.zeros((N, nz))
    sens = [a.sensor for a in agents]
    acts = [a.actuator for a in agents]
    T = steps + 1
    x0s = np.empty((T, n))
    xs, xbars, dss = np.empty((T, N, n)), np.empty((T, N, n)), np.empty((T, N, n))
    zs = np.empty((T, N, nz))
    us, ubs, das = np.empty((T, N, m)), np.empty((T, N, m)), np.empty((T, N, m))
    Xbar, Ds = np.empty((N, n)), np.zeros((N, n))
    Ub, Da = np.empty((N, m)), np.zeros((N, m))
    sens_groups = _fault_groups(sens)
    act_groups = _fault_groups(acts)
    every = max(1, steps // 100)
    for k in range(T):
        t = k * dt
        x0 = leader.x
        _corrupt(sens, sens_groups, t, X, Ds, Xbar)
        x0s[k], xs[k], xbars[k], dss[k], zs[k] = x0, X, Xbar, Ds, Z
        if k == steps:
            break
        vzx[:, :nz] = Z
        vzx[:, nz:] = Xbar
        vx0[:] = x0
        out = (big @ v).reshape(N, nz + m)
        Z, U = out[:, :nz], out[:, nz:]
        _corrupt(acts, act_groups, t, U, Da, Ub)
        us[k], ubs[k], das[k] = U, Ub, Da
        X = X @ PhiT + Ub @ GamT
        leader.advance()
        if progress is not None and k % every == 0:
            progress(k, steps)
    if progress is not None:
        progress(steps, steps)
    us[steps], ubs[steps], das[steps] = us[steps - 1], ubs[steps - 1], das[steps - 1]

    def agent_major(a):
        return np.ascontiguousarray(a.transpose(1, 0, 2))

    x = agent_major(xs)
    zz = agent_major(zs)
    est = {lb: zz[:, :, sl].copy() for lb, sl in protos[0].estimate_layout}
    t = np.arange(T) * dt
    idx = performance_index(x, x0s, scenario.index_components)
    return SimResult(protocol, t, x0s, x, agent_major(xbars), agent_major(dss),
                     agent_major(us), agent_major(ubs), agent_major(das), est, idx,
                     scenario.index_components,
                     meta={'scenario': scenario.name, 'dt': dt, 'steps': steps,
                           'seed': scenario.seed,
                           'engine': 'batched', 'batched_path': 'general'},
                     protocol_state=zz, protocol_blocks=protos[0].state_blocks)


def _series_by_agent(channels, t, dim, gains=False):
    """
    (N, T, dim) deltas known ahead (gains: the gains) of fresh channels.

    One evaluation per distinct fault set. With ``gains``, (N, 0, dim) when no channel has one.
    """
    keys = [c.signature() if c.faults else None for c in channels]
    done = {}
    for c, key in zip(channels, keys):
        if key is not None and key not in done:
            done[key] = c.gain_series(t) if gains else c.delta_series(t)
    if gains and all(v is None for v in done.values()):
        return np.zeros((len(channels), 0, dim))
    out = np.zeros((len(channels), len(t), dim))
    for i, key in enumerate(keys):
        if key is not None and done[key] is not None:
            out[i] = done[key]
    return out


def _linear_parts(scenario, agents, dt, steps):
    """Sizes, protocols, sample times and (N, T, .) fault series of a linear-path run."""
    p = scenario.plant
    protos = [a.protocol for a in agents]
    T = steps + 1
    t = np.arange(T) * dt
    return (p.n, p.m, scenario.num_followers, protos[0].nz, protos, T, t,
            _series_by_agent([a.sensor for a in agents], t, p.n),
            _series_by_agent([a.actuator for a in agents], t, p.m))


def _time_major(a):
    """(N, T, w) agent-major series -> a new (T, N * w) array."""
    N, T, w = a.shape
    return np.ascontiguousarray(a.transpose(1, 0, 2)).reshape(T, N * w)


def _by_follower(mats):
    """Follower i's matrix ``A_i[r, c]`` at ``[c, r, i]`` (the kernel's products run over i)."""
    return np.ascontiguousarray(np.stack(mats, axis=-1).transpose(1, 0, 2))


def _simulate_compiled(scenario, protocol, dt, steps, progress, leader, agents):
    """
    Run the linear path with its loop compiled (:func:`.kernels.run_team`).

    The same inputs as :func:`_simulate_linear` (the agents' own matrices, fault series and
    leader), stepped as the agents engine steps them: agent by agent, without the assembled
    network matrix; the results written agent-major.
    """
    from .kernels import run_team
    n, m, N, nz, protos, T, t, ds, da = _linear_parts(scenario, agents, dt, steps)
    gs = _series_by_agent([a.sensor for a in agents], t, n, gains=True)
    ga = _series_by_agent([a.actuator for a in agents], t, m, gains=True)
    Mc = _by_follower([q.step_matrix for q in protos])
    Sc = _by_follower([q.shared_matrix for q in protos])
    nbrs = [list(q.in_weights.items()) for q in protos]   # the order Protocol.step sums them
    nbr_ptr = np.cumsum([0] + [len(b) for b in nbrs]).astype(np.int64)
    nbr_idx = np.array([j - 1 for b in nbrs for j, _ in b], dtype=np.int64)
    nbr_w = np.array([a for b in nbrs for _, a in b], dtype=float)
    pinned = np.array([q.needs_leader for q in protos])
    Pc = np.ascontiguousarray(agents[0].plant.step_matrix.T)
    Ml = np.ascontiguousarray(leader.step_matrix)
    x0s = np.empty((T, n))
    x0s[0] = leader.x
    x = np.empty((N, T, n))
    x[:, 0] = [a.plant.x for a in agents]
    zz = np.empty((N, T, nz))
    zz[:, 0] = 0.0                                         # protocol states start at zero
    u = np.empty((N, T, m))
    every = steps if progress is None else max(1, steps // 100)
    for k0 in range(0, steps, every):
        if progress is not None:
            progress(k0, steps)
        run_team(k0, min(k0 + every, steps), Ml, Mc, Sc, nbr_ptr, nbr_idx, nbr_w, pinned, Pc,
                 ds, da, gs, ga, x0s, x, zz, u)
    if progress is not None:
        progress(steps, steps)
    if gs.shape[1]:                                        # the last sample's sensor fault
        ds[:, steps] = gs[:, steps] * x[:, steps] + ds[:, steps]
    # the last sample repeats the last step's input
    u[:, steps], da[:, steps] = u[:, steps - 1], da[:, steps - 1]
    return _linear_result(scenario, protocol, dt, steps, protos, t, x0s, x, ds, u, da, zz,
                          'compiled')


def _linear_result(scenario, protocol, dt, steps, protos, t, x0s, x, ds, u, da, zz, loop):
    """
    Return the SimResult of a linear-path run.

    The estimates are views of the protocol states; xbar and ubar are made when read.
    """
    est = {lb: zz[:, :, sl] for lb, sl in protos[0].estimate_layout}
    idx = performance_index(x, x0s, scenario.index_components)
    return SimResult(protocol, t, x0s, x, None, ds, u, None, da, est, idx,
                     scenario.index_components,
                     meta={'scenario': scenario.name, 'dt': dt, 'steps': steps,
                           'seed': scenario.seed,
                           'engine': 'batched', 'batched_path': 'linear', 'loop': loop},
                     protocol_state=zz, protocol_blocks=protos[0].state_blocks)


def _simulate_linear(scenario, protocol, dt, steps, progress, leader, agents):
    """
    Batched engine when every fault is known ahead (the numpy loop of the linear path).

    Batched engine when every fault is known ahead (a function of time, or noise drawn before
    the loop; no stuck, no loss of effectiveness): the whole team is then one linear system
    driven by known inputs,

        [x[k+1]; z[k+1]; u[k]] = G [w[k]; x[k]; z[k]],   w[k] = [delta_s[k]; delta_a[k]; x_0[k]]

    (x, z, u of all followers stacked; only the fault components that are ever nonzero enter
    w). ``G`` is assembled once from the same plant and protocol matrices as the agents; the
    faults and the leader are computed for all steps before the loop, which is then one matrix
    product per step writing straight into the result rows. Equal to the agents engine to
    rounding (the products are associated differently); the leader is bit-identical.
    """
    n, m, N, nz, protos, T, t, ds_a, da_a = _linear_parts(scenario, agents, dt, steps)
    ds, da = _time_major(ds_a), _time_major(da_a)
    # the leader: the same product as LeaderAgent.advance (DiscretePlant.step), without the calls
    x0s = np.empty((T, n))
    Ml = leader.step_matrix
    vl = np.zeros(Ml.shape[1])
    x0s[0] = vl[:n] = leader.x
    for k in range(steps):
        np.dot(Ml, vl, out=x0s[k + 1])
        vl[:n] = x0s[k + 1]
    da[steps] = 0.0                                  # no input is applied at the last sample
    act_s = np.flatnonzero(np.any(ds != 0.0, axis=0))
    act_a = np.flatnonzero(np.any(da != 0.0, axis=0))
    # network matrix: [z_i; xbar_i]_i, x_0  ->  [z_i'; u_i]_i, split by columns and rows
    big = sparse.csr_matrix(_network_matrix(protos, n, nz, m))
    w = nz + n
    cols = np.arange(N * w).reshape(N, w)
    rows = np.arange(N * (nz + m)).reshape(N, nz + m)
    cz, cx, c0 = cols[:, :nz].ravel(), cols[:, nz:].ravel(), np.arange(N * w, N * w + n)
    Bz, Bu = big[rows[:, :nz].ravel()], big[rows[:, nz:].ravel()]
    Zx, Zz, Z0 = Bz[:, cx], Bz[:, cz], Bz[:, c0]           # z' from xbar, z, x_0
    Ux, Uz, U0 = Bu[:, cx], Bu[:, cz], Bu[:, c0]           # u from xbar, z, x_0
    Mp = agents[0].plant.step_matrix                       # [Phi, Gamma] of the ZOH plant
    eye = sparse.identity(N, format='csr')
    Phi = sparse.kron(eye, Mp[:, :n], format='csr')
    Gam = sparse.kron(eye, Mp[:, n:], format='csr')
    # x' = Phi x + Gam (u + da),  u = Ux (x + ds) + Uz z + U0 x0,  z' = Zx (x + ds) + Zz z + Z0 x0
    G = sparse.bmat([
        [(Gam @ Ux)[:, act_s], Gam[:, act_a], Gam @ U0, Phi + Gam @ Ux, Gam @ Uz],
        [Zx[:, act_s], None, Z0, Zx, Zz],
        [Ux[:, act_s], None, U0, Ux, Uz]], format='csr')
    nw, ns = len(act_s) + len(act_a) + n, N * (n + nz)
    if G.shape != (ns + N * m, nw + ns):
        raise AssertionError(G.shape)
    G = _operator(G)
    # row k: [w[k] | x[k] z[k] | u[k-1]]; the product over [w[k] | x[k] z[k]] fills row k+1
    R = np.empty((T, nw + ns + N * m))
    R[:, :len(act_s)] = ds[:, act_s]
    R[:, len(act_s):nw - n] = da[:, act_a]
    R[:, nw - n:nw] = x0s
    R[0, nw:nw + N * n] = np.array([a.plant.x for a in agents]).ravel()
    R[0, nw + N * n:] = 0.0                                # protocol states start at zero
    every = max(1, steps // 100)
    dense = isinstance(G, np.ndarray)
    head = nw + ns
    for k in range(steps):
        if dense:
            np.dot(G, R[k, :head], out=R[k + 1, nw:])
        else:
            R[k + 1, nw:] = G @ R[k, :head]
        if progress is not None and k % every == 0:
            progress(k, steps)
    if progress is not None:
        progress(steps, steps)

    x = _agent_major(R[:, nw:nw + N * n], N)
    zz = _agent_major(R[:, nw + N * n:head], N) if nz else np.zeros((N, T, 0))
    u = np.empty((N, T, m))
    u[:, :steps] = _agent_major(R[1:, head:], N)
    u[:, steps] = u[:, steps - 1]        # the last sample repeats the last step's input
    da = da_a
    da[:, steps] = da[:, steps - 1]
    return _linear_result(scenario, protocol, dt, steps, protos, t, x0s, x, ds_a, u, da, zz,
                          'numpy')


def _agent_major(a, N, block=512):
    """
    Return (T, N * w) time-major rows as a new (N, T, w) array.

    (T, N * w) time-major rows -> a new (N, T, w) array, copied in blocks of time (several times
    faster than one strided copy for large teams: the blocks stay in cache).
    """
    T = a.shape[0]
    w = a.shape[1] // N
    out = np.empty((N, T, w))
    for s in range(0, T, block):
        out[:, s:s + block] = a[s:s + block].reshape(-1, N, w).transpose(1, 0, 2)
    return out
