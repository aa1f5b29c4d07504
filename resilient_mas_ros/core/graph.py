"""Directed communication graph with leader pinning (paper section 2, Assumption 1).

Followers are numbered 1..N (agent ids); the leader is agent 0. ``adjacency[i-1][j-1] = a_ij``
is the weight with which follower i receives from follower j. ``pinning[i-1] = g_i`` is the
weight with which follower i receives the leader.
"""
from dataclasses import dataclass

import numpy as np

from .errors import GraphError


@dataclass(frozen=True)
class Graph:
    """Validated graph. Build with :func:`make_graph`.

    Attributes
    ----------
    adjacency : ndarray, shape (N, N), a_ij >= 0, zero diagonal
    pinning : ndarray, shape (N,), g_i >= 0
    """

    adjacency: np.ndarray
    pinning: np.ndarray

    @property
    def num_followers(self):
        """N, the number of followers."""
        return self.adjacency.shape[0]

    @property
    def agent_ids(self):
        """Follower ids ``1..N``."""
        return tuple(range(1, self.num_followers + 1))

    def laplacian(self):
        """L = D - A, shape (N, N)."""
        A = self.adjacency
        return np.diag(A.sum(axis=1)) - A

    def in_neighbors(self, agent_id):
        """Mapping ``j -> a_ij`` over the in-neighbors of follower ``agent_id``."""
        row = self.adjacency[agent_id - 1]
        return {j + 1: float(row[j]) for j in np.flatnonzero(row > 0)}

    def out_neighbors(self, agent_id):
        """Follower ids that receive from ``agent_id``."""
        col = self.adjacency[:, agent_id - 1]
        return tuple(int(i) + 1 for i in np.flatnonzero(col > 0))

    def pin(self, agent_id):
        """g_i of follower ``agent_id``."""
        return float(self.pinning[agent_id - 1])

    def min_real_eig(self):
        """min_i Re lambda_i(L + G)."""
        return float(np.min(np.linalg.eigvals(self.laplacian() + np.diag(self.pinning)).real))

    def coupling_bound(self):
        """The lower bound (14) on the coupling gain: 1 / (2 min Re lambda(L + G))."""
        return 1.0 / (2.0 * self.min_real_eig())


def make_graph(adjacency, pinning):
    """Validate and build a :class:`Graph`.

    Raises
    ------
    GraphError
        On wrong sizes, non-finite or negative weights, self loops, no pinned follower, or when
        the leader is not the root of a spanning tree (some follower cannot be reached).
    """
    try:
        A = np.array(adjacency, dtype=float)
        g = np.array(pinning, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GraphError(f'adjacency and pinning must be numeric arrays ({exc})') from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise GraphError(f'adjacency must be a non-empty square N x N matrix, got shape {A.shape}')
    n = A.shape[0]
    if g.shape != (n,):
        raise GraphError(f'pinning must have one entry per follower ({n}), got shape {g.shape}')
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(g))):
        raise GraphError('adjacency and pinning weights must be finite')
    if np.any(A < 0) or np.any(g < 0):
        bad = [f'a_{i + 1}{j + 1}' for i, j in zip(*np.nonzero(A < 0))]
        bad += [f'g_{i + 1}' for i in np.flatnonzero(g < 0)]
        raise GraphError(f'negative weights are not allowed: {", ".join(bad)}')
    loops = np.flatnonzero(np.diag(A) != 0)
    if loops.size:
        raise GraphError('self loops are not allowed: ' +
                         ', '.join(f'a_{i + 1}{i + 1}' for i in loops))
    if not np.any(g > 0):
        raise GraphError('no follower is pinned to the leader (all g_i = 0)')
    # Reachability from the leader: follower i is reached if g_i > 0 or it receives from a
    # reached follower. Assumption 1 holds iff every follower is reached.
    reached = set(np.flatnonzero(g > 0).tolist())
    frontier = list(reached)
    while frontier:
        j = frontier.pop()
        for i in np.flatnonzero(A[:, j] > 0):
            if int(i) not in reached:
                reached.add(int(i))
                frontier.append(int(i))
    missing = sorted(set(range(n)) - reached)
    if missing:
        raise GraphError('the leader is not the root of a spanning tree: followers '
                         + ', '.join(str(i + 1) for i in missing) + ' cannot be reached')
    A.setflags(write=False)
    g.setflags(write=False)
    return Graph(A, g)
