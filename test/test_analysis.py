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

"""Report and plots from a real recorded run; bad recordings get clear errors or warnings."""
import json
import subprocess

from forked import cli
import numpy as np
import pytest

from ros_procs import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory):
    """
    Return the demo script's run in lockstep (records by default): theorem3, 2 s, and standard.

    The followers run two to a process (--followers-per-process 2: scripts/followers.sh).
    """
    import os

    from conftest import lease_test_domain
    from resilient_mas_ros.domain_lease import LEASED_ENV
    out = tmp_path_factory.mktemp('run')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with lease_test_domain() as lease:   # no other process takes it meanwhile
        env[LEASED_ENV] = str(lease.domain)   # held for the run
        res = subprocess.run(
            ['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), 'config/paper_theorem3.yaml',
             '--mode', 'lockstep', '--duration', '2', '--compare-standard', '--json',
             '--followers-per-process', '2', '--domain', str(lease.domain), '--out', str(out)],
            cwd=ROOT, env=env, capture_output=True, text=True, timeout=360)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    logs = sorted(p.name for p in (out / 'logs').glob('follower*.log'))
    assert logs == ['followers_1-2.log', 'followers_3-4.log'], logs
    # the standard run's logs beside the first run's, not over them
    std = sorted(p.name for p in (out / 'logs' / 'standard').glob('follower*.log'))
    assert std == logs, std
    assert 'follower 1: protocol theorem3' in (out / 'logs' / logs[0]).read_text()
    assert 'follower 1: protocol standard' in (out / 'logs' / 'standard' / logs[0]).read_text()
    return out, json.loads(res.stdout.strip().splitlines()[-1])


def test_report_from_recording_equals_in_process_run(recorded_run):
    out, summary = recorded_run
    files = [out / 'paper_theorem3_theorem3.mcap', out / 'paper_theorem3_standard.mcap']
    res = cli('report', *files, '--json')
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    runs = {r['protocol']: r for r in rep['runs']}
    assert set(runs) == {'theorem3', 'standard'}

    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    from resilient_mas_ros.core.metrics import index_statistics

    sc = load_scenario(ROOT / 'config/paper_theorem3.yaml').with_overrides(duration=2.0)
    steps = np.arange(0, 2001, 10)      # default telemetry 100 Hz of the 1 kHz lockstep steps
    for prot, r in runs.items():
        assert r['complete'], r['problem']
        assert r['telemetry_every'] == 10 and r['telemetry_rate'] == pytest.approx(100.0)
        assert r['steps_recorded'] == r['steps_expected'] == 201, 'samples were lost'
        sim = simulate(sc, design_for(sc), prot)
        ref = index_statistics(sim.t[steps], sim.index[steps])    # at the recorded steps
        for key in ('index_mean_last_third', 'index_final', 'index_max'):
            assert abs(r[key] - ref[key]) <= 1e-9, (prot, key, r[key], ref[key])
        assert abs(r['index_mean_last_third']
                   - sim.statistics()['index_mean_last_third']) > 0   # really a subsample
        assert r['seed'] == sc.seed and r['package_version']
        assert r['command_line'], 'the recording does not say how it was made'
    th3 = runs['theorem3']
    assert {(f['agent'], f['channel'], f['profile']) for f in th3['fault_onsets']} == \
        {(i, ch, 'sinusoid') for i in range(1, 5) for ch in ('sensor', 'actuator')}
    kinds = {e['estimate'] for e in th3['estimates']}
    assert kinds == {'delta_s_hat', 'd_a_hat'}, kinds
    assert all(np.isfinite(e['rms_error_last_third']) for e in th3['estimates'])
    assert rep['ratio_to_standard'] == pytest.approx(
        th3['index_mean_last_third'] / runs['standard']['index_mean_last_third'])
    # the demo script wrote the same report and the figures
    assert (out / 'report.txt').is_file() and (out / 'report.json').is_file()
    assert (out / 'paper_theorem3_theorem3_lockstep.png').stat().st_size > 10_000
    assert abs(summary['index_mean_last_third'] - th3['index_mean_last_third']) <= 1e-9
    assert 'telemetry at 100 Hz: every 10 step(s)' in (out / 'report.txt').read_text()


