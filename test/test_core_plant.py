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

"""Plant model, exact ZOH discretization and plant validation (docs/method.md sections 1 and 5)."""
import numpy as np
import pytest
from resilient_mas_ros.core.errors import ScenarioError
from resilient_mas_ros.core.plant import DiscretePlant, Plant, two_mass_spring, zoh_block
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete


def test_two_mass_spring_matrices_match_the_paper_model():
    """A and B of docs/method.md 5 for k1 = 3, k2 = 2, m1 = 1.1, m2 = 0.9, written out by hand."""
    p = two_mass_spring()
    k1, k2, m1, m2 = 3.0, 2.0, 1.1, 0.9
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 0] = -(k1 + k2) / m1
    A[1, 2] = k2 / m1
    A[2, 3] = 1.0
    A[3, 0] = k2 / m2
    A[3, 2] = -k2 / m2
    np.testing.assert_array_equal(p.A, A)
    np.testing.assert_array_equal(p.B, np.array([[0.0], [1.0 / m1], [0.0], [0.0]]))
    assert (p.n, p.m) == (4, 1)
    assert p.state_names == ('y1', 'y1_dot', 'y2', 'y2_dot')
    assert p.input_names == ('force1',)
    # Spot values, so that a wrong default parameter is caught even if the formula is right.
    assert p.A[1, 0] == pytest.approx(-5.0 / 1.1, rel=1e-15)
    assert p.A[3, 0] == pytest.approx(2.0 / 0.9, rel=1e-15)


def test_two_mass_spring_is_undamped_with_the_physical_frequencies():
    """Eigenvalues are +-j w with w^2 the roots of the mass-spring characteristic polynomial."""
    k1, k2, m1, m2 = 3.0, 2.0, 1.1, 0.9
    p = two_mass_spring(k1, k2, m1, m2)
    # det(K - w^2 M) = 0  <=>  m1 m2 w^4 - (m1 k2 + m2 (k1 + k2)) w^2 + k1 k2 = 0
    w2 = np.roots([m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2])
    ev = np.linalg.eigvals(p.A)
    np.testing.assert_allclose(ev.real, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(ev.imag)), np.sort(np.repeat(np.sqrt(w2), 2)),
                               rtol=1e-12)


def test_two_mass_spring_custom_parameters_enter_the_matrices():
    p = two_mass_spring(k1=1.0, k2=4.0, m1=2.0, m2=0.5)
    assert p.A[1, 0] == pytest.approx(-2.5)
    assert p.A[1, 2] == pytest.approx(2.0)
    assert p.A[3, 0] == pytest.approx(8.0)
    assert p.A[3, 2] == pytest.approx(-8.0)
    assert p.B[1, 0] == pytest.approx(0.5)


@pytest.mark.parametrize('dt', [1e-3, 0.01, 0.37])
def test_zoh_block_equals_scipy_cont2discrete(dt):
    p = two_mass_spring()
    Phi, Gam = zoh_block(p.A, p.B, dt)
    Ad, Bd, *_ = cont2discrete((p.A, p.B, np.eye(4), np.zeros((4, 1))), dt, method='zoh')
    np.testing.assert_allclose(Phi, Ad, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Gam, Bd, rtol=0, atol=1e-13)


def test_zoh_block_equals_tight_ode_integration_with_held_input():
    """Phi x + Gamma u equals integrating x' = A x + B u over dt with u constant."""
    p = two_mass_spring()
    rng = np.random.default_rng(3)
    x0 = rng.uniform(-1, 1, 4)
    u = rng.uniform(-1, 1, 1)
    dt = 0.5
    Phi, Gam = zoh_block(p.A, p.B, dt)
    sol = solve_ivp(lambda t, x: p.A @ x + p.B @ u, (0.0, dt), x0, method='DOP853',
                    rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Phi @ x0 + Gam @ u, sol.y[:, -1], rtol=0, atol=1e-11)


def test_zoh_block_for_a_non_square_input_matrix():
    """Multi-input case against cont2discrete; Gamma has one column per input."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 2))
    Phi, Gam = zoh_block(A, B, 0.2)
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(3), np.zeros((3, 2))), 0.2, method='zoh')
    assert Gam.shape == (3, 2)
    np.testing.assert_allclose(Phi, Ad, atol=1e-13)
    np.testing.assert_allclose(Gam, Bd, atol=1e-13)


def test_discrete_plant_steps_match_the_solution_of_the_ode():
    """100 steps of DiscretePlant with a piecewise-constant input equal a tight ODE solve."""
    p = two_mass_spring()
    dt = 0.01
    rng = np.random.default_rng(11)
    x0 = rng.uniform(-1, 1, 4)
    us = rng.uniform(-1, 1, (100, 1))
    dp = DiscretePlant(p, dt, x0)
    x = x0.copy()
    for k in range(100):
        got = dp.step(us[k])
        sol = solve_ivp(lambda t, y: p.A @ y + p.B @ us[k], (0.0, dt), x, method='DOP853',
                        rtol=1e-12, atol=1e-14)
        x = sol.y[:, -1]
        np.testing.assert_array_equal(got, dp.x)
    np.testing.assert_allclose(dp.x, x, rtol=0, atol=1e-10)


def test_discrete_plant_does_not_alias_the_initial_state():
    p = two_mass_spring()
    x0 = np.ones(4)
    dp = DiscretePlant(p, 0.01, x0)
    dp.step(np.array([1.0]))
    np.testing.assert_array_equal(x0, np.ones(4))


def test_plant_accepts_a_1d_input_vector_and_freezes_its_matrices():
    p = Plant([[0.0, 1.0], [-1.0, 0.0]], [0.0, 1.0])
    assert p.B.shape == (2, 1)
    assert p.state_names == ('x1', 'x2') and p.input_names == ('u1',)
    with pytest.raises(ValueError):
        p.A[0, 0] = 5.0
    with pytest.raises(ValueError):
        p.B[0, 0] = 5.0


@pytest.mark.parametrize('kwargs, key', [
    ({'A': [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 'B': [[0.0], [1.0]]}, 'plant.A'),
    ({'A': [[0.0, 1.0], [0.0, 0.0]], 'B': [[0.0], [1.0], [2.0]]}, 'plant.B'),
    ({'A': [[0.0, np.nan], [0.0, 0.0]], 'B': [[0.0], [1.0]]}, 'plant'),
    ({'A': [[0.0, 1.0], [0.0, 0.0]], 'B': [[0.0], [np.inf]]}, 'plant'),
    ({'A': [[0.0, 1.0], [0.0, 0.0]], 'B': [[0.0], [1.0]], 'state_names': ('a',)},
     'plant.state_names'),
    ({'A': [[0.0, 1.0], [0.0, 0.0]], 'B': [[0.0], [1.0]], 'state_names': ('a', 'a')},
     'plant.state_names'),
    ({'A': [[0.0, 1.0], [0.0, 0.0]], 'B': [[0.0], [1.0]], 'input_names': ('f', 'g')},
     'plant.input_names'),
])
def test_plant_validation_names_the_offending_key(kwargs, key):
    with pytest.raises(ScenarioError) as info:
        Plant(**kwargs)
    assert info.value.key == key
    assert str(info.value).startswith(key + ':')


@pytest.mark.parametrize('name, value', [('k1', 0.0), ('k2', -1.0), ('m1', np.nan),
                                         ('m2', np.inf)])
def test_two_mass_spring_rejects_non_positive_or_non_finite_parameters(name, value):
    with pytest.raises(ScenarioError) as info:
        two_mass_spring(**{name: value})
    assert info.value.key == f'plant.params.{name}'
