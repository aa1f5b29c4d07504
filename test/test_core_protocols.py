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

"""The five local protocols against docs/method.md section 3, written out term by term here."""
import dataclasses

import numpy as np
import pytest
from resilient_mas_ros.core.design import DesignSettings
from resilient_mas_ros.core.design_files import compute_design
from resilient_mas_ros.core.errors import DesignError, ProtocolInputError, ScenarioError
from resilient_mas_ros.core.graph import make_graph
from resilient_mas_ros.core.plant import two_mass_spring
from resilient_mas_ros.core.protocols import (
    certifiable_protocols, LinearProtocol, make_protocol, protocol_class, PROTOCOLS,
    register_protocol, registered_class, SHARED_MEANING, Standard, Theorem1, Theorem2, Theorem3,
    Theorem4, true_signal
)
from scipy.integrate import solve_ivp
from scipy.linalg import expm

N_STATE = 4
CLASSES = {'standard': Standard, 'theorem1': Theorem1, 'theorem2': Theorem2,
           'theorem3': Theorem3, 'theorem4': Theorem4}
BLOCKS = {'standard': 0, 'theorem1': 3, 'theorem2': 2, 'theorem3': 3, 'theorem4': 2}
# A follower with two weighted in-neighbors, pinned or not.
WEIGHTS = {2: 0.7, 4: 1.3}


@pytest.fixture(scope='module')
def plant():
    return two_mass_spring()


