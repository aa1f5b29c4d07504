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
What the H-infinity certificate bounds (core.l2gain), measured.

``certify``, the empirical ratio of a run's own faults, and the statement in the ``design`` output.
"""
import json
from types import SimpleNamespace

from forked import cli
import numpy as np
from paths import CONFIG
import pytest
from resilient_mas_ros.core import l2gain
from resilient_mas_ros.core.certificate import closed_loop_f1
from resilient_mas_ros.core.design_files import compute_design
from resilient_mas_ros.core.scenario import load_scenario
from resilient_mas_ros.core.simulator import simulate
from scipy.integrate import solve_ivp
import yaml


@pytest.fixture(scope='module')
def th4():
    sc = load_scenario(CONFIG / 'paper_theorem4.yaml')
    return sc, compute_design(sc.plant, sc.graph, sc.design, need_hinf=True)


def _norm_by_frequency_sweep(Acl, Q, Cz):
    ws = np.concatenate([[0.0], np.logspace(-3, 2, 4000)])
    return max(np.linalg.svd(Cz @ np.linalg.solve(1j * w * np.eye(Acl.shape[0]) - Acl, Q),
                             compute_uv=False)[0] for w in ws)


def test_channel_norms_from_the_matrices(th4):
    """
    Each physical channel's norm per unit |d| is at most gamma; checked by a frequency sweep.

    'both' contains the two others; the full d input (D = I) gives gamma itself.
    """
    sc, d = th4
    A, B, st = sc.plant.A, sc.plant.B, sc.design
    Acl = closed_loop_f1(A, d.F1, d.F2)
    Qt = l2gain.performance_weight(d.F1, d.F2, st.Qbar, st.Rbar)
    Cz = np.linalg.cholesky(Qt).T
    gamma = d.hinf_certificate.gamma_achieved
    assert _norm_by_frequency_sweep(Acl, np.eye(8), Cz) == pytest.approx(gamma, rel=1e-4)
    g = {ch: l2gain.channel_gain(A, B, d.F1, d.F2, st.Qbar, st.Rbar, ch) for ch in l2gain.CHANNELS}
    for ch, r in g.items():
        from scipy.linalg import orth
        Q = orth(l2gain.channel_matrix(ch, B))
        assert r['norm'] == pytest.approx(_norm_by_frequency_sweep(Acl, Q, Cz), rel=1e-4), ch
        assert r['peak_sigma'] == pytest.approx(r['norm'], rel=1e-6), ch
        assert r['norm'] <= gamma * (1 + 1e-9)
    assert g['both']['norm'] >= max(g['sensor']['norm'], g['actuator']['norm'])
    print({ch: (round(r['norm'], 4), round(r['peak_frequency'], 4)) for ch, r in g.items()})
    # the numbers of docs/results.md (paper example, default gains)
    assert g['sensor']['norm'] == pytest.approx(9.829, abs=1e-3)
    assert g['both']['norm'] == pytest.approx(10.248, abs=1e-3)
    assert g['actuator']['norm'] == pytest.approx(1.3367, abs=1e-3)


def test_storage_matrix_gives_the_dissipation_inequality(th4):
    """``int |w|^2 <= gamma^2 int |d|^2 + x(0)' P x(0)`` on an exact ODE solution of (29)."""
    sc, d = th4
    A, st = sc.plant.A, sc.design
    Acl = closed_loop_f1(A, d.F1, d.F2)
    Qt = l2gain.performance_weight(d.F1, d.F2, st.Qbar, st.Rbar)
    gamma = d.hinf_certificate.gamma
    P = l2gain.storage_matrix(Acl, Qt, gamma)
    res = Acl.T @ P + P @ Acl + Qt + P @ P / gamma ** 2
    assert np.max(np.abs(res)) < 1e-8 * np.max(np.abs(P))
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=8)
    amp = rng.normal(size=8)

    def f(t, y):
        dd = amp * np.sin(0.7 * t)
        x = y[:8]
        return np.concatenate([Acl @ x + dd, [x @ Qt @ x, dd @ dd]])

    sol = solve_ivp(f, (0, 40), np.concatenate([x0, [0, 0]]), rtol=1e-10, atol=1e-12)
    Ew, Ed = sol.y[8, -1], sol.y[9, -1]
    assert Ew <= gamma ** 2 * Ed + x0 @ P @ x0
    assert Ew > 0.01 * (gamma ** 2 * Ed + x0 @ P @ x0)      # and the bound is not vacuous


