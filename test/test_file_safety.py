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
A scenario (or the user) can never make the tools replace what is not the project's own file.

Issue 13: ``design.gains_file: /dev/null`` made ``resilient-mas design`` (run as root) replace the
device node with a JSON file. Every case here uses a temp folder of its own; the device case makes
its own character device with mknod (skipped with the reason where that is not permitted), so no
test ever points the tools at a real /dev node.
"""
import json
import os
from pathlib import Path
import stat

from forked import cli
import numpy as np
from paths import ROOT
import pytest
from resilient_mas_ros.core import design_files
from resilient_mas_ros.core.design_files import compute_design, load_design, save_design
from resilient_mas_ros.core.errors import UnsafePathError
from resilient_mas_ros.core.graph import make_graph
from resilient_mas_ros.core.plant import two_mass_spring
from resilient_mas_ros.core.safe_files import read_json_file
from resilient_mas_ros.core.scenario import load_scenario
import yaml


@pytest.fixture(scope='module')
def a_design():
    from test_core_design import default_settings
    g = make_graph([[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], [1, 0, 0, 0])
    return compute_design(two_mass_spring(), g, default_settings())


def _tree(folder):
    """Every path under ``folder`` with its type and, for regular files, its bytes."""
    out = {}
    for p in sorted(Path(folder).rglob('*')):
        st = os.lstat(p)
        out[str(p)] = (stat.S_IFMT(st.st_mode),
                       p.read_bytes() if stat.S_ISREG(st.st_mode) else None)
    return out


def _make(kind, path):
    if kind == 'fifo':
        os.mkfifo(path)
    elif kind == 'directory':
        path.mkdir()
    elif kind == 'symlink':
        target = path.parent / 'real.json'
        target.write_text('{"K": [1], "c_min": 1, "fingerprint": "x"}')
        path.symlink_to(target)
    elif kind == 'device':
        try:
            os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))   # like /dev/null
        except (PermissionError, OSError) as exc:
            pytest.skip(f'cannot make a character device here ({exc}); the FIFO, directory '
                        'and symlink cases cover the same check')
    elif kind == 'foreign':
        path.write_text('precious data, not a design\n')
    else:
        raise AssertionError(kind)


KINDS = ['fifo', 'directory', 'symlink', 'device', 'foreign']


@pytest.mark.parametrize('kind', KINDS)
def test_save_design_never_replaces_what_is_not_ours(tmp_path, a_design, kind):
    target = tmp_path / 'gains.json'
    _make(kind, target)
    before = _tree(tmp_path)
    with pytest.raises(UnsafePathError, match='refusing to replace'):
        save_design(a_design, target)
    assert _tree(tmp_path) == before, 'something in the folder changed (or a temp file stayed)'


def test_save_design_creates_and_replaces_its_own_file(tmp_path, a_design):
    target = tmp_path / 'gains.json'
    save_design(a_design, target)
    assert load_design(target).fingerprint == a_design.fingerprint
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o644
    save_design(a_design, target)   # an earlier design may be replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ['gains.json']


def test_save_design_needs_an_existing_folder(tmp_path, a_design):
    with pytest.raises(UnsafePathError, match='does not exist'):
        save_design(a_design, tmp_path / 'no' / 'such' / 'gains.json')
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_no_temp_file(tmp_path, a_design, monkeypatch):
    target = tmp_path / 'gains.json'
    save_design(a_design, target)
    original = target.read_bytes()

    def broken_replace(src, dst):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(os, 'replace', broken_replace)
    with pytest.raises(OSError, match='No space'):
        save_design(a_design, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['gains.json']
    assert target.read_bytes() == original


def test_reading_a_fifo_does_not_block(tmp_path):
    fifo = tmp_path / 'f.json'
    os.mkfifo(fifo)
    with pytest.raises(UnsafePathError, match='FIFO'):
        read_json_file(fifo)


def test_oversized_file_is_refused_unread(tmp_path, monkeypatch):
    import resilient_mas_ros.core.safe_files as sf
    monkeypatch.setattr(sf, 'MAX_JSON_BYTES', 10)
    p = tmp_path / 'big.json'
    p.write_text(json.dumps({'K': list(range(10))}))
    with pytest.raises(UnsafePathError, match='more than'):
        read_json_file(p)


def _scenario(folder, gains_file):
    raw = yaml.safe_load((ROOT / 'config' / 'paper_theorem4.yaml').read_text())
    raw['design']['gains_file'] = gains_file
    path = folder / 'scen.yaml'
    path.write_text(yaml.safe_dump(raw))
    return path


def _design_cli(scenario, cwd):
    return cli('design', scenario, cwd=cwd, timeout=60)


# (case, how to make the target inside the 'elsewhere' folder or None, gains_file value)
CLI_CASES = [
    ('fifo', 'fifo', 'ELSEWHERE/g.json'),
    ('directory', 'directory', 'ELSEWHERE/g.json'),
    ('device', 'device', 'ELSEWHERE/g.json'),
    ('symlink', 'symlink', 'ELSEWHERE/g.json'),
    ('foreign file', 'foreign', 'ELSEWHERE/g.json'),
    ('missing, absolute, outside the scenario folder', None, 'ELSEWHERE/g.json'),
    ('missing, relative, escaping with ..', None, '../elsewhere/g.json'),
    ('missing folder inside the scenario folder', None, 'sub/dir/g.json'),
]


@pytest.mark.parametrize('case,kind,value', CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_scenario_gains_file_cannot_write_outside_or_clobber(tmp_path, case, kind, value):
    scen_dir = tmp_path / 'scen'
    elsewhere = tmp_path / 'elsewhere'
    cwd = tmp_path / 'cwd'
    for d in (scen_dir, elsewhere, cwd):
        d.mkdir()
    if kind is not None:
        _make(kind, elsewhere / 'g.json')
    scenario = _scenario(scen_dir, value.replace('ELSEWHERE', str(elsewhere)))
    before = _tree(tmp_path)
    r = _design_cli(scenario, cwd)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'gains' in lines[0], r.stderr
    assert 'Traceback' not in r.stderr
    assert _tree(tmp_path) == before, 'a file was written or changed'


def test_relative_gains_file_lives_beside_the_scenario(tmp_path):
    scen_dir, cwd = tmp_path / 'scen', tmp_path / 'cwd'
    scen_dir.mkdir()
    cwd.mkdir()
    scenario = _scenario(scen_dir, 'gains.json')
    r = _design_cli(scenario, cwd)
    assert r.returncode == 0, r.stderr
    assert (scen_dir / 'gains.json').is_file()
    assert list(cwd.iterdir()) == []
    sc = load_scenario(scenario)   # and it is read back from there, verified
    d = design_files.design_for(sc)
    np.testing.assert_array_equal(d.K, load_design(scen_dir / 'gains.json').K)


def test_write_gains_flag_obeys_the_same_rules(tmp_path):
    fifo = tmp_path / 'out.json'
    os.mkfifo(fifo)
    r = cli('design', ROOT / 'config' / 'paper_theorem4.yaml', '--write-gains', fifo, timeout=60)
    assert r.returncode == 2 and 'FIFO' in r.stderr, r.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
