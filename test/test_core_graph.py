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

"""Communication graph: Laplacian, neighbors, coupling bound (14), Assumption 1 checks."""
import re

import numpy as np
import pytest

from resilient_mas_ros.core.errors import GraphError
from resilient_mas_ros.core.graph import generate_graph, GENERATORS, make_graph, MAX_FOLLOWERS

# Paper cycle: a_21 = a_32 = a_43 = a_14 = 1 (follower i receives from j), g_1 = 1.
CYCLE = [[0, 0, 0, 1],
         [1, 0, 0, 0],
         [0, 1, 0, 0],
         [0, 0, 1, 0]]
PIN = [1, 0, 0, 0]


@pytest.fixture
def cycle():
    return make_graph(CYCLE, PIN)


def test_laplacian_of_the_paper_cycle(cycle):
    expected = np.array([[1, 0, 0, -1],
                         [-1, 1, 0, 0],
                         [0, -1, 1, 0],
                         [0, 0, -1, 1]], dtype=float)
    np.testing.assert_array_equal(cycle.laplacian(), expected)
    np.testing.assert_array_equal(cycle.laplacian().sum(axis=1), np.zeros(4))


def test_in_and_out_neighbors_and_pins_of_the_paper_cycle(cycle):
    assert cycle.num_followers == 4
    assert cycle.agent_ids == (1, 2, 3, 4)
    assert cycle.in_neighbors(1) == {4: 1.0}
    assert cycle.in_neighbors(2) == {1: 1.0}
    assert cycle.in_neighbors(3) == {2: 1.0}
    assert cycle.in_neighbors(4) == {3: 1.0}
    assert cycle.out_neighbors(1) == (2,)
    assert cycle.out_neighbors(4) == (1,)
    assert [cycle.pin(i) for i in (1, 2, 3, 4)] == [1.0, 0.0, 0.0, 0.0]


def test_coupling_bound_of_the_paper_cycle_from_the_characteristic_polynomial(cycle):
    """
    det(s I - (L + G)) = (s - 2)(s - 1)^3 - 1 for the cycle with g_1 = 1 (cofactor expansion).

    With mu = s - 1: mu^4 - mu^3 - 1 = 0.
    """
    mu = np.roots([1.0, -1.0, 0.0, 0.0, -1.0])
    lam = mu + 1.0
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(
        cycle.laplacian() + np.diag(cycle.pinning))), np.sort_complex(lam), atol=1e-12)
    expected = 1.0 / (2.0 * np.min(lam.real))
    assert cycle.min_real_eig() == pytest.approx(np.min(lam.real), rel=1e-12)
    assert cycle.coupling_bound() == pytest.approx(expected, rel=1e-12)
    assert cycle.coupling_bound() == pytest.approx(2.76507, abs=1e-5)
    assert 15.0 > cycle.coupling_bound()      # the paper's c = 15 satisfies (14)


def test_coupling_bound_of_a_weighted_chain_is_read_off_the_triangular_matrix():
    """For the chain 1 -> 2 -> 3 with weights, L + G is lower triangular: eigs = diagonal."""
    g = make_graph([[0, 0, 0], [0.5, 0, 0], [0, 2.0, 0]], [3.0, 0, 0])
    # diagonal of L + G: row sums of A plus g: 3.0, 0.5, 2.0
    assert g.min_real_eig() == pytest.approx(0.5)
    assert g.coupling_bound() == pytest.approx(1.0)
    assert g.in_neighbors(3) == {2: 2.0}
    assert g.in_neighbors(1) == {}


