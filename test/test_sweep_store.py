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
The sweep's run store (resilient_mas_ros.study_store).

Every finished run committed at once, ``--resume`` computing only what is missing, failed runs
stored and reported, never lost.
"""
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from resilient_mas_ros import study
from resilient_mas_ros.cli import main
from resilient_mas_ros.study_outputs import write_outputs
from resilient_mas_ros.study_store import FILE_NAME, run_key, RunStore, StoreError

from ros_procs import ROOT
from sweep_helpers import stored

SCEN = ROOT / 'config' / 'paper_theorem4.yaml'
QUICK = ['--duration', '2', '--dt', '0.01']


def test_store_commits_once_refuses_to_overwrite_and_checks_the_scenario(tmp_path):
    combo = (('c', 10),)
    with RunStore(tmp_path, 'h1', '1.0') as db:
        assert db.commit(combo, 1, 'theorem4', {'metrics': {'index_max': 0.1 + 0.2}})
        assert not db.commit(combo, 1, 'theorem4', {'metrics': {'index_max': 9.0}})  # kept once
        assert db.commit(combo, 2, 'theorem4', {'error': 'ValueError: boom'})
        # a failure is replaced by its retry
        assert db.commit(combo, 2, 'theorem4', {'metrics': {'index_max': 1.0}})
        rows = db.rows()
    assert rows[run_key(combo, 1, 'theorem4')]['metrics'] == {'index_max': 0.1 + 0.2}  # exact
    assert rows[run_key(combo, 2, 'theorem4')]['status'] == 'ok'
    with pytest.raises(StoreError, match='already holds 2 run.*--resume'):
        RunStore(tmp_path, 'h1', '1.0')
    with pytest.raises(StoreError, match='another scenario'):
        RunStore(tmp_path, 'h2', '1.0', resume=True)
    with RunStore(tmp_path, 'h1', '1.0', resume=True) as db:
        assert len(db.finished()) == 2
    with RunStore(tmp_path, 'h2', '1.0', fresh=True) as db:
        assert db.rows() == {}
    (tmp_path / 'x').mkdir()
    (tmp_path / 'x' / FILE_NAME).write_text('not a database, just text ' * 100)
    with pytest.raises(StoreError, match='is not a run store'):
        RunStore(tmp_path / 'x', 'h1', '1.0')


def test_a_run_that_raises_is_stored_reported_and_retried_by_resume(tmp_path, monkeypatch,
                                                                    capsys):
    real = study._metrics

    def flaky(raw, source, protocol):
        if protocol == 'standard' and raw['initial']['seed'] == 2:
            raise FloatingPointError('overflow in the plant\nsecond line')
        return real(raw, source, protocol)

    monkeypatch.setattr(study, '_metrics', flaky)
    args = ['sweep', str(SCEN), '--seeds', '1-3', '--protocols', 'theorem4,standard',
            '--jobs', '1', *QUICK, '--out', str(tmp_path)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert '1 of 6 runs failed' in err
    assert 'seed 2, standard: FloatingPointError: overflow in the plant' in err
    assert 'second line' not in err
    runs = json.loads((tmp_path / 'runs.json').read_text())
    bad = [r for r in runs if 'error' in r]
    assert [(r['seed'], r['protocol']) for r in bad] == [(2, 'standard')]
    assert 'index_max' not in bad[0]
    assert next(r for r in runs if r['seed'] == 2 and r['protocol'] == 'theorem4')[
        'ratio_to_standard'] is None
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert [(s['protocol'], s['runs'], s.get('failed')) for s in summary] == [
        ('theorem4', 3, None), ('standard', 2, 1)]
    assert sorted(s for s, in stored(tmp_path, 'status')) == ['error'] + ['ok'] * 5

    monkeypatch.setattr(study, '_metrics', real)
    assert main(args) == 2                      # a store with runs is never overwritten
    assert 'already holds 6 run(s)' in capsys.readouterr().err
    assert main(args + ['--resume']) == 0
    err = capsys.readouterr().err
    assert re.search(r'resuming \S+: 5 of 6 runs stored, computing 1', err), err
    assert sorted(s for s, in stored(tmp_path, 'status')) == ['ok'] * 6
    assert not [r for r in json.loads((tmp_path / 'runs.json').read_text()) if 'error' in r]


def test_sigkill_loses_only_the_runs_in_flight_and_resume_computes_the_rest(tmp_path):
    """A sweep process killed with SIGKILL, then --resume: the exports equal a whole sweep's."""
    out = tmp_path / 'sweep'
    args = [sys.executable, '-m', 'resilient_mas_ros.cli', 'sweep', str(SCEN), '--set',
            'c=10,15', '--seeds', '1-10', '--protocols', 'theorem4,standard', '--jobs', '1',
            *QUICK, '--out', str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 240
    while len(stored(out, 'key, status, finished_at')) < 8:
        assert proc.poll() is None, f'the sweep ended before it was killed: {proc.communicate()}'
        assert time.monotonic() < deadline, 'the sweep stored fewer than 8 runs in 240 s'
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    kept = stored(out, 'key, status, finished_at')
    assert 8 <= len(kept) < 40, len(kept)
    killed_at = max(t for _, _, t in kept)
    res = subprocess.run(args + ['--resume'], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    m = re.search(r'resuming \S+: (\d+) of 40 runs stored, computing (\d+)', res.stderr)
    assert m, res.stderr
    assert (int(m.group(1)), int(m.group(2))) == (len(kept), 40 - len(kept))
    after = stored(out, 'key, status, finished_at')
    assert len(after) == 40 and len({k for k, _, _ in after}) == 40
    assert sum(t > killed_at for _, _, t in after) == 40 - len(kept)   # only the missing ones
    # the exports equal an uninterrupted sweep's
    rows, summary = study.sweep(SCEN, [('c', [10, 15])], seeds=list(range(1, 11)),
                                protocols=['theorem4', 'standard'], jobs=1, progress=False,
                                duration=2.0, dt=0.01)
    ref = tmp_path / 'whole'
    write_outputs(ref, rows, summary, ['c'])
    for name in ('runs.json', 'runs.csv', 'summary.json', 'summary.csv'):
        assert (out / name).read_text() == (ref / name).read_text(), name


def test_parquet_export_holds_every_row_and_column(tmp_path):
    import pyarrow.parquet as pq

    from resilient_mas_ros.study_outputs import write_parquet
    rows = [{'combination': 0, 'design.Q': [1, 2], 'seed': 1, 'protocol': 'theorem4',
             'index_max': 0.1 + 0.2},
            {'combination': 1, 'design.Q': 'identity', 'seed': 1, 'protocol': 'theorem4',
             'error': 'ValueError: boom'}]
    table = pq.read_table(write_parquet(tmp_path / 'runs.parquet', rows)).to_pylist()
    assert [r['seed'] for r in table] == [1, 1]
    assert table[0]['index_max'] == 0.1 + 0.2 and table[1]['index_max'] is None
    assert table[1]['error'] == 'ValueError: boom' and table[0]['error'] is None
    assert [r['design.Q'] for r in table] == ['[1, 2]', '"identity"']   # mixed types: JSON text