@pytest.mark.parametrize('scenario, channel', [
    ('paper_theorem4', None), ('paper_theorem2', None), ('paper_theorem4', 'actuator'),
])
def test_certify_measured_ratio_below_gamma_and_at_the_channel_norm(scenario, channel):
    """The CLI drives every follower of the sampled loop with the worst-direction input."""
    res = cli('certify', CONFIG / f'{scenario}.yaml', '--dt', '0.01', '--length', '40',
              '--rise', '5', '--json', *(['--channel', channel] if channel else []),
              timeout=300)
    assert res.returncode == 0, res.stderr
    r = json.loads(res.stdout)
    msg = (f'{scenario} {r["channel"]}: measured {r["measured_ratio"]:.4f}, channel norm '
           f'{r["channel_norm"]:.4f}, gamma {r["gamma_certified"]:.4f}, peak at '
           f'{r["peak_frequency"]:.4f} rad/s')
    print(msg)
    assert r['channel'] == (channel or {'paper_theorem4': 'both',
                                        'paper_theorem2': 'sensor'}[scenario])
    assert r['measured_ratio'] <= r['gamma_certified'], msg
    assert r['measured_ratio'] == pytest.approx(r['channel_norm'], rel=0.05), msg
    assert all(abs(v / r['measured_ratio'] - 1) < 1e-6 for v in r['measured_per_agent'])
    assert 'derivative' in r['statement'] and 'tracking error' in r['statement']


def test_certify_text_and_refusals():
    res = cli('certify', CONFIG / 'paper_theorem3.yaml')
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        'resilient-mas certify: error: protocol: certify needs an H-infinity protocol '
        "('theorem2', 'theorem4'), the scenario runs 'theorem3'"]
    res = cli('certify', CONFIG / 'paper_theorem4.yaml', '--rise', '30', '--length', '40')
    assert res.returncode == 2 and 'need 0 < 2 rise <= length' in res.stderr, res.stderr


def _series_from_sim(res, sc, d):
    """
    Return the fields hinf_empirical reads, filled from an in-process run.

    As a recording is.
    """
    xbar, xhat, dhat, ds, da = l2gain.run_signals(res, sc.plant.B)
    return SimpleNamespace(protocol=res.protocol, design=d.to_dict(),
                           scenario_text=yaml.safe_dump(sc.raw), t=res.t, xbar=xbar,
                           shared=xhat, estimates={'delta_s_hat': dhat}, delta_s=ds,
                           delta_a=da)


def test_empirical_ratio_of_the_paper_run_respects_the_certified_bound(th4):
    """Theorem 4 under the paper's ramp: ||w|| <= sqrt(gamma^2 ||d||^2 + x_T(0)' P x_T(0))."""
    from resilient_mas_ros.recording.analysis import hinf_empirical

    sc, d = th4
    res = simulate(sc, d)
    h = hinf_empirical(_series_from_sim(res, sc, d))
    print({k: h[k] for k in ('ratio', 'gamma', 'measured_w', 'bound_w', 'initial_term')})
    assert h['measured_w'] <= h['bound_w']
    assert 0 < h['ratio'] < h['gamma']        # the ramp is a DC input: below even the norm
    # hand computation over the 4 agents: w from e and delta_tilde, d from the faults
    e = res.xbar - _series_from_sim(res, sc, d).shared - res.estimates['delta_s_hat']
    dt_ = sc.dt
    Qt = l2gain.performance_weight(d.F1, d.F2, sc.design.Qbar, sc.design.Rbar)
    xT = np.concatenate([e, res.delta_s - res.estimates['delta_s_hat']], axis=-1)
    w2 = np.einsum('ati,ij,atj->at', xT, Qt, xT)
    Ew = np.sum(0.5 * (w2[:, 1:] + w2[:, :-1]) * dt_)
    rate = np.array([0.2, 0, 0, 0])
    Ed = sum(np.sum((rate + sc.plant.B[:, 0] * res.delta_a[i, :-1, :1]) ** 2 + rate ** 2) * dt_
             for i in range(4))
    assert h['ratio'] == pytest.approx(np.sqrt(Ew / Ed), rel=1e-9)
    # Theorem 3 is adaptive: no H-infinity statement in its report
    assert hinf_empirical(SimpleNamespace(protocol='theorem3')) is None


def test_design_output_states_what_gamma_bounds():
    res = cli('design', CONFIG / 'paper_theorem4.yaml')
    assert res.returncode == 0, res.stderr
    assert 'What gamma bounds: ' + l2gain.STATEMENT in res.stdout
    assert 'sensor (d = [I; I] d(delta_s)/dt) 9.8290' in res.stdout, res.stdout
    res = cli('design', CONFIG / 'paper_theorem4.yaml', '--json')
    s = json.loads(res.stdout)
    assert s['hinf_statement'] == l2gain.STATEMENT
    assert s['hinf_channel_norms']['both'] == pytest.approx(10.248, abs=1e-3)
