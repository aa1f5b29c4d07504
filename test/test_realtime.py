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
Realtime run of the Theorem 4 scenario through the demo script, against the in-process run.

15 s of the scenario (the demo runs 30 s): over the last third the Theorem 4 ramp has made the
standard protocol's index three times Theorem 4's (in-process: 3.22 against 9.78), so the
comparison holds with margin in half the time. At 50 Hz, not the scenario's 100 Hz: half the steps
are half the CPU, and the indices are the same to 0.1 % (in-process at 50 Hz: 3.22 against 9.77).
"""
import json
import subprocess

import pytest

from ros_procs import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.realtime, pytest.mark.slow, pytest.mark.timeout(600)]


DURATION = 15.0
RATE = 50   # Hz


def test_realtime_theorem4_matches_in_process_and_beats_standard(ros_env, tmp_path):
    res = subprocess.run(
        ['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), 'config/paper_theorem4.yaml',
         '--mode', 'realtime', '--compare-standard', '--json', '--no-record',
         '--duration', f'{DURATION:g}', '--rate', str(RATE),
         '--domain', ros_env['ROS_DOMAIN_ID'], '--out', str(tmp_path)],
        cwd=ROOT, env=ros_env, capture_output=True, text=True, timeout=540)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    obj = json.loads(res.stdout.strip().splitlines()[-1])
    assert obj['mode'] == 'realtime' and obj['protocol'] == 'theorem4'
    assert obj['steps_scored'] == round(DURATION * RATE) + 1, obj['steps_scored']

    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(ROOT / 'config/paper_theorem4.yaml').with_overrides(duration=DURATION)
    ref = simulate(sc, design_for(sc), dt=1.0 / RATE).statistics()
    got = obj['index_mean_last_third']
    rel = abs(got - ref['index_mean_last_third']) / ref['index_mean_last_third']
    assert rel <= 0.15, (f'realtime {got:.4f} vs in-process at the realtime step '
                         f'{ref["index_mean_last_third"]:.4f}: {100 * rel:.1f} % apart')
    std = obj['standard']['index_mean_last_third']
    assert got <= 0.5 * std, f'theorem4 {got:.3f} is not at most half of standard {std:.3f}'