def test_report_states_the_hinf_ratio_of_the_runs_own_faults(tmp_path):
    """
    A recorded Theorem 4 run (lockstep, 2 s).

    The report's empirical L2 ratio is the one computed from the in-process run at the
    recorded (telemetry) steps (lockstep is bit-identical), below the certified bound.
    """
    import os
    from types import SimpleNamespace

    import yaml

    from conftest import lease_test_domain
    from resilient_mas_ros.domain_lease import LEASED_ENV
    from resilient_mas_ros.core import l2gain
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate
    from resilient_mas_ros.recording.analysis import hinf_empirical, load_run

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with lease_test_domain() as lease:   # no other process takes it meanwhile
        env[LEASED_ENV] = str(lease.domain)   # held for the run
        res = subprocess.run(
            ['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), 'config/paper_theorem4.yaml',
             '--mode', 'lockstep', '--duration', '2', '--json', '--domain', str(lease.domain),
             '--out', str(tmp_path)], cwd=ROOT, env=env, capture_output=True, text=True,
            timeout=360)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    rep = cli('report', tmp_path / 'paper_theorem4_theorem4.mcap', '--json')
    assert rep.returncode == 0, rep.stderr
    h = json.loads(rep.stdout)['runs'][0]['hinf_empirical']
    assert h['statement'] == l2gain.STATEMENT
    assert h['measured_w'] <= h['bound_w'], h
    sc = load_scenario(ROOT / 'config/paper_theorem4.yaml').with_overrides(duration=2.0)
    d = design_for(sc)
    r = simulate(sc, d)
    # the recording holds the telemetry steps (default 100 Hz: every 10th of the 1 ms steps);
    # the in-process signals are taken at the same steps
    rec = load_run(tmp_path / 'paper_theorem4_theorem4.mcap')
    k = np.round(rec.t / 1e-3).astype(int)
    assert rec.start['telemetry_every'] == 10 and list(k) == list(range(0, 2001, 10))
    xbar, xhat, dhat, ds, da = (a[:, k] for a in l2gain.run_signals(r, sc.plant.B))
    # the recording has no applied-fault sample at the last step (no input is applied there)
    assert np.isnan(rec.delta_a[:, -1]).all() and not np.isnan(rec.delta_a[:, :-1]).any()
    ds = np.where(np.isnan(rec.delta_s), np.nan, ds)
    da = np.where(np.isnan(rec.delta_a), np.nan, da)
    ref = hinf_empirical(SimpleNamespace(
        protocol='theorem4', design=d.to_dict(), scenario_text=yaml.safe_dump(sc.raw), t=r.t[k],
        xbar=xbar, shared=xhat, estimates={'delta_s_hat': dhat}, delta_s=ds, delta_a=da))
    for key in ('ratio', 'energy_w', 'energy_d', 'bound_w'):
        assert h[key] == pytest.approx(ref[key], rel=1e-9), (key, h[key], ref[key])
    text = cli('report', tmp_path / 'paper_theorem4_theorem4.mcap')
    assert "H-infinity, this run's own faults: ||w|| / ||d|| = " in text.stdout, text.stdout


def test_plot_from_recording(recorded_run, tmp_path):
    out, _ = recorded_run
    res = cli('plot', out / 'paper_theorem3_theorem3.mcap', out / 'paper_theorem3_standard.mcap',
              '--out', tmp_path)
    assert res.returncode == 0, res.stderr
    pngs = sorted(p.name for p in tmp_path.glob('*.png'))
    assert pngs == ['paper_theorem3_theorem3_estimates.png',
                    'paper_theorem3_theorem3_lockstep.png']
    for p in tmp_path.glob('*.png'):
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_the_shipped_layout_finds_every_path_in_a_recording(recorded_run):
    """
    docs/foxglove_layout.json against a real recording (the demo's run, lockstep, 2 s).

    Every topic a panel reads is a channel of the MCAP (but the command topic, which the team
    only reads, and the live view's own series), and every message path resolves in its
    recorded messages: the field exists, an index within it. The layout then plays the
    recording as it shows a live team.
    """
    from rosbags.highlevel import AnyReader

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes.live_view import SERIES
    from test_foxglove_layout import LAYOUT, layout_paths

    out, _ = recorded_run
    paths = list(layout_paths(json.loads(LAYOUT.read_text())))
    wanted = {topic for _, _, topic, _, _ in paths} - {topics.INJECTOR_COMMAND, SERIES}
    first = {}
    with AnyReader([out / 'paper_theorem3_theorem3.mcap']) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        assert {c.topic for c in conns} == wanted, wanted - {c.topic for c in conns}
        for conn, _, raw in reader.messages(connections=conns):
            if conn.topic not in first:
                first[conn.topic] = reader.deserialize(raw, conn.msgtype)
            if len(first) == len(wanted):
                break
    for panel, path, topic, field, index in paths:
        if topic not in wanted or field is None:
            continue
        value = getattr(first[topic], field)
        assert index is None or index < len(value), f'{panel}: {path}: {len(value)} entries'