@pytest.fixture(scope='module')
def graph():
    return make_graph([[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], [1, 0, 0, 0])


@pytest.fixture(scope='module')
def design(plant, graph):
    n = N_STATE
    s = DesignSettings(Q=np.eye(n), R=np.eye(1), Q_o=np.eye(n), R_o=np.eye(n),
                       Q_s=np.eye(2 * n), Q_F2=np.eye(2 * n), Qbar=np.eye(2 * n),
                       Rbar=np.eye(2 * n))
    return compute_design(plant, graph, s, need_hinf=True)


def expected_rhs(name, d, plant, z, xbar, nbrs, weights, g, x0):
    """(z', u) of docs/method.md section 3 from the individual neighbor vectors s_j."""
    A, B, K, c = plant.A, plant.B, d.K, d.c
    n = plant.n
    if name == 'standard':
        cons = sum(a * (nbrs[j] - xbar) for j, a in weights.items()) + g * (x0 - xbar)
        return np.zeros(0), c * K @ cons
    if name == 'theorem1':
        F, Fo = d.F_o, d.F_o
        Ps2, Ps4 = d.P_s[:n, n:], d.P_s[n:, n:]
        xhat, r, dhat = z[:n], z[n:2 * n], z[2 * n:]
        xt = xbar - r
        u = -K @ xhat
        dxhat = F @ (xt - xhat) + (A - B @ K) @ xhat - dhat
        dr = A @ r + c * Fo @ (sum(a * (nbrs[j] - r) for j, a in weights.items())
                               + g * (x0 - r))
        ddhat = Ps4 @ xhat + Ps2.T @ xt - d.a_s * dhat
        return np.concatenate([dxhat, dr, ddhat]), u
    xhat, dlt = z[:n], z[n:2 * n]
    ehat = sum(a * (nbrs[j] - xhat) for j, a in weights.items()) + g * (x0 - xhat)
    e = xbar - xhat - dlt
    u = c * K @ ehat
    dxhat = A @ xhat + c * B @ K @ ehat + (d.F1 + d.F2) @ e
    ddlt = -d.F1 @ e
    if name in ('theorem2', 'theorem4'):
        return np.concatenate([dxhat, ddlt]), u
    assert name == 'theorem3'
    PF21, PF23 = d.P_F2[:n, :n], d.P_F2[n:, :n]
    dha = z[2 * n:]
    dxhat = dxhat + dha
    ddha = PF21 @ e - PF23.T @ dlt - d.a_d * dha
    return np.concatenate([dxhat, ddlt, ddha]), u


def random_inputs(seed, nz):
    rng = np.random.default_rng(seed)
    z = rng.normal(size=nz)
    xbar = rng.normal(size=N_STATE)
    nbrs = {j: rng.normal(size=N_STATE) for j in WEIGHTS}
    x0 = rng.normal(size=N_STATE)
    return z, xbar, nbrs, x0


def nu(nbrs, weights):
    return sum(a * nbrs[j] for j, a in weights.items())


@pytest.mark.parametrize('pin', [0.0, 0.6])
@pytest.mark.parametrize('name', PROTOCOLS)
def test_rhs_equals_the_design_equations(name, pin, plant, design):
    p = CLASSES[name](design, plant, WEIGHTS, pin, 0.001)
    nz = BLOCKS[name] * N_STATE
    for seed in range(3):
        z, xbar, nbrs, x0 = random_inputs(seed, nz)
        w = np.concatenate([xbar, nu(nbrs, WEIGHTS), x0])
        dz, u = p.rhs(z, w)
        dz_exp, u_exp = expected_rhs(name, design, plant, z, xbar, nbrs, WEIGHTS, pin, x0)
        assert dz.shape == (nz,) and u.shape == (1,)
        np.testing.assert_allclose(dz, dz_exp, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(u, u_exp, rtol=1e-12, atol=1e-12)


def held_input_solution(name, design, plant, z0, xbar, nbrs, pin, x0, dt):
    """Exact solution of the expected rhs over dt with its inputs held (expm of [[J, b], 0])."""
    nz = z0.size

    def f(z):
        return expected_rhs(name, design, plant, z, xbar, nbrs, WEIGHTS, pin, x0)[0]

    b = f(np.zeros(nz))
    J = np.column_stack([f(col) - b for col in np.eye(nz)])
    M = np.zeros((nz + 1, nz + 1))
    M[:nz, :nz] = J
    M[:nz, nz] = b
    return (expm(M * dt) @ np.append(z0, 1.0))[:nz], f


def expected_internal_model(name, d, plant):
    """
    DESIGN.md section 3's model part of each protocol state block (written out here).

    xhat (of x_i, or of x_i - x_0 in Theorem 1) and r (of x_0) follow A; delta_hat is an
    integrator; the adaptive estimates leak at a_s, a_d. The model input B u is an
    innovation-side term (held, as the plant holds u).
    """
    A, n = plant.A, plant.n
    Z, eye = np.zeros((n, n)), np.eye(n)
    blocks = {'standard': [], 'theorem1': [A, A, -d.a_s * eye], 'theorem2': [A, Z],
              'theorem4': [A, Z], 'theorem3': [A, Z, -d.a_d * eye]}[name]
    nz = len(blocks) * n
    Am = np.zeros((nz, nz))
    for k, b in enumerate(blocks):
        Am[k * n:(k + 1) * n, k * n:(k + 1) * n] = b
    return Am


@pytest.mark.parametrize('name', PROTOCOLS)
def test_default_step_holds_the_innovation_and_propagates_the_model_exactly(name, plant,
                                                                            design):
    """``z' = Am z + (f(z_k) - Am z_k)`` over the step: innovations frozen at the step's start."""
    dt = 0.05
    pin = 0.6
    p = CLASSES[name](design, plant, WEIGHTS, pin, dt)
    assert p.scheme == 'innovation_hold'
    nz = BLOCKS[name] * N_STATE
    z0, xbar, nbrs, x0 = random_inputs(7, nz)
    p.z = z0.copy()
    u = p.step(xbar, nbrs, x0)
    _, u_exp = expected_rhs(name, design, plant, z0, xbar, nbrs, WEIGHTS, pin, x0)
    np.testing.assert_allclose(u, u_exp, rtol=1e-12, atol=1e-12)     # u[k] from step-k data
    if nz == 0:
        assert p.z.size == 0
        return
    Am = expected_internal_model(name, design, plant)
    np.testing.assert_array_equal(p.Am, Am)
    held = expected_rhs(name, design, plant, z0, xbar, nbrs, WEIGHTS, pin, x0)[0] - Am @ z0
    sol = solve_ivp(lambda t, z: Am @ z + held, (0.0, dt), z0, method='DOP853', rtol=1e-12,
                    atol=1e-13)
    np.testing.assert_allclose(p.z, sol.y[:, -1], rtol=1e-8, atol=1e-10)
    # ... which differs from integrating the whole protocol ODE (the 'zoh' scheme) at O(dt^2).
    z1, _ = held_input_solution(name, design, plant, z0, xbar, nbrs, pin, x0, dt)
    assert np.max(np.abs(p.z - z1)) > 1e-6


@pytest.mark.parametrize('name', ['theorem1', 'theorem2', 'theorem3', 'theorem4'])
def test_zero_innovation_leaves_the_estimate_on_the_sampled_plant(name, plant, design):
    """
    At a sync point (every innovation zero) one step moves xhat, r by e^{A dt} exactly.

    This is why the default scheme has no no-fault floor; the 'zoh' scheme leaves the point.
    """
    dt = 0.01
    n = N_STATE
    rng = np.random.default_rng(5)
    x = rng.normal(size=n)
    Phi = expm(plant.A * dt)
    for scheme, exact in (('innovation_hold', True), ('zoh', False)):
        p = CLASSES[name](design, plant, WEIGHTS, 0.6, dt, scheme)
        z = np.zeros(p.nz)
        if name == 'theorem1':
            # r = x_0 = neighbors' r; xhat = xbar - r (= x_i - x_0) with u = -K xhat applied:
            # zero innovation needs xhat = 0 here (xtilde - xhat = 0 and dhat = 0 at rest).
            z[n:2 * n] = x
            xbar, nbrs, x0 = x.copy(), {j: x.copy() for j in WEIGHTS}, x.copy()
            want = np.concatenate([np.zeros(n), Phi @ x, np.zeros(n)])
        else:
            z[:n] = x                                 # xhat = xbar, delta_hat = 0, ehat = 0
            xbar, nbrs, x0 = x.copy(), {j: x.copy() for j in WEIGHTS}, x.copy()
            want = np.concatenate([Phi @ x, np.zeros(p.nz - n)])
        p.z = z
        u = p.step(xbar, nbrs, x0)
        np.testing.assert_allclose(u, 0.0, atol=1e-12)
        gap = np.max(np.abs(p.z - want))
        if exact:
            assert gap < 1e-13, (name, scheme, gap)
        else:
            assert gap > 1e-7, (name, scheme, gap)


@pytest.mark.parametrize('name', PROTOCOLS)
def test_zoh_scheme_is_the_exact_solution_with_inputs_held(name, plant, design):
    dt = 0.05
    pin = 0.6
    p = CLASSES[name](design, plant, WEIGHTS, pin, dt, 'zoh')
    nz = BLOCKS[name] * N_STATE
    z0, xbar, nbrs, x0 = random_inputs(7, nz)
    p.z = z0.copy()
    u = p.step(xbar, nbrs, x0)
    _, u_exp = expected_rhs(name, design, plant, z0, xbar, nbrs, WEIGHTS, pin, x0)
    np.testing.assert_allclose(u, u_exp, rtol=1e-12, atol=1e-12)     # u[k] from step-k data
    if nz == 0:
        assert p.z.size == 0
        return
    z1, f = held_input_solution(name, design, plant, z0, xbar, nbrs, pin, x0, dt)
    np.testing.assert_allclose(p.z, z1, rtol=1e-10, atol=1e-12)
    sol = solve_ivp(lambda t, z: f(z), (0.0, dt), z0, method='DOP853', rtol=1e-12,
                    atol=1e-13)
    np.testing.assert_allclose(p.z, sol.y[:, -1], rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize('name', PROTOCOLS)
def test_predictor_scheme_extrapolates_the_samples_with_the_model(name, plant, design):
    """'predictor': the exact solution with w(t) = e^{A t} w[k], block by block."""
    dt = 0.05
    pin = 0.6
    p = CLASSES[name](design, plant, WEIGHTS, pin, dt, 'predictor')
    nz = BLOCKS[name] * N_STATE
    if nz == 0:
        return
    z0, xbar, nbrs, x0 = random_inputs(9, nz)
    p.z = z0.copy()
    p.step(xbar, nbrs, x0)
    A = plant.A

    def f(t, z):
        E = expm(A * t)
        return expected_rhs(name, design, plant, z, E @ xbar, {j: E @ v for j, v in nbrs.items()},
                            WEIGHTS, pin, E @ x0)[0]

    sol = solve_ivp(f, (0.0, dt), z0, method='DOP853', rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(p.z, sol.y[:, -1], rtol=1e-8, atol=1e-10)


def test_unknown_scheme_is_refused(plant, design):
    with pytest.raises(ScenarioError, match='discretization: must be one of'):
        Theorem2(design, plant, WEIGHTS, 0.6, 0.01, 'euler')


@pytest.mark.parametrize('name', PROTOCOLS)
def test_zoh_repeated_steps_compose(name, plant, design):
    """'zoh': two steps of dt with constant inputs equal one step of 2 dt (no drift)."""
    nz = BLOCKS[name] * N_STATE
    z0, xbar, nbrs, x0 = random_inputs(3, nz)
    p1 = CLASSES[name](design, plant, WEIGHTS, 0.6, 0.01, 'zoh')
    p2 = CLASSES[name](design, plant, WEIGHTS, 0.6, 0.02, 'zoh')
    p1.z, p2.z = z0.copy(), z0.copy()
    p1.step(xbar, nbrs, x0)
    p1.step(xbar, nbrs, x0)
    p2.step(xbar, nbrs, x0)
    np.testing.assert_allclose(p1.z, p2.z, rtol=1e-11, atol=1e-12)


def test_shared_vectors_are_xbar_r_and_xhat(plant, design):
    rng = np.random.default_rng(1)
    xbar = rng.normal(size=4)
    n = N_STATE
    for name in PROTOCOLS:
        p = CLASSES[name](design, plant, WEIGHTS, 0.0, 0.001)
        p.z = rng.normal(size=p.nz)
        s = p.shared(xbar)
        if name == 'standard':
            np.testing.assert_array_equal(s, xbar)
            assert SHARED_MEANING[name] == 'measurement'
        elif name == 'theorem1':
            np.testing.assert_array_equal(s, p.z[n:2 * n])                 # r_i
            assert SHARED_MEANING[name] == 'leader_observer'
        else:
            np.testing.assert_array_equal(s, p.z[:n])                      # xhat_i
            assert SHARED_MEANING[name] == 'state_observer'


@pytest.mark.parametrize('name', PROTOCOLS)
def test_protocol_states_start_at_zero(name, plant, design):
    p = CLASSES[name](design, plant, WEIGHTS, 1.0, 0.001)
    assert p.nz == BLOCKS[name] * N_STATE
    np.testing.assert_array_equal(p.z, np.zeros(p.nz))
    assert len(p.state_blocks) == BLOCKS[name]


def test_estimates_expose_the_fault_estimate_blocks(plant, design):
    n = N_STATE
    z = np.arange(3 * n, dtype=float)
    p = Theorem1(design, plant, WEIGHTS, 0.0, 0.001)
    p.z = z.copy()
    assert set(p.estimate()) == {'d_s_hat'}
    np.testing.assert_array_equal(p.estimate()['d_s_hat'], z[2 * n:])
    p = Theorem3(design, plant, WEIGHTS, 0.0, 0.001)
    p.z = z.copy()
    est = p.estimate()
    assert set(est) == {'delta_s_hat', 'd_a_hat'}
    np.testing.assert_array_equal(est['delta_s_hat'], z[n:2 * n])
    np.testing.assert_array_equal(est['d_a_hat'], z[2 * n:])
    p = Theorem2(design, plant, WEIGHTS, 0.0, 0.001)
    p.z = z[:2 * n].copy()
    np.testing.assert_array_equal(p.estimate()['delta_s_hat'], z[n:2 * n])
    assert Standard(design, plant, WEIGHTS, 0.0, 0.001).estimate() == {}


@pytest.mark.parametrize('name', PROTOCOLS)
def test_missing_neighbor_is_a_protocol_input_error(name, plant, design):
    p = CLASSES[name](design, plant, WEIGHTS, 0.0, 0.001)
    with pytest.raises(ProtocolInputError, match='in-neighbor 4'):
        p.step(np.zeros(4), {2: np.zeros(4)})
    with pytest.raises(ProtocolInputError, match='shape'):
        p.step(np.zeros(4), {2: np.zeros(4), 4: np.zeros(3)})


@pytest.mark.parametrize('name', PROTOCOLS)
def test_pinned_agent_needs_the_leader(name, plant, design):
    p = CLASSES[name](design, plant, WEIGHTS, 0.5, 0.001)
    assert p.needs_leader
    with pytest.raises(ProtocolInputError, match='leader'):
        p.step(np.zeros(4), {2: np.zeros(4), 4: np.zeros(4)}, None)


@pytest.mark.parametrize('name', PROTOCOLS)
def test_unpinned_agent_ignores_the_leader(name, plant, design):
    nz = BLOCKS[name] * N_STATE
    z0, xbar, nbrs, x0 = random_inputs(5, nz)
    a = CLASSES[name](design, plant, WEIGHTS, 0.0, 0.01)
    b = CLASSES[name](design, plant, WEIGHTS, 0.0, 0.01)
    assert not a.needs_leader
    a.z, b.z = z0.copy(), z0.copy()
    ua = a.step(xbar, nbrs, None)
    ub = b.step(xbar, nbrs, 100.0 * x0)
    np.testing.assert_array_equal(ua, ub)
    np.testing.assert_array_equal(a.z, b.z)
    w = np.concatenate([xbar, nu(nbrs, WEIGHTS), np.zeros(4)])
    w2 = np.concatenate([xbar, nu(nbrs, WEIGHTS), x0])
    for got, exp in zip(a.rhs(z0, w), a.rhs(z0, w2)):
        np.testing.assert_array_equal(got, exp)


def test_extra_neighbor_data_is_not_used(plant, design):
    """Only the in-neighbors' vectors enter; a vector from agent 3 changes nothing."""
    nz = 2 * N_STATE
    z0, xbar, nbrs, x0 = random_inputs(9, nz)
    a = Theorem2(design, plant, WEIGHTS, 0.0, 0.01)
    b = Theorem2(design, plant, WEIGHTS, 0.0, 0.01)
    a.z, b.z = z0.copy(), z0.copy()
    ua = a.step(xbar, nbrs)
    ub = b.step(xbar, {**nbrs, 3: np.full(4, 1e6)})
    np.testing.assert_array_equal(ua, ub)
    np.testing.assert_array_equal(a.z, b.z)


def test_theorem4_is_the_theorem2_protocol(plant, design):
    a = Theorem2(design, plant, WEIGHTS, 0.6, 0.01)
    b = Theorem4(design, plant, WEIGHTS, 0.6, 0.01)
    for x, y in zip(a._cont, b._cont):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a._M, b._M)


def test_make_protocol_uses_the_local_view_of_the_graph(plant, graph, design):
    p1 = make_protocol('theorem3', design, plant, graph, 1, 0.001)
    p2 = make_protocol('theorem3', design, plant, graph, 2, 0.001)
    assert p1.neighbor_ids == (4,) and p1.needs_leader and p1.pin == 1.0
    assert p2.neighbor_ids == (1,) and not p2.needs_leader
    with pytest.raises(ValueError, match='unknown protocol'):
        make_protocol('theorem9', design, plant, graph, 1, 0.001)


@pytest.mark.parametrize('name', ['theorem2', 'theorem3', 'theorem4'])
def test_hinf_protocols_refuse_a_design_without_hinf_gains(name, plant, design):
    d = dataclasses.replace(design, F1=None, F2=None, P_F2=None, hinf_error='no gains')
    with pytest.raises(DesignError, match='no gains'):
        CLASSES[name](d, plant, WEIGHTS, 0.0, 0.001)


def test_classes_say_what_is_certified_and_which_truth_each_estimate_tracks():
    """The satellites' facts (certify, report, plots) come from the classes."""
    assert certifiable_protocols() == ('theorem2', 'theorem4')
    assert protocol_class('theorem2').certify_channel() == 'sensor'
    assert protocol_class('theorem4').certify_channel() == 'both'
    with pytest.raises(ValueError, match='no H-infinity certificate'):
        protocol_class('theorem3').certify_channel()
    assert {n: protocol_class(n).truths for n in PROTOCOLS} == {
        'standard': {}, 'theorem1': {'d_s_hat': 'F_o delta_s'},
        'theorem2': {'delta_s_hat': 'delta_s'},
        'theorem3': {'delta_s_hat': 'delta_s', 'd_a_hat': 'B delta_a'},
        'theorem4': {'delta_s_hat': 'delta_s'}}
    assert registered_class('theorem1') is protocol_class('theorem1')
    assert registered_class('nope') is None and registered_class(None) is None


def test_true_signal_evaluates_a_truth():
    """``M delta_x`` multiplies every sample; a missing or mismatched M gives None."""
    rng = np.random.default_rng(3)
    ds, da = rng.standard_normal((2, 5, 4)), rng.standard_normal((2, 5, 2))
    B = rng.standard_normal((4, 2))
    assert true_signal('delta_s', ds, da, {}) is ds
    got = true_signal('B delta_a', ds, da, {'B': B})
    assert np.allclose(got[1, 3], B @ da[1, 3], rtol=0, atol=1e-15)
    assert true_signal('B delta_a', ds, da, {}) is None
    assert true_signal('B delta_s', ds, da, {'B': B}) is None     # 2 columns, 4 states


@pytest.mark.parametrize('attrs, match', [
    ({'truths': {'nope_hat': 'delta_s'}}, 'truths of unknown estimates'),
    ({'truths': {'e_hat': 'K x'}}, 'truth of e_hat'),
    ({'hinf_channels': ('sensors',)}, 'hinf_channels'),
])
def test_registration_refuses_a_malformed_class(attrs, match):
    """A wrong truth or channel is a TypeError at registration, not a wrong report later."""
    base = {'name': 'malformed', 'shared_meaning': 'measurement', 'state_blocks': ('e',),
            'estimates': {'e': 'e_hat'}}
    cls = type('Malformed', (LinearProtocol,), dict(base, **attrs))
    with pytest.raises(TypeError, match=match):
        register_protocol(cls)
    assert 'malformed' not in PROTOCOLS
