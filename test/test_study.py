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

"""``resilient-mas sweep``: table shape, reproducibility, bad keys (resilient_mas_ros.study)."""
import csv
import json

from forked import cli
import numpy as np
import pytest

from resilient_mas_ros import study
from resilient_mas_ros.core.design_files import compute_design
from resilient_mas_ros.core.errors import ScenarioError
from resilient_mas_ros.core.metrics import index_statistics
from resilient_mas_ros.core.scenario import load_scenario, parse_scenario
from resilient_mas_ros.core.simulator import simulate

from ros_procs import ROOT

SCEN = ROOT / 'config' / 'paper_theorem4.yaml'
SETS = [('c', [10, 15]), ('faults.0.slope', [0.1, 0.3])]


@pytest.fixture(scope='module')
def swept():
    return study.sweep(SCEN, SETS, seeds=[1, 2, 3], protocols=['theorem4', 'standard'],
                       jobs=2, progress=False, duration=3.0, dt=0.01)


def test_table_shape_and_aggregates(swept):
    rows, summary = swept
    assert len(rows) == 2 * 2 * 3 * 2
    keys = {'combination', 'c', 'faults.0.slope', 'seed', 'protocol', 'index_mean_last_third',
            'index_final', 'index_max', 'ratio_to_standard'}
    assert all(set(r) == keys for r in rows)
    assert {(r['c'], r['faults.0.slope']) for r in rows} == {(10, 0.1), (10, 0.3), (15, 0.1),
                                                             (15, 0.3)}
    for r in rows:
        assert r['index_max'] >= r['index_mean_last_third'] > 0
        if r['protocol'] == 'standard':
            assert r['ratio_to_standard'] == 1.0
        else:
            s = next(q for q in rows if q['protocol'] == 'standard' and q['seed'] == r['seed']
                     and q['combination'] == r['combination'])
            want = r['index_mean_last_third'] / s['index_mean_last_third']
            assert r['ratio_to_standard'] == want
    assert len(summary) == 4 * 2
    for s in summary:
        vals = [r['index_mean_last_third'] for r in rows
                if r['combination'] == s['combination'] and r['protocol'] == s['protocol']]
        assert s['runs'] == 3
        assert s['index_mean_last_third_mean'] == pytest.approx(np.mean(vals), rel=1e-12)
        assert s['index_mean_last_third_p50'] == pytest.approx(np.median(vals), rel=1e-12)
        assert s['index_mean_last_third_p5'] <= s['index_mean_last_third_p95']


def test_each_run_is_the_simulation_it_names(swept):
    """A row reproduces alone: the scenario with its values and seed, simulated directly."""
    rows, _ = swept
    r = next(q for q in rows if q['c'] == 10 and q['faults.0.slope'] == 0.3 and q['seed'] == 2
             and q['protocol'] == 'theorem4')
    sc = load_scenario(SCEN)
    raw = dict(sc.raw, design=dict(sc.raw['design'], c=10),
               faults=[dict(sc.raw['faults'][0], slope=0.3), sc.raw['faults'][1]],
               initial={'seed': 2},
               simulation=dict(sc.raw['simulation'], dt=0.01, duration=3.0))
    sc2 = parse_scenario(raw)
    res = simulate(sc2, compute_design(sc2.plant, sc2.graph, sc2.design, need_hinf=True))
    s = index_statistics(res.t, res.index)
    assert r['index_mean_last_third'] == s['index_mean_last_third']
    assert r['index_max'] == s['index_max']


def test_reproducible_with_any_number_of_jobs(swept):
    rows, summary = swept
    again, summary1 = study.sweep(SCEN, SETS, seeds=[1, 2, 3],
                                  protocols=['theorem4', 'standard'], jobs=1, progress=False,
                                  duration=3.0, dt=0.01)
    assert again == rows and summary1 == summary


def test_seeds_change_initial_states_and_noise():
    base = load_scenario(ROOT / 'config' / 'no_faults.yaml').raw
    base = dict(base, faults=[{'agents': 'all', 'channel': 'sensor', 'profile': 'noise',
                               'std': 0.1, 'seed': 4}])
    r1, r2 = study.run_raw(base, (), 1), study.run_raw(base, (), 2)
    assert r1['initial']['seed'] == 1 and r2['initial']['seed'] == 2
    assert r1['faults'][0]['seed'] != r2['faults'][0]['seed']
    assert study.run_raw(base, (), 1) == r1
    assert base['faults'][0]['seed'] == 4               # the base is not modified


def _cli(*args):
    return cli('sweep', SCEN, *args, timeout=300)


def test_cli_writes_tables_and_box_plots(tmp_path):
    res = _cli('--set', 'c=10,15', '--seeds', '1-2', '--protocols', 'theorem4,standard',
               '--jobs', '2', '--duration', '2', '--dt', '0.01', '--out', tmp_path)
    assert res.returncode == 0, res.stderr
    assert 'sweep' in res.stderr                          # the progress bar
    assert 'ratio to standard' in res.stdout
    with open(tmp_path / 'runs.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8 and rows[0]['c'] == '10'
    assert len(json.loads((tmp_path / 'summary.json').read_text())) == 4
    for name in ('box_index_mean_last_third.png', 'box_ratio_to_standard.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('args, msg', [
    (['--set', 'faults.5.value=1'], '--set faults.5.value: faults has 2 entries (0..1), no '
                                    'entry 5'),
    (['--set', 'faults.0.slop=1'], '--set (faults.0.slop=1): faults[0]: unknown key(s) '
                                   "['slop']"),
    (['--set', 'desgn.c=1'], "--set desgn.c: unknown key 'desgn'"),
    (['--set', 'design.hinf.omga=1'], "design.hinf: unknown key(s) ['omga']"),
    (['--set', 'faults.x.slope=1'], '--set faults.x.slope: faults is a list: index it with a '
                                    "number, got 'x'"),
    (['--set', 'c=-1'], '--set (c=-1): design.c: must be > 0'),
    (['--set', 'c'], "--set: expected PATH=VALUE[,VALUE...], got 'c'"),
    (['--set', 'c=1,,2'], '--set c: needs one or more comma-separated values'),
    (['--seeds', '5-1'], "--seeds: expected e.g. '1-20'"),
    (['--protocols', 'theorem9'], "--protocols: unknown protocol 'theorem9'"),
    (['--jobs', '0'], '--jobs: must be >= 1'),
    (['--jobs', '2', '--scheduler', 'tcp://127.0.0.1:1'], '--jobs: the Dask cluster has its own '
                                                          'workers'),
])
def test_bad_arguments_get_one_error_line_naming_the_key(tmp_path, capsys, args, msg):
    from resilient_mas_ros.cli import main
    rc = main(['sweep', str(SCEN), *args, '--out', str(tmp_path / 'o')])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('resilient-mas sweep: error: '), err
    assert msg in lines[0], lines[0]
    assert not (tmp_path / 'o').exists()


def test_parse_helpers():
    assert study.parse_set('faults.0.value=0.1, 0.5') == ('faults.0.value', [0.1, 0.5])
    got = study.parse_set('design.Q=[1,2,3,4],identity')
    assert got == ('design.Q', [[1, 2, 3, 4], 'identity'])
    assert study.parse_seeds('1-3,7') == [1, 2, 3, 7]
    with pytest.raises(ScenarioError, match='distinct'):
        study.parse_seeds('1,1')