def test_the_chain_rooted_at_the_leader_is_accepted_but_its_reverse_is_not():
    """Direction matters: a_21 = 1 means 2 receives from 1, so 1 -> 2 -> 3 with g_1 is a tree."""
    make_graph([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [1, 0, 0])
    with pytest.raises(GraphError, match='spanning tree'):
        make_graph([[0, 1, 0], [0, 0, 1], [0, 0, 0]], [1, 0, 0])


def test_a_single_pinned_follower_is_a_valid_graph():
    g = make_graph([[0]], [1])
    assert g.coupling_bound() == pytest.approx(0.5)


def test_graph_arrays_are_read_only(cycle):
    with pytest.raises(ValueError):
        cycle.adjacency[0, 1] = 1.0
    with pytest.raises(ValueError):
        cycle.pinning[1] = 1.0


INVALID = [
    ('no spanning tree: 3 and 4 only hear each other',
     [[0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], [1, 0, 0, 0],
     r'spanning tree.*3, 4'),
    ('no spanning tree: an isolated follower',
     [[0, 0], [0, 0]], [1, 0], r'spanning tree.*2 cannot be reached'),
    ('self loop', [[1, 0], [1, 0]], [1, 0], r'self loops.*a_11'),
    ('negative adjacency weight', [[0, 0], [-1, 0]], [1, 0], r'negative.*a_21'),
    ('negative pinning weight', [[0, 0], [1, 0]], [1, -0.5], r'negative.*g_2'),
    ('non-square adjacency', [[0, 1, 0], [1, 0, 0]], [1, 0], r'square'),
    ('empty adjacency', [], [], r'non-empty square'),
    ('pinning of the wrong length', [[0, 0], [1, 0]], [1, 0, 0], r'pinning.*one entry'),
    ('no pinned follower', [[0, 1], [1, 0]], [0, 0], r'no follower is pinned'),
    ('non-finite adjacency', [[0, np.nan], [1, 0]], [1, 0], r'finite'),
    ('infinite pinning', [[0, 0], [1, 0]], [np.inf, 0], r'finite'),
    ('non-numeric adjacency', [['a', 0], [1, 0]], [1, 0], r'numeric'),
    ('ragged adjacency', [[0, 1], [1]], [1, 0], r'numeric'),
]


@pytest.mark.parametrize('label, adjacency, pinning, message', INVALID,
                         ids=[case[0] for case in INVALID])
def test_invalid_graphs_raise_graph_error_naming_the_problem(label, adjacency, pinning, message):
    with pytest.raises(GraphError, match=message):
        make_graph(adjacency, pinning)


def test_graph_error_is_a_value_error():
    assert issubclass(GraphError, ValueError)


# --- generated graphs -----------------------------------------------------------------------


def _edges(kind, N, **kw):
    return int((generate_graph(kind, N, **kw).adjacency > 0).sum())


# (kind, settings, N, expected number of edges a_ij > 0 or None when random)
SIZES = [
    ('line', {}, 1, 0), ('line', {}, 7, 6), ('line', {'bidirectional': True}, 7, 12),
    ('ring', {}, 4, 4), ('ring', {}, 100, 100), ('ring', {'bidirectional': True}, 5, 10),
    ('star', {}, 1, 0), ('star', {}, 16, 15), ('star', {'pinned': [1, 2]}, 16, 15),
    ('random_tree', {}, 64, 63), ('random_tree', {'seed': 9}, 100, 99),
    ('grid', {}, 16, 24), ('grid', {'columns': 8}, 16, 22), ('grid', {}, 10, 13),
    ('erdos_renyi', {'p': 0.2, 'pinned': list(range(1, 21))}, 20, None),
    ('random_tree', {'extra_edges': 0.05}, 50, None),
]


@pytest.mark.parametrize('kind,kw,N,edges', SIZES,
                         ids=[f'{k}-{N}-{"-".join(kw)}' for k, kw, N, _ in SIZES])
def test_generated_graph_sizes_and_spanning_tree(kind, kw, N, edges):
    g = generate_graph(kind, N, **kw)
    assert g.num_followers == N and g.adjacency.shape == (N, N)
    assert np.all(np.diag(g.adjacency) == 0)
    if edges is not None:
        assert int((g.adjacency > 0).sum()) == edges
    # every follower reachable from the leader, by an independent BFS over powers of A
    reach = g.pinning > 0
    for _ in range(N):
        reach = reach | ((g.adjacency > 0).astype(int) @ reach.astype(int) > 0)
    assert reach.all()
    assert g.min_real_eig() > 0                       # L + G nonsingular (Assumption 1)
    pinned = kw.get('pinned', [1])
    assert sorted(np.flatnonzero(g.pinning).tolist()) == [a - 1 for a in pinned]


def test_structures_are_the_named_ones():
    line = generate_graph('line', 4)
    assert [line.in_neighbors(i) for i in (1, 2, 3, 4)] == [{}, {1: 1.0}, {2: 1.0}, {3: 1.0}]
    ring = generate_graph('ring', 4)
    np.testing.assert_array_equal(ring.adjacency, CYCLE)        # the paper's cycle
    assert ring.coupling_bound() == pytest.approx(2.76507, abs=1e-5)
    star = generate_graph('star', 5)
    assert star.out_neighbors(1) == (2, 3, 4, 5)
    grid = generate_graph('grid', 9)                            # 3 x 3, row-major
    assert grid.in_neighbors(5) == {2: 1.0, 4: 1.0} and grid.in_neighbors(1) == {}
    tree = generate_graph('random_tree', 30, seed=4)
    for i in range(2, 31):
        (parent,) = tree.in_neighbors(i)
        assert parent < i


@pytest.mark.parametrize('kind', GENERATORS)
def test_generation_is_reproducible_from_the_seed(kind):
    kw = {'p': 0.3, 'pinned': list(range(1, 11))} if kind == 'erdos_renyi' else \
        {'extra_edges': 0.1}
    kw['weights'] = [0.5, 2.0]
    a = generate_graph(kind, 30, seed=5, **kw)
    b = generate_graph(kind, 30, seed=5, **kw)
    np.testing.assert_array_equal(a.adjacency, b.adjacency)
    c = generate_graph(kind, 30, seed=6, **kw)
    assert not np.array_equal(a.adjacency, c.adjacency)      # the seed matters
    w = a.adjacency[a.adjacency > 0]
    assert w.min() >= 0.5 and w.max() <= 2.0 and len(set(w.tolist())) > 1


def test_weights_and_pin_weight_are_applied():
    g = generate_graph('line', 3, weights=0.5, pin_weight=2.0)
    assert g.in_neighbors(2) == {1: 0.5} and g.pin(1) == 2.0
    assert g.coupling_bound() == pytest.approx(1.0)            # triangular: diag 2, 0.5, 0.5


# (settings, text the one-line error must contain)
BAD_GENERATOR = [
    ({'kind': 'hypercube', 'followers': 4}, 'generate must be one of'),
    ({'kind': 'line', 'followers': 0}, 'followers must be an integer >= 1'),
    ({'kind': 'line', 'followers': 2.5}, 'followers must be an integer'),
    ({'kind': 'line', 'followers': True}, 'followers must be an integer'),
    ({'kind': 'line', 'followers': MAX_FOLLOWERS + 1}, f'at most {MAX_FOLLOWERS}'),
    ({'kind': 'line', 'followers': 10 ** 12}, f'at most {MAX_FOLLOWERS}'),
    ({'kind': 'line', 'followers': 4, 'seed': -1}, 'seed must be an integer >= 0'),
    ({'kind': 'line', 'followers': 4, 'pinned': [5]}, 'out of range 1..4'),
    ({'kind': 'line', 'followers': 4, 'pinned': []}, 'pinned must be a non-empty list'),
    ({'kind': 'line', 'followers': 4, 'pinned': [1, 1]}, 'pinned lists a follower twice'),
    ({'kind': 'line', 'followers': 4, 'weights': 0}, 'weights must be a finite number > 0'),
    ({'kind': 'line', 'followers': 4, 'weights': [2, 1]}, 'low <= high'),
    ({'kind': 'line', 'followers': 4, 'weights': [1, 2, 3]}, 'weights must be a number or'),
    ({'kind': 'line', 'followers': 4, 'pin_weight': float('inf')}, 'pin_weight must be'),
    ({'kind': 'line', 'followers': 4, 'extra_edges': 1.5}, 'extra_edges must be a probability'),
    ({'kind': 'line', 'followers': 4, 'p': 0.5}, 'p applies to erdos_renyi only'),
    ({'kind': 'line', 'followers': 4, 'columns': 2}, 'columns applies to grid only'),
    ({'kind': 'line', 'followers': 4, 'bidirectional': 'yes'}, 'bidirectional must be true or'),
    ({'kind': 'erdos_renyi', 'followers': 4}, 'erdos_renyi needs p'),
    ({'kind': 'erdos_renyi', 'followers': 4, 'p': 0.5, 'extra_edges': 0.1}, 'takes p only'),
    ({'kind': 'erdos_renyi', 'followers': 40, 'p': 0.0}, 'cannot be reached'),
    ({'kind': 'line', 'followers': 4, 'pinned': [2]}, 'followers 1 cannot be reached'),
]


@pytest.mark.parametrize('kw,text', BAD_GENERATOR, ids=[t for _, t in BAD_GENERATOR])
def test_bad_generator_settings_give_one_clear_line(kw, text):
    kw = dict(kw)
    with pytest.raises(GraphError, match=re.escape(text)) as exc:
        generate_graph(kw.pop('kind'), kw.pop('followers'), **kw)
    assert '\n' not in str(exc.value) and len(str(exc.value)) < 300