def test_a_long_run_is_read_at_every_kth_step_with_bounded_memory(recorded_run, monkeypatch):
    """
    The value budget per series.

    A recording read under a small budget holds exactly the full read's rows at every stride-th
    recorded step and the last (so memory is bounded by the budget, not the run length), says
    its stride, and reports progress on the way.
    """
    from resilient_mas_ros.recording import analysis
    from resilient_mas_ros.recording.analysis import load_run, report
    monkeypatch.setattr(analysis, 'PROGRESS_EVERY', 1000)
    out, _ = recorded_run
    path = out / 'paper_theorem3_theorem3.mcap'
    full = load_run(path)
    calls = []
    # 30 rows of the 201 recorded ones (telemetry at 100 Hz of the 2001 steps at 1 ms)
    assert full.x.shape[1] == 201
    budget = full.x.shape[0] * full.x.shape[2] * 30
    part = load_run(path, progress=lambda done, total: calls.append((done, total)),
                    max_values=budget)
    stride = part.stride
    assert stride == 7 and part.x.size <= budget + part.x.shape[0] * part.x.shape[2]
    rows = list(range(0, 201, stride)) + ([200] if 200 % stride else [])
    assert np.array_equal(part.t, full.t[rows])
    for name in ('x', 'xbar', 'shared', 'delta_s', 'delta_a'):
        assert np.array_equal(getattr(part, name), getattr(full, name)[:, rows],
                              equal_nan=True), name
    assert np.array_equal(part.x0, full.x0[rows])
    for lb, est in full.estimates.items():
        assert np.array_equal(part.estimates[lb], est[:, rows], equal_nan=True), lb
    assert np.array_equal(part.index, full.index[rows], equal_nan=True)
    assert report(part)['every_kth_step'] == 7 and report(full)['every_kth_step'] == 1
    assert calls and all(t is not None and 0 < d <= t for d, t in calls), calls


def test_truncated_recording_gives_partial_report_with_warning(recorded_run, tmp_path):
    out, _ = recorded_run
    src = out / 'paper_theorem3_theorem3.mcap'
    cut = tmp_path / 'cut.mcap'
    data = src.read_bytes()
    cut.write_bytes(data[:int(len(data) * 0.6)])
    res = cli('report', cut, '--json')
    assert res.returncode == 0, res.stderr
    assert 'warning' in res.stderr and 'Traceback' not in res.stderr
    r = json.loads(res.stdout)['runs'][0]
    assert not r['complete']
    assert 0 < r['steps_recorded'] < r['steps_expected']


@pytest.mark.parametrize('kind', ['missing', 'empty', 'not_mcap', 'directory'])
@pytest.mark.parametrize('verb', ['report', 'plot'])
def test_bad_files_get_one_clear_error(tmp_path, kind, verb):
    path = tmp_path / f'{kind}.mcap'
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'not_mcap':
        path.write_text('hello, I am a text file\n' * 10)
    elif kind == 'directory':
        path.mkdir()
    args = [verb, path] + (['--out', tmp_path / 'figs'] if verb == 'plot' else [])
    res = cli(*args)
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert 'Traceback' not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'error' in lines[0] and str(path.name) in lines[0], res.stderr


def test_recording_without_a_run_is_a_clear_error(tmp_path):
    """An MCAP file of something else (no start signal) is refused with a reason."""
    from mcap.writer import Writer
    path = tmp_path / 'other.mcap'
    with open(path, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2', library='test')
        w.finish()
    res = cli('report', path)
    assert res.returncode == 2 and 'no start signal' in res.stderr, res.stderr
