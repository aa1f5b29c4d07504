"""Communication graph: Laplacian, neighbors, coupling bound (14), Assumption 1 checks."""
import numpy as np
import pytest

from resilient_mas_ros.core.errors import GraphError
from resilient_mas_ros.core.graph import make_graph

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
    """det(s I - (L + G)) = (s - 2)(s - 1)^3 - 1 for the cycle with g_1 = 1 (cofactor expansion).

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
