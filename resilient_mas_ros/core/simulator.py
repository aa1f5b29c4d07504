"""In-process network simulator: leader + N followers in one process.

The exchange semantics are exactly those of the distributed system (lockstep mode): fixed
step dt; at step k every follower measures, publishes its shared vector, then uses the step-k
shared vectors of its in-neighbors (held over the step) and the leader's x_0[k] if pinned.
"""
from dataclasses import dataclass, field

import numpy as np

from .agents import FollowerAgent, LeaderAgent
from .metrics import index_statistics, performance_index, tracking_statistics


@dataclass
class SimResult:
    """Time series of one run. Shapes: T = steps + 1 samples, N followers, n states, m inputs.

    Attributes
    ----------
    t : (T,)                 x0 : (T, n)
    x, xbar, delta_s : (N, T, n)
    u, ubar, delta_a : (N, T, m)   (the last sample repeats the last step's values)
    estimates : dict label -> (N, T, n)
    index : (T,)
    """

    protocol: str
    t: np.ndarray
    x0: np.ndarray
    x: np.ndarray
    xbar: np.ndarray
    delta_s: np.ndarray
    u: np.ndarray
    ubar: np.ndarray
    delta_a: np.ndarray
    estimates: dict
    index: np.ndarray
    index_components: tuple
    meta: dict = field(default_factory=dict)

    def statistics(self):
        """Index statistics and per-agent tracking errors as a JSON-ready dict."""
        s = index_statistics(self.t, self.index)
        s['protocol'] = self.protocol
        s['tracking'] = tracking_statistics(self.t, self.x, self.x0, self.index_components)
        return s

    def arrays(self):
        """Flat dict of arrays for ``numpy.savez``."""
        d = {'t': self.t, 'x0': self.x0, 'x': self.x, 'xbar': self.xbar, 'delta_s': self.delta_s,
             'u': self.u, 'ubar': self.ubar, 'delta_a': self.delta_a, 'index': self.index}
        for k, v in self.estimates.items():
            d['est_' + k] = v
        return d


def simulate(scenario, design, protocol=None, progress=None, dt=None, steps=None):
    """Run the scenario in one process; returns a :class:`SimResult`.

    ``progress(k, K)`` is called about 100 times if given.
    """
    protocol = protocol or scenario.protocol
    dt = float(dt or scenario.dt)
    K = int(steps if steps is not None else round(scenario.duration / dt))
    p = scenario.plant
    n, m, N = p.n, p.m, scenario.num_followers
    leader = LeaderAgent(scenario, dt)
    agents = [FollowerAgent(scenario, design, i, protocol, dt) for i in scenario.graph.agent_ids]
    T = K + 1
    x0 = np.empty((T, n))
    x = np.empty((N, T, n))
    xbar = np.empty((N, T, n))
    ds = np.empty((N, T, n))
    u = np.empty((N, T, m))
    ub = np.empty((N, T, m))
    da = np.empty((N, T, m))
    labels = list(agents[0].protocol.estimate().keys())
    est = {lb: np.empty((N, T, n)) for lb in labels}
    every = max(1, K // 100)
    pinned = [a.protocol.needs_leader for a in agents]
    for k in range(T):
        xl = leader.x
        x0[k] = xl
        for i, a in enumerate(agents):
            x[i, k] = a.plant.x
            xbar[i, k] = a.measure(k)
            ds[i, k] = a.delta_s
        if labels:
            for i, a in enumerate(agents):
                for lb, v in a.protocol.estimate().items():
                    est[lb][i, k] = v
        if k == K:
            break
        shared = {a.agent_id: a.shared() for a in agents}
        for i, a in enumerate(agents):
            u[i, k], ub[i, k], da[i, k] = a.advance(k, shared, xl if pinned[i] else None)
        leader.advance()
        if progress is not None and k % every == 0:
            progress(k, K)
    u[:, K], ub[:, K], da[:, K] = u[:, K - 1], ub[:, K - 1], da[:, K - 1]
    if progress is not None:
        progress(K, K)
    t = np.arange(T) * dt
    idx = performance_index(x, x0, scenario.index_components)
    return SimResult(protocol, t, x0, x, xbar, ds, u, ub, da, est, idx,
                     scenario.index_components,
                     meta={'scenario': scenario.name, 'dt': dt, 'steps': K, 'seed': scenario.seed})
