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
Offline gain design: Riccati (12), (13), H-infinity SOF certificate (Lemma 1), Lyapunov.

Every number is checked against the equation it must satisfy, recomputed here from the
returned matrices, and where possible against an independent computation (Hamiltonian
eigenvectors, Kronecker-product Lyapunov solves, frequency sweeps).
"""
import dataclasses
import json

import numpy as np
import pytest
from resilient_mas_ros.core import certificate, design as dsg
from resilient_mas_ros.core.certificate import (
    certify_sof, gamma_min, hinf_design, hinf_norm, lemma1_iteration, pole_placement_start
)
from resilient_mas_ros.core.design import DesignSettings
from resilient_mas_ros.core.design_files import compute_design, load_design
from resilient_mas_ros.core.errors import DesignError
from resilient_mas_ros.core.graph import make_graph
from resilient_mas_ros.core.plant import Plant, two_mass_spring
from scipy.linalg import solve_continuous_are

PAPER_K = np.array([[0.7885, 1.6537, -0.4718, 0.7075]])
CYCLE = [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
I8 = np.eye(8)


def default_settings(n=4, m=1, **kw):
    """
    Return the docs/method.md section 5 defaults.

    Identity weights, c = 15, omega = 1, zeta = 0.9.
    """
    s = DesignSettings(Q=np.eye(n), R=np.eye(m), Q_o=np.eye(n), R_o=np.eye(n),
                       Q_s=np.eye(2 * n), Q_F2=np.eye(2 * n), Qbar=np.eye(2 * n),
                       Rbar=np.eye(2 * n))
    return dataclasses.replace(s, **kw)


@pytest.fixture(scope='module')
def plant():
    return two_mass_spring()


@pytest.fixture(scope='module')
def graph():
    return make_graph(CYCLE, [1, 0, 0, 0])


@pytest.fixture(scope='module')
def design(plant, graph):
    return compute_design(plant, graph, default_settings(), need_hinf=True)


def rel(X, *scale):
    return np.linalg.norm(X) / max([1.0] + [np.linalg.norm(S) for S in scale])


def stable_riccati_by_hamiltonian(A, G, Q):
    """Stabilizing X of A^T X + X A - X G X + Q = 0 from the stable eigenvectors of H."""
    n = A.shape[0]
    H = np.block([[A, -G], [-Q, -A.T]])
    w, V = np.linalg.eig(H)
    Vs = V[:, w.real < 0]
    assert Vs.shape[1] == n
    X = np.real(Vs[n:] @ np.linalg.inv(Vs[:n]))
    return 0.5 * (X + X.T)


def lyapunov_by_kronecker(Acl, Q):
    """P with P Acl + Acl^T P = -Q, solved as one linear system in vec(P)."""
    n = Acl.shape[0]
    eye = np.eye(n)
    L = np.kron(eye, Acl.T) + np.kron(Acl.T, eye)
    P = np.linalg.solve(L, -Q.reshape(-1, order='F')).reshape(n, n, order='F')
    return 0.5 * (P + P.T)


def augmented(A):
    n = A.shape[0]
    Z = np.zeros((n, n))
    Abar = np.block([[A, -A], [Z, Z]])
    Cbar = np.hstack([np.eye(n), Z])
    return Abar, np.eye(2 * n), Cbar, np.eye(2 * n)


def sweep_peak(Acl, Cz, wmax=50.0, num=20001):
    """max_w sigma_max(Cz (j w I - Acl)^-1) on a dense grid, refined around the best point."""
    n = Acl.shape[0]
    eye = np.eye(n)

    def sig(w):
        return np.linalg.norm(Cz @ np.linalg.solve(1j * w * eye - Acl, eye), 2)

    ws = np.concatenate([[0.0], np.logspace(-3, np.log10(wmax), num)])
    vals = np.array([sig(w) for w in ws])
    k = int(np.argmax(vals))
    lo, hi = ws[max(k - 1, 0)], ws[min(k + 1, len(ws) - 1)]
    fine = np.linspace(lo, hi, 2001)
    return max(vals[k], max(sig(w) for w in fine))


# --- (11), (12): LQR gain ------------------------------------------------------------------

def test_K_reproduces_the_paper_value(design):
    np.testing.assert_allclose(design.K, PAPER_K, atol=1e-4)
    assert design.K.shape == (1, 4)


def test_control_riccati_12_residual_and_gain_formula(plant, design):
    A, B = plant.A, plant.B
    P = design.P
    res = A.T @ P + P @ A + np.eye(4) - P @ B @ B.T @ P
    assert rel(res, P) < 1e-10
    np.testing.assert_allclose(design.K, B.T @ P, rtol=1e-12, atol=1e-14)   # R = 1
    assert np.min(np.linalg.eigvalsh(P)) > 0
    assert np.max(np.linalg.eigvals(A - B @ design.K).real) < 0
    assert design.residuals['riccati_12'] < 1e-10


def test_control_riccati_12_equals_the_hamiltonian_solution(plant, design):
    X = stable_riccati_by_hamiltonian(plant.A, plant.B @ plant.B.T, np.eye(4))
    np.testing.assert_allclose(design.P, X, rtol=1e-9, atol=1e-10)


def test_observer_riccati_13_residual_and_gain_formula(plant, design):
    A = plant.A
    Po = design.P_o
    res = A @ Po + Po @ A.T + np.eye(4) - Po @ Po
    assert rel(res, Po) < 1e-10
    np.testing.assert_allclose(design.F_o, Po, rtol=1e-12)            # R_o = I
    assert np.min(np.linalg.eigvalsh(Po)) > 0
    assert np.max(np.linalg.eigvals(A - design.F_o).real) < 0
    X = stable_riccati_by_hamiltonian(A.T, np.eye(4), np.eye(4))
    np.testing.assert_allclose(Po, X, rtol=1e-9, atol=1e-10)


def test_weighted_riccati_solutions_use_the_weights():
    """Non-identity Q, R: K = R^-1 B^T P and the residual of (12) with those weights."""
    p = two_mass_spring()
    Q = np.diag([4.0, 1.0, 2.0, 0.5])
    R = np.array([[0.3]])
    K, P, r = dsg.lqr_gain(p.A, p.B, Q, R)
    res = p.A.T @ P + P @ p.A + Q - P @ p.B @ np.linalg.inv(R) @ p.B.T @ P
    assert rel(res, P, Q) < 1e-10 and r < 1e-10
    np.testing.assert_allclose(K, np.linalg.inv(R) @ p.B.T @ P, rtol=1e-12)


# --- H-infinity SOF (Lemma 1) -----------------------------------------------------------------

def test_default_hinf_gains_are_the_pole_placement_start(plant, design):
    A = plant.A
    np.testing.assert_allclose(design.F1, np.linalg.inv(A), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(design.F2, A + 1.8 * np.eye(4), rtol=1e-12, atol=1e-14)


def test_default_hinf_certificate_numbers(plant, design):
    """Certified; A_F1 eigenvalues are the roots of s^2 + 1.8 s + 1; L2 gain ~ 13.8."""
    cert = design.hinf_certificate
    assert cert.certified, cert.reasons
    assert cert.reasons == []
    assert cert.max_real_eig == pytest.approx(-0.9, abs=1e-9)
    assert cert.gamma_achieved == pytest.approx(13.8, abs=0.05), cert.gamma_achieved
    assert cert.gamma > cert.gamma_achieved
    A = plant.A
    Acl = np.block([[A - design.F2, -A], [design.F1, np.zeros((4, 4))]])
    ev = np.linalg.eigvals(Acl)
    roots = np.roots([1.0, 1.8, 1.0])
    for e in ev:
        assert np.min(np.abs(e - roots)) < 1e-6, ev
    np.testing.assert_allclose(certificate.closed_loop_f1(A, design.F1, design.F2), Acl)


def test_lemma1_equations_20_and_21_hold_at_the_certified_gamma(plant, design):
    """Recompute P (closed-loop bounded-real Riccati) and M here, then check (20) and (21)."""
    A = plant.A
    cert = design.hinf_certificate
    g = cert.gamma
    Abar, Bbar, Cbar, Dbar = augmented(A)
    Qbar = Rbar = I8
    Kbar = np.vstack([design.F2, -design.F1])
    Acl = Abar - Bbar @ Kbar @ Cbar
    Qt = Qbar + Cbar.T @ Kbar.T @ Rbar @ Kbar @ Cbar
    P = solve_continuous_are(Acl, Dbar, Qt, -g ** 2 * I8)
    P = 0.5 * (P + P.T)
    bounded_real = Acl.T @ P + P @ Acl + Qt + P @ Dbar @ Dbar.T @ P / g ** 2
    assert rel(bounded_real, P, Qt) < 1e-9
    assert np.min(np.linalg.eigvalsh(P)) > 0
    assert np.min(np.linalg.eigvalsh(P)) == pytest.approx(cert.p_min_eig, rel=1e-6)
    # P is the stabilizing solution: Acl + D D^T P / gamma^2 is Hurwitz.
    assert np.max(np.linalg.eigvals(Acl + Dbar @ Dbar.T @ P / g ** 2).real) < 0
    M = Rbar @ Kbar @ Cbar - Bbar.T @ P
    Rinv = np.linalg.inv(Rbar)
    eq20 = Kbar @ Cbar - Rinv @ (Bbar.T @ P + M)
    assert rel(eq20, Kbar) < 1e-12
    eq21 = (P @ Abar + Abar.T @ P + Qbar + P @ Dbar @ Dbar.T @ P / g ** 2
            + M.T @ Rinv @ M - P @ Bbar @ Rinv @ Bbar.T @ P)
    assert rel(eq21, P, Qbar) < 1e-9
    assert cert.residual_20 < 1e-8 and cert.residual_21 < 1e-8


def test_lemma1_has_no_certificate_below_the_achieved_gain(plant, design):
    """At 0.99 gamma_achieved the Hamiltonian has imaginary-axis eigenvalues (no P exists)."""
    A = plant.A
    Abar, _, Cbar, _ = augmented(A)
    Kbar = np.vstack([design.F2, -design.F1])
    Acl = Abar - Kbar @ Cbar
    Qt = I8 + Cbar.T @ Kbar.T @ Kbar @ Cbar
    for factor, expect_imag in ((0.99, True), (1.01, False)):
        g = factor * design.hinf_certificate.gamma_achieved
        ev = np.linalg.eigvals(np.block([[Acl, I8 / g ** 2], [-Qt, -Acl.T]]))
        assert bool(np.any(np.abs(ev.real) < 1e-6)) == expect_imag, (factor, ev)


def test_l2_gain_equals_a_dense_frequency_sweep(plant, design):
    A = plant.A
    Abar, _, Cbar, _ = augmented(A)
    Kbar = np.vstack([design.F2, -design.F1])
    Acl = Abar - Kbar @ Cbar
    Qt = I8 + Cbar.T @ Kbar.T @ Kbar @ Cbar
    Cz = np.linalg.cholesky(Qt).T
    np.testing.assert_allclose(Cz.T @ Cz, Qt, rtol=1e-12, atol=1e-12)
    peak = sweep_peak(Acl, Cz)
    assert hinf_norm(Acl, I8, Cz) == pytest.approx(peak, rel=1e-3)
    assert design.hinf_certificate.gamma_achieved == pytest.approx(peak, rel=1e-3)


def test_omega_2_gives_an_l2_gain_near_5_8(plant):
    F1, F2 = pole_placement_start(plant.A, 2.0, 0.9)
    cert = certify_sof(plant.A, F1, F2, I8, I8)
    assert cert.certified, cert.reasons
    assert cert.gamma_achieved == pytest.approx(5.8, abs=0.05), cert.gamma_achieved
    assert cert.max_real_eig == pytest.approx(-1.8, abs=1e-9)
    Abar, _, Cbar, _ = augmented(plant.A)
    Kbar = np.vstack([F2, -F1])
    Cz = np.linalg.cholesky(I8 + Cbar.T @ Kbar.T @ Kbar @ Cbar).T
    assert cert.gamma_achieved == pytest.approx(sweep_peak(Abar - Kbar @ Cbar, Cz), rel=1e-3)


@pytest.mark.parametrize('zeta', [0.05, 0.2, 0.5])
def test_hinf_norm_of_a_second_order_resonance_matches_the_closed_form(zeta):
    """|G| peak of w^2 / (s^2 + 2 zeta w s + w^2) is 1 / (2 zeta sqrt(1 - zeta^2)), interior."""
    w = 1.7
    A = np.array([[0.0, 1.0], [-w ** 2, -2 * zeta * w]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[w ** 2, 0.0]])
    expected = 1.0 / (2 * zeta * np.sqrt(1 - zeta ** 2))
    assert hinf_norm(A, B, C) == pytest.approx(expected, rel=1e-6)


def test_hinf_norm_is_infinite_for_a_non_hurwitz_matrix():
    assert hinf_norm(np.array([[0.1]]), np.eye(1), np.eye(1)) == np.inf


def test_certify_sof_rejects_non_stabilizing_gains_without_raising(plant):
    F1, F2 = pole_placement_start(plant.A, 1.0, 0.9)
    cert = certify_sof(plant.A, np.zeros((4, 4)), F2, I8, I8)
    assert not cert.certified
    assert any('not Hurwitz' in r for r in cert.reasons)
    cert = certify_sof(plant.A, F1, np.zeros((4, 4)), I8, I8)
    assert not cert.certified


def test_hinf_design_refuses_a_singular_A_and_says_nonsingular():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])             # double integrator
    with pytest.raises(DesignError, match='nonsingular'):
        hinf_design(A, np.eye(4), np.eye(4))
    with pytest.raises(DesignError, match='nonsingular'):
        pole_placement_start(A, 1.0, 0.9)


def test_compute_design_on_a_singular_plant_keeps_lqr_and_reports_the_hinf_error():
    p = Plant([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    g = make_graph([[0, 0], [1, 0]], [1, 0])
    d = compute_design(p, g, default_settings(n=2))
    assert d.F1 is None and d.F2 is None and d.P_F2 is None
    assert 'nonsingular' in d.hinf_error
    res = p.A.T @ d.P + d.P @ p.A + np.eye(2) - d.P @ p.B @ p.B.T @ d.P
    assert rel(res, d.P) < 1e-10
    with pytest.raises(DesignError, match='nonsingular'):
        d.require_hinf('theorem2')
    with pytest.raises(DesignError, match='nonsingular'):
        compute_design(p, g, default_settings(n=2), need_hinf=True)


@pytest.mark.parametrize('omega, zeta', [(0.0, 0.9), (1.0, -0.1)])
def test_pole_placement_rejects_non_positive_parameters(plant, omega, zeta):
    with pytest.raises(DesignError, match='omega > 0 and zeta > 0'):
        pole_placement_start(plant.A, omega, zeta)


def test_unknown_hinf_method_is_a_design_error(plant):
    with pytest.raises(DesignError, match='unknown H-infinity method'):
        hinf_design(plant.A, I8, I8, method='magic')


def test_textbook_iteration_from_zero_is_refused(plant):
    """docs/method.md 6: from M0 = 0 the iteration does not converge (a small budget: fast)."""
    with pytest.raises(DesignError, match='did not converge'):
        hinf_design(plant.A, I8, I8, method='iteration', start='zero', maxiter=60)


def test_textbook_iteration_from_zero_drifts_towards_f1_zero_and_the_imaginary_axis(plant):
    """More iterations: smaller F1 and a closed-loop eigenvalue closer to 0 (docs/method.md 6)."""
    out = []
    for its in (30, 120):
        F1, F2, done, conv = lemma1_iteration(plant.A, I8, I8, 20.0, np.zeros((8, 8)),
                                              max_iter=its)
        assert not conv
        maxre = np.max(np.linalg.eigvals(certificate.closed_loop_f1(plant.A, F1, F2)).real)
        out.append((np.linalg.norm(F1), maxre))
    (f1_a, re_a), (f1_b, re_b) = out
    assert f1_b < f1_a < 1.0, out
    assert re_a < re_b < 0.0 and re_b > -0.05, out


def test_iteration_from_the_pole_placement_start_is_certified(plant):
    F1, F2, cert, info = hinf_design(plant.A, I8, I8, method='iteration',
                                     start='pole_placement', maxiter=50)
    assert cert.certified, cert.reasons
    assert cert.max_real_eig < 0
    assert cert.gamma_achieved <= info['gamma_target']
    assert info['iterations'] <= 50


def test_gamma_min_with_a_tiny_budget_is_certified_and_not_worse(plant):
    F1, F2 = pole_placement_start(plant.A, 1.0, 0.9)
    start = certify_sof(plant.A, F1, F2, I8, I8)
    G1, G2 = gamma_min(plant.A, I8, I8, F1, F2, maxiter=30)
    cert = certify_sof(plant.A, G1, G2, I8, I8)
    assert cert.certified, cert.reasons
    assert cert.gamma_achieved <= start.gamma_achieved


# --- Lyapunov matrices ------------------------------------------------------------------------

def test_P_s_lyapunov_residual_positive_definite_and_independent(plant, design):
    A, B, K, F = plant.A, plant.B, design.K, design.F_o
    As = np.block([[A, -B @ K], [F, A - B @ K - F]])
    Ps = design.P_s
    assert rel(Ps @ As + As.T @ Ps + I8, Ps) < 1e-10
    assert np.min(np.linalg.eigvalsh(Ps)) > 0
    np.testing.assert_allclose(Ps, Ps.T, atol=0)
    np.testing.assert_allclose(Ps, lyapunov_by_kronecker(As, I8), rtol=1e-8, atol=1e-10)
    Ps1, Ps2, Ps4 = design.blocks_ps()
    np.testing.assert_array_equal(Ps1, Ps[:4, :4])
    np.testing.assert_array_equal(Ps2, Ps[:4, 4:])
    np.testing.assert_array_equal(Ps4, Ps[4:, 4:])


def test_P_F2_lyapunov_residual_positive_definite_and_independent(plant, design):
    A = plant.A
    Acl = np.block([[A - design.F2, -A], [design.F1, np.zeros((4, 4))]])
    P = design.P_F2
    assert rel(P @ Acl + Acl.T @ P + I8, P) < 1e-10
    assert np.min(np.linalg.eigvalsh(P)) > 0
    np.testing.assert_allclose(P, lyapunov_by_kronecker(Acl, I8), rtol=1e-8, atol=1e-10)
    P21, P22, P23, P24 = design.blocks_pf2()
    np.testing.assert_array_equal(P23, P22.T)                # Theorem 3: P_F23 = P_F22^T
    np.testing.assert_array_equal(P21, P[:4, :4])
    np.testing.assert_array_equal(P24, P[4:, 4:])


def test_design_scalars_and_coupling_bound(design, graph):
    assert design.c == 15.0
    assert design.a_s == 0.1 and design.a_d == 0.1
    assert design.c_min == pytest.approx(graph.coupling_bound(), rel=1e-15)


# --- determinism and gains files --------------------------------------------------------------

def assert_designs_identical(d1, d2):
    for k, v in d1.__dict__.items():
        w = getattr(d2, k)
        if isinstance(v, np.ndarray):
            assert isinstance(w, np.ndarray) and w.dtype == v.dtype, k
            assert np.array_equal(v, w), k
        elif isinstance(v, certificate.HinfCertificate):
            assert v.to_dict() == w.to_dict(), k
        else:
            assert v == w, k


def test_design_is_deterministic_bit_for_bit(plant, graph):
    d1 = compute_design(plant, graph, default_settings(), need_hinf=True)
    d2 = compute_design(plant, graph, default_settings(), need_hinf=True)
    assert_designs_identical(d1, d2)
    assert d1.fingerprint and d1.fingerprint == d2.fingerprint


def test_fingerprint_depends_on_settings_and_plant(plant, graph):
    s = default_settings()
    fp = s.fingerprint(plant.A, plant.B, graph.coupling_bound())
    assert dataclasses.replace(s, c=16.0).fingerprint(plant.A, plant.B,
                                                      graph.coupling_bound()) != fp
    A2 = np.array(plant.A)
    A2[1, 0] += 1e-9
    assert s.fingerprint(A2, plant.B, graph.coupling_bound()) != fp
    assert dataclasses.replace(s, gains_file='/x.json').fingerprint(
        plant.A, plant.B, graph.coupling_bound()) == fp


def test_gains_file_round_trip_is_exact(plant, graph, tmp_path):
    path = tmp_path / 'gains.json'
    s = default_settings(gains_file=str(path))
    d1 = compute_design(plant, graph, s, need_hinf=True)
    assert path.is_file()
    assert_designs_identical(d1, load_design(path))
    d2 = compute_design(plant, graph, s, need_hinf=True)       # loaded from the file
    assert_designs_identical(d1, d2)
    assert_designs_identical(d1, compute_design(plant, graph, default_settings()))


def test_tampered_uncertified_gains_file_is_refused(plant, graph, tmp_path):
    path = tmp_path / 'gains.json'
    s = default_settings(gains_file=str(path))
    compute_design(plant, graph, s, need_hinf=True)
    d = json.loads(path.read_text())
    d['F1'] = np.zeros((4, 4)).tolist()
    path.write_text(json.dumps(d))
    with pytest.raises(DesignError, match='uncertified'):
        compute_design(plant, graph, s, need_hinf=True)


def test_unreadable_gains_file_is_a_design_error(plant, graph, tmp_path):
    path = tmp_path / 'gains.json'
    path.write_text('{not json')
    with pytest.raises(DesignError, match='cannot read gains file'):
        compute_design(plant, graph, default_settings(gains_file=str(path)))


def test_expensive_design_is_cached_and_reloaded_identically(plant, graph, tmp_path):
    s = default_settings(hinf_method='gamma_min', hinf_maxiter=30)
    d1 = compute_design(plant, graph, s, need_hinf=True, cache_dir=tmp_path)
    files = list(tmp_path.glob('design-*.json'))
    assert [f.name for f in files] == [f'design-{d1.fingerprint}.json']
    d2 = compute_design(plant, graph, s, need_hinf=True, cache_dir=tmp_path)
    assert_designs_identical(d1, d2)
    assert d1.hinf_certificate.certified
    assert d1.hinf_certificate.gamma_achieved <= 13.84


def test_certificate_p_is_the_stabilizing_riccati_solution():
    """The certified P makes A_cl + D D^T P / gamma^2 Hurwitz (it is what bounds the gain)."""
    from resilient_mas_ros.core.certificate import certify_sof, pole_placement_start
    from resilient_mas_ros.core.plant import two_mass_spring

    A = two_mass_spring().A
    F1, F2 = pole_placement_start(A, 1.0, 0.9)
    cert = certify_sof(A, F1, F2, np.eye(8), np.eye(8))
    assert cert.certified and cert.riccati_max_real_eig < 0, cert


@pytest.mark.parametrize('m1,m2', [(1e-300, 0.9), (1.1, 1e-9)], ids=['m1_1e-300', 'm2_1e-9'])
def test_a_degenerate_plant_fails_in_one_line_without_numeric_warnings(m1, m2):
    """
    A plant the solvers overflow on: one DesignError line, no RuntimeWarning on the way.

    (Before, numpy's overflow and scipy's eigenvalue warnings, several lines each, came first.)
    """
    import warnings

    from resilient_mas_ros.core.errors import DesignError
    from resilient_mas_ros.core.scenario import load_scenario
    from paths import CONFIG

    sc = load_scenario(CONFIG / 'paper_theorem4.yaml')
    plant = two_mass_spring(k1=3.0, k2=2.0, m1=m1, m2=m2)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(DesignError) as exc:
            compute_design(plant, sc.graph, sc.design, need_hinf=True)
    assert str(exc.value) and '\n' not in str(exc.value), str(exc.value)
