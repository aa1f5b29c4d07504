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
Directed communication graph with leader pinning (paper section 2, Assumption 1).

Followers are numbered 1..N (agent ids); the leader is agent 0. ``adjacency[i-1][j-1] = a_ij``
is the weight with which follower i receives from follower j. ``pinning[i-1] = g_i`` is the
weight with which follower i receives the leader.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .errors import GraphError


@dataclass(frozen=True)
class Graph:
    """
    Validated graph.

    Build with :func:`make_graph`.

    Attributes
    ----------
    adjacency : ndarray, shape (N, N), a_ij >= 0, zero diagonal
    pinning : ndarray, shape (N,), g_i >= 0

    """

    adjacency: np.ndarray
    pinning: np.ndarray

    @property
    def num_followers(self) -> int:
        """N, the number of followers."""
        return self.adjacency.shape[0]

    @property
    def agent_ids(self) -> Tuple[int, ...]:
        """Follower ids ``1..N``."""
        return tuple(range(1, self.num_followers + 1))

    def laplacian(self) -> np.ndarray:
        """L = D - A, shape (N, N)."""
        A = self.adjacency
        return np.diag(A.sum(axis=1)) - A

    def in_neighbors(self, agent_id: int) -> Dict[int, float]:
        """Return the mapping ``j -> a_ij`` over the in-neighbors of follower ``agent_id``."""
        row = self.adjacency[agent_id - 1]
        return {int(j) + 1: float(row[j]) for j in np.flatnonzero(row > 0)}

    def out_neighbors(self, agent_id: int) -> Tuple[int, ...]:
        """Follower ids that receive from ``agent_id``."""
        col = self.adjacency[:, agent_id - 1]
        return tuple(int(i) + 1 for i in np.flatnonzero(col > 0))

    def pin(self, agent_id: int) -> float:
        """g_i of follower ``agent_id``."""
        return float(self.pinning[agent_id - 1])

    def min_real_eig(self) -> float:
        """min_i Re lambda_i(L + G)."""
        return float(np.min(np.linalg.eigvals(self.laplacian() + np.diag(self.pinning)).real))

    def coupling_bound(self) -> float:
        """Return the lower bound (14) on the coupling gain: 1 / (2 min Re lambda(L + G))."""
        return 1.0 / (2.0 * self.min_real_eig())


