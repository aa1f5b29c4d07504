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

"""One run of run_scenario.sh: its progress lines get an ETA at the pace seen so far."""
from types import SimpleNamespace

from resilient_mas_ros.cli import team_run
from resilient_mas_ros.cli.team_run import Run


def test_eta_from_the_pace_since_the_first_progress_line(monkeypatch):
    clock = iter([100.0, 104.0, 110.0])
    monkeypatch.setattr(team_run.time, 'monotonic', lambda: next(clock))
    run = SimpleNamespace(first_progress=None)
    line = 'progress: step {} of 3000 (t = 3.0 s of 30 s), index 3.2469'
    assert Run.eta(run, line.format(300)) == ''              # no pace yet
    assert Run.eta(run, line.format(600)) == ', ETA 32 s'    # 300 steps in 4 s, 2400 to go
    assert Run.eta(run, line.format(1200)) == ', ETA 20 s'   # 900 in 10 s, 1800 to go
    assert Run.eta(run, 'no step here') == ''
