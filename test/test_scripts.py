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

"""The scripts refuse malformed numbers with one clear line instead of running with a default."""
import subprocess
import sys

import pytest

from ros_procs import ROOT

SC = 'config/paper_theorem4.yaml'


@pytest.mark.parametrize('argv,message', [
    (['follower.sh', '1', SC, '--rate', 'abc'], "--rate must be a positive number, got 'abc'"),
    (['follower.sh', '1', SC, '--rate', '0'], "--rate must be a positive number, got '0'"),
    (['leader.sh', SC, '--duration', '-1'], "--duration must be a positive number, got '-1'"),
    (['monitor.sh', SC, '--dt', 'x1'], "--dt must be a positive number, got 'x1'"),
    (['leader.sh', SC, '--seed', '1.5'], "--seed must be a non-negative integer, got '1.5'"),
    (['fault_injector.sh', SC, '--domain', 'seven'],
     "--domain must be a non-negative integer, got 'seven'"),
    (['fault_injector.sh', SC, '--domain', '233'],
     "--domain must be a ROS domain 0-232, got '233'"),
    (['monitor.sh', SC, '--telemetry-rate', 'fast'],
     "--telemetry-rate must be a number >= 0, got 'fast'"),
    (['monitor.sh', SC, '--bogus', '3'], 'unknown option --bogus (see --help)'),
    (['follower.sh', '1', SC, '--fault-key', '/nonexistent'],
     'fault key file /nonexistent not found'),
])
def test_agent_scripts_validate_numbers(argv, message):
    """A per-agent script exits 2 naming the option; no node is started."""
    res = subprocess.run(['bash', str(ROOT / 'scripts' / argv[0])] + argv[1:], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert message in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


@pytest.mark.parametrize('value', ['abc', '0', '-2', 'nan', 'inf'])
def test_run_scenario_validates_rate(value):
    """run_scenario's --rate (and --duration) must be a finite number > 0: argparse error 2."""
    res = subprocess.run([sys.executable, '-m', 'resilient_mas_ros.cli.orchestrate', SC,
                          '--rate', value], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr
    assert 'argument --rate: must be a' in res.stderr and repr(value) in res.stderr, res.stderr


def test_run_scenario_validates_and_passes_cpu_dma_latency(tmp_path):
    """--cpu-dma-latency: -1 or more (argparse error 2 else); a value reaches every agent."""
    res = subprocess.run([sys.executable, '-m', 'resilient_mas_ros.cli.orchestrate', SC,
                          '--cpu-dma-latency', '-5'], cwd=ROOT, capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2, res.stderr
    assert 'argument --cpu-dma-latency: must be -1 (the kernel chooses) or >= 0 us' \
        in res.stderr, res.stderr
    from resilient_mas_ros.cli.orchestrate import parse_args
    from resilient_mas_ros.cli.team_run import Run
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.launch_specs import specs

    def knob(*argv):
        run = Run(parse_args([SC, *argv]), load_scenario(SC), 'theorem4', tmp_path, {})
        return {x['name']: x['parameters'].get('cpu_dma_latency')
                for x in specs('team', run.team_args(record=False))}
    run_nodes = ['monitor'] + [f'follower_{i}' for i in range(1, 5)] + ['leader']
    assert knob('--cpu-dma-latency', '0') == dict({'fault_injector': None},
                                                  **dict.fromkeys(run_nodes, 0))
    assert set(knob().values()) == {None}   # default: nothing asked


@pytest.mark.parametrize('script', ['leader.sh', 'follower.sh', 'followers.sh',
                                    'fault_injector.sh', 'monitor.sh', 'recorder.sh',
                                    'live_view.sh'])
def test_agent_script_help_is_about_the_script(script):
    """``--help`` starts with what the script starts, then the common options; exit 0."""
    path = ROOT / 'scripts' / script
    first = next(ln for ln in path.read_text().splitlines()[1:] if ln.startswith('#'))
    res = subprocess.run(['bash', str(path), '--help'], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[0] == first[2:], res.stdout[:300]
    assert 'Common options:' in res.stdout and '--domain ID' in res.stdout, res.stdout
    assert '_agent.sh' not in res.stdout and 'source me' not in res.stdout, res.stdout


@pytest.mark.ros
@pytest.mark.timeout(240)
def test_a_team_of_per_agent_scripts_records_a_report_with_the_hinf_check(ros_env, tmp_path):
    """
    The per-agent recipe (one script per agent, as on separate hosts) records a full report.

    fault_injector.sh, recorder.sh (-p scenario:=FILE: it designs the run's gains from the
    scenario, as each follower does), monitor.sh, four follower.sh and leader.sh --wait-for
    monitor,recorder, in lockstep: the run ends, the recording is complete and its report
    states the H-infinity check (the design is in the recording), with the followers' own
    design fingerprint.
    """
    import json
    import signal

    from forked import cli
    from ros_procs import Procs, wait_until

    sc = str(ROOT / 'config' / 'paper_theorem4.yaml')
    mcap = tmp_path / 'team.mcap'
    common = [sc, '--mode', 'lockstep', '--duration', '0.5']
    scripts = ROOT / 'scripts'
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        procs.start('fault_injector', ['bash', str(scripts / 'fault_injector.sh'), sc])
        procs.start('recorder', ['bash', str(scripts / 'recorder.sh'), str(mcap),
                                 '-p', f'scenario:={sc}'])
        procs.start('monitor', ['bash', str(scripts / 'monitor.sh')] + common)
        for i in range(1, 5):
            procs.start(f'follower_{i}', ['bash', str(scripts / 'follower.sh'), str(i)] + common)
        procs.start('leader', ['bash', str(scripts / 'leader.sh')] + common
                    + ['--wait-for', 'monitor,recorder'])
        run = ['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)]
        codes = procs.wait(run, timeout=180)
        assert set(codes.values()) == {0}, (codes, procs.log('leader')[-2000:])
        wait_until(lambda: 'recording to' in procs.log('recorder'), 30, 'the recorder to record')
        for name in ('fault_injector', 'recorder'):
            procs.signal(name, signal.SIGINT)
        assert procs.wait(['fault_injector', 'recorder'], 60) == \
            {'fault_injector': 0, 'recorder': 0}
    finally:
        procs.stop_all()
    res = cli('report', mcap, '--json')
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)['runs'][0]
    assert rep['complete'] and rep['steps_recorded'] == rep['steps_expected'] == 51, rep
    check = rep['hinf_empirical']
    assert 'unavailable' not in check and check['ratio'] > 0, check
    followers = {ln.rsplit('fingerprint ', 1)[1].split(')')[0]
                 for i in range(1, 5) for ln in procs.log(f'follower_{i}').splitlines()
                 if 'designed here (fingerprint ' in ln}
    assert followers == {rep['design_fingerprint']}, (followers, rep['design_fingerprint'])