def make_graph(adjacency: ArrayLike, pinning: ArrayLike) -> Graph:
    """
    Validate and build a :class:`Graph`.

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
        shown = ', '.join(str(i + 1) for i in missing[:10])
        more = f' and {len(missing) - 10} more' if len(missing) > 10 else ''
        raise GraphError(f'the leader is not the root of a spanning tree: followers {shown}{more} '
                         'cannot be reached')
    A.setflags(write=False)
    g.setflags(write=False)
    return Graph(A, g)


# --- generated graphs ------------------------------------------------------------------------

#: Structures :func:`generate_graph` builds. Each is oriented so the leader, through the pinned
#: followers, is the root of a spanning tree (except ``erdos_renyi``, which is checked).
GENERATORS = ('ring', 'line', 'star', 'random_tree', 'grid', 'erdos_renyi')

#: Largest team (generated or listed): the dense N x N matrices, the eigenvalues of L + G and
#: the simulator's (steps x N x n) series grow with N; beyond this a file is almost surely a
#: mistake.
MAX_FOLLOWERS = 500


def _edges_line(n, rng):
    return [(i, i - 1) for i in range(1, n)]              # (receiver, sender), 0-based


def _edges_ring(n, rng):
    return _edges_line(n, rng) + ([(0, n - 1)] if n > 1 else [])


def _edges_star(n, rng):
    return [(i, 0) for i in range(1, n)]


def _edges_random_tree(n, rng):
    # random recursive tree: follower i+1 receives from a uniformly drawn earlier follower
    return [(i, int(rng.integers(0, i))) for i in range(1, n)]


def _edges_grid(n, rng, columns):
    # row-major cells; each receives from its left and upper neighbor (a DAG from the corner)
    out = []
    for i in range(n):
        r, c = divmod(i, columns)
        if c > 0:
            out.append((i, i - 1))
        if r > 0:
            out.append((i, i - columns))
    return out


def generate_graph(kind: str, followers: int, seed: int = 0, pinned: Any = (1,),
                   weights: Any = 1.0, pin_weight: float = 1.0, extra_edges: float = 0.0,
                   p: Optional[float] = None, bidirectional: bool = False,
                   columns: Optional[int] = None) -> Graph:
    """
    Build a validated :class:`Graph` of a standard structure, reproducibly from ``seed``.

    Parameters
    ----------
    kind : one of :data:`GENERATORS`
        ``line``: i receives from i-1. ``ring``: the line closed (1 receives from N), the paper's
        cycle for N = 4. ``star``: every follower receives from follower 1. ``random_tree``:
        follower i receives from one of 1..i-1 drawn uniformly. ``grid``: ``columns`` per row
        (default ceil(sqrt(N))), row-major; each cell receives from its left and upper neighbors.
        ``erdos_renyi``: every ordered pair (i, j) is an edge with probability ``p`` (required).
    followers : int
        Number of followers, 1..MAX_FOLLOWERS.
    seed : int >= 0
        Seeds one ``numpy.random.default_rng`` drawing, in this order, the structure, the extra
        edges and the weights.
    pinned : sequence of int
        Follower ids (1-based) receiving the leader.
    weights : number or [low, high]
        Edge weight a_ij, or uniform in [low, high] per edge.
    pin_weight : number > 0
        g_i of the pinned followers.
    extra_edges : float
        Probability in [0, 1] of each further ordered pair becoming an edge.
    p : float, optional
        Edge probability of ``erdos_renyi`` (required there, refused by the others).
    bidirectional : bool
        Every structural edge also in the reverse direction (not for erdos_renyi).
    columns : int, optional
        Cells per row of ``grid`` (default ceil(sqrt(N))).

    Raises
    ------
    GraphError
        One line naming the setting; also when the result is not rooted at the leader.

    """
    if kind not in GENERATORS:
        raise GraphError(f'generate must be one of {list(GENERATORS)}, got {kind!r}')
    N = _int(followers, 'followers', 1)
    if N > MAX_FOLLOWERS:
        raise GraphError(f'followers: at most {MAX_FOLLOWERS} followers can be generated, got {N}')
    seed = _int(seed, 'seed', 0)
    rng = np.random.default_rng(seed)
    if isinstance(pinned, int) and not isinstance(pinned, bool):
        pinned = [pinned]
    if not isinstance(pinned, (list, tuple)) or not pinned:
        raise GraphError(f'pinned must be a non-empty list of follower ids, got {pinned!r}')
    for a in pinned:
        if isinstance(a, bool) or not isinstance(a, int) or not 1 <= a <= N:
            raise GraphError(f'pinned: follower id {a!r} out of range 1..{N}')
    if len(set(pinned)) != len(pinned):
        raise GraphError(f'pinned lists a follower twice: {list(pinned)}')
    pin_weight = _positive(pin_weight, 'pin_weight')
    if isinstance(weights, (list, tuple)):
        if len(weights) != 2:
            raise GraphError(f'weights must be a number or [low, high], got {weights!r}')
        lo, hi = (_positive(w, 'weights') for w in weights)
        if hi < lo:
            raise GraphError(f'weights: [low, high] needs low <= high, got {list(weights)}')
    else:
        lo = hi = _positive(weights, 'weights')
    extra = _probability(extra_edges, 'extra_edges')
    if not isinstance(bidirectional, bool):
        raise GraphError(f'bidirectional must be true or false, got {bidirectional!r}')
    if kind == 'erdos_renyi':
        if p is None:
            raise GraphError('erdos_renyi needs p, the probability of each directed edge')
        p = _probability(p, 'p')
        if bidirectional or extra:
            raise GraphError('erdos_renyi takes p only (no bidirectional, no extra_edges)')
        mask = rng.random((N, N)) < p
    else:
        if p is not None:
            raise GraphError(f'p applies to erdos_renyi only (use extra_edges for {kind})')
        if kind == 'grid':
            cols = int(math.ceil(math.sqrt(N))) if columns is None else _int(columns, 'columns', 1)
            edges = _edges_grid(N, rng, cols)
        elif columns is not None:
            raise GraphError(f'columns applies to grid only, not {kind}')
        else:
            edges = _GEN[kind](N, rng)
        mask = np.zeros((N, N), dtype=bool)
        for i, j in edges:
            mask[i, j] = True
            if bidirectional:
                mask[j, i] = True
        if extra:
            mask |= rng.random((N, N)) < extra
    np.fill_diagonal(mask, False)
    A = np.where(mask, rng.uniform(lo, hi, (N, N)) if hi > lo else lo, 0.0)
    g = np.zeros(N)
    g[np.array(pinned) - 1] = pin_weight
    try:
        return make_graph(A, g)
    except GraphError as exc:
        raise GraphError(f'{kind} with followers={N}, seed={seed}: {exc}; change the seed, '
                         'the probabilities or the pinned followers') from None


_GEN = {'line': _edges_line, 'ring': _edges_ring, 'star': _edges_star,
        'random_tree': _edges_random_tree}


def _int(v, name, low):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise GraphError(f'{name} must be an integer >= {low}, got {v!r}')
    return int(v)


def _positive(v, name):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise GraphError(f'{name} must be a finite number > 0, got {v!r}')
    return float(v)


def _probability(v, name):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
        raise GraphError(f'{name} must be a probability in [0, 1], got {v!r}')
    return float(v)
