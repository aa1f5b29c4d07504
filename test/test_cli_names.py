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

"""Bare scenario names work on the command line as they do for the nodes."""
import json

from forked import cli
from ros_procs import ROOT


def test_design_bare_name_json(tmp_path):
    """``resilient-mas design paper_theorem4 --json`` from any directory."""
    res = cli('design', 'paper_theorem4', '--json', cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout.strip().splitlines()[-1])
    by_path = cli('design', str(ROOT / 'config' / 'paper_theorem4.yaml'), '--json', cwd=tmp_path)
    assert d == json.loads(by_path.stdout.strip().splitlines()[-1])
    assert len(d['K'][0]) == 4


def test_simulate_unknown_name_is_one_line_error(tmp_path):
    res = cli('simulate', 'paper_theorem9', cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and 'paper_theorem9' in lines[0] and 'known:' in lines[0], res.stderr
