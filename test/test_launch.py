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
Launch files: what they start, run as a team, and through launch.

Launch files: what they start (checked always, without launch), the same processes run as a team
(always), and the launch file itself through launch's LaunchService where launch and launch_ros
import and the package is installed in an ament prefix (skipped with the reason otherwise: neither
is on PyPI).
"""
import json
import signal

import numpy as np
import pytest

from resilient_mas_ros.launch_specs import (follower_groups, id_ranges, parse_ids, ROLES,
                                            spec_argv, specs, with_design_file)
from ros_procs import Procs, ROOT

SC_FILE = str((ROOT / 'config' / 'paper_theorem4.yaml').resolve())


def _launch_missing():
    """Why the launch-file test cannot run here, or '' if it can."""
    try:
        import launch  # noqa: F401
        import launch_ros.actions  # noqa: F401
    except ImportError as exc:
        return f'launch / launch_ros do not import ({exc}); they come with a sourced ROS 2'
    try:
        from ament_index_python.packages import get_package_prefix
        prefix = get_package_prefix('resilient_mas_ros')
    except Exception as exc:   # noqa: BLE001
        return f'resilient_mas_ros is not in an ament prefix ({exc}): colcon build it first'
    from pathlib import Path
    if not (Path(prefix) / 'lib' / 'resilient_mas_ros' / 'leader').is_file():
        return f'no lib/resilient_mas_ros/leader under {prefix}: colcon build the package'
    return ''


def test_team_specs_follow_the_scenario():
    s = specs('team', {'scenario': 'paper_theorem4', 'mode': 'realtime', 'duration': '5',
                       'record': 'true', 'output': 'x.mcap'})
    assert [x['executable'] for x in s] == ['fault_injector', 'recorder', 'monitor'] + \
        ['follower'] * 4 + ['leader']
    followers = [x for x in s if x['executable'] == 'follower']
    assert [(f['namespace'], f['parameters']['agent_id']) for f in followers] == \
        [(f'/follower_{i}', i) for i in range(1, 5)]
    assert all(x['parameters']['scenario'] == SC_FILE for x in s)
    for x in s:
        if x['executable'] in ('leader', 'follower', 'monitor'):
            assert x['parameters']['mode'] == 'realtime'
            assert x['parameters']['duration'] == 5.0
            assert 'protocol' not in x['parameters'] and 'seed' not in x['parameters']
    leader = s[-1]['parameters']
    assert leader['clients'] == ['/monitor/ready', '/recorder/ready']
    assert leader['lockstep_clients'] == ['/monitor/progress']
    assert s[1]['parameters']['output'].endswith('/x.mcap')
    plain = specs('team', {'scenario': SC_FILE, 'protocol': 'standard', 'seed': '3'})
    assert 'recorder' not in [x['executable'] for x in plain]
    assert plain[-1]['parameters']['clients'] == ['/monitor/ready']
    assert plain[-1]['parameters']['protocol'] == 'standard'
    assert plain[-1]['parameters']['seed'] == 3


def test_team_specs_with_followers_sharing_processes():
    s = specs('team', {'scenario': 'paper_theorem4', 'followers_per_process': '3',
                       'telemetry_rate': '50', 'fault_key': 'k.key'})
    groups = [x for x in s if x['executable'] == 'followers']
    assert [g['arguments'] for g in groups] == [['--ids', '1-3'], ['--ids', '4']]
    assert all(g['namespace'] == '' and 'agent_id' not in g['parameters'] for g in groups)
    assert all(g['parameters']['fault_key'].endswith('/k.key') for g in groups)
    assert 'follower' not in [x['executable'] for x in s]
    assert {x['parameters']['telemetry_rate'] for x in s
            if x['executable'] in ('leader', 'followers', 'monitor')} == {50.0}
    argv = spec_argv(groups[0], python='py')
    assert argv[:5] == ['py', '-m', 'resilient_mas_ros.nodes.followers', '--ids', '1-3']
    assert argv[5] == '--ros-args'
    one = specs('team', {'followers_per_process': '1'})
    assert [x['executable'] for x in one].count('follower') == 4
    for bad in ('0', '-2', 'two', '1.5'):
        with pytest.raises(ValueError, match='followers_per_process must be'):
            specs('team', {'followers_per_process': bad})


def test_run_scenario_options_reach_the_nodes_that_use_them(tmp_path):
    """
    The composer's run options as ``run_scenario.sh`` gives them, each to its nodes only.

    A follower with an outage keeps a process of its own (and its plant-state file) while the
    others share theirs; the design goes to the followers and the recorder; strings stay
    strings on the command line (``planned_outages`` '2', a command line with ': ').
    """
    s = specs('team', {'scenario': 'paper_theorem4', 'mode': 'realtime', 'protocol': 'theorem4',
                       'followers_per_process': 2, 'alone': [2],
                       'plant_state_files': {2: tmp_path / 'p2.json'},
                       'design_file': tmp_path / 'd.json', 'record': True,
                       'output': tmp_path / 'r.mcap', 'summary_file': tmp_path / 's.json',
                       'command_journal': tmp_path / 'j.jsonl', 'strict': True,
                       'run_command': "run: it's 'quoted'", 'planned_outages': '2',
                       'sched_priority': 10, 'cpu_dma_latency': 0, 'rate': 50.0})
    by = {x['name']: x for x in s}
    assert list(by) == ['fault_injector', 'recorder', 'monitor', 'follower_2',
                        'followers_1,3', 'followers_4', 'leader']
    assert by['follower_2']['parameters']['plant_state_file'] == str(tmp_path / 'p2.json')
    design = str((tmp_path / 'd.json').resolve())
    for name, x in by.items():
        p = x['parameters']
        handed = name not in ('fault_injector', 'monitor', 'leader')
        assert (p.get('design_file') == design) == handed, name
        run_node = x['executable'] in ('follower', 'followers', 'monitor', 'leader')
        knobs = (p.get('sched_priority'), p.get('cpu_dma_latency'), p.get('realtime_rate'))
        assert knobs == ((10, 0, 50.0) if run_node else (None, None, None)), name
        assert p.get('strict', False) == (name != 'recorder'), name
    assert by['monitor']['parameters']['summary_file'] == str(tmp_path / 's.json')
    assert by['fault_injector']['parameters']['command_journal'] == str(tmp_path / 'j.jsonl')
    argv = spec_argv(by['recorder'], python='py')
    assert "planned_outages:='2'" in argv, argv
    assert "run_command:='run: it''s ''quoted'''" in argv, argv
    assert "clients:=['/monitor/ready', '/recorder/ready']" in spec_argv(by['leader'])


def test_with_design_file_designs_once_beside_the_recording(tmp_path):
    from resilient_mas_ros.core.design_files import load_design

    assert with_design_file({'design_file': 'mine.json'})['design_file'] == 'mine.json'
    args = with_design_file({'scenario': 'paper_theorem4', 'record': 'true',
                             'output': str(tmp_path / 'run.mcap')})
    assert args['design_file'] == str(tmp_path / 'run.design.json')
    assert load_design(args['design_file']).fingerprint


@pytest.mark.parametrize('ids, text', [([1], '1'), ([1, 2, 3, 5, 7, 8], '1-3,5,7-8'),
                                       ([4, 2, 3], '2-4'), (list(range(1, 101)), '1-100')])
def test_follower_id_ranges_round_trip(ids, text):
    assert id_ranges(ids) == text
    assert parse_ids(text) == sorted(ids)


def test_follower_groups_and_bad_ids():
    assert follower_groups(range(1, 11), 4) == ['1-4', '5-8', '9-10']
    assert follower_groups([1, 3, 4, 6], 2) == ['1,3', '4,6']
    assert follower_groups([], 3) == []
    with pytest.raises(ValueError, match='>= 1'):
        follower_groups([1], 0)
    for bad in ('', '1-', 'a', '3-1', '0', '1,1', '1-3,2'):
        with pytest.raises(ValueError):
            parse_ids(bad)


def test_role_specs_and_bad_arguments():
    for role in ROLES[1:]:
        s = specs(role, {'scenario': 'paper_theorem4', 'agent_id': '3'})
        assert [x['executable'] for x in s] == [role]
    assert specs('follower', {'agent_id': '3'})[0]['namespace'] == '/follower_3'
    lead = specs('leader', {'wait_for': 'monitor, recorder'})[0]['parameters']
    assert lead['clients'] == ['/monitor/ready', '/recorder/ready']
    assert lead['lockstep_clients'] == ['/monitor/progress']
    assert specs('leader', {})[0]['parameters']['clients'] == ['']
    with pytest.raises(ValueError):
        specs('leader', {'wait_for': 'monitr'})
    for args in ({'agent_id': '9'}, {'mode': 'fast'}):
        with pytest.raises(ValueError):
            specs('follower', args)
    with pytest.raises(ValueError):
        specs('team', {'record': 'maybe'})
    with pytest.raises(ValueError):
        specs('nobody', {})


def test_fault_channel_arguments(tmp_path):
    """
    ``fault_key`` and ``strict`` go to the nodes that use them.

    fault_key (absolute) goes to every node that signs or checks with the run's key: the
    injector, the leader, the followers, the monitor, the recorder (its announcement) and the
    live view (it signs its clients' commands); strict to every node with an intruder check
    (not the recorder, not the live view); run_id to the injector, the live view and the
    followers.
    """
    key = tmp_path / 'k.key'
    s = specs('team', {'record': 'true', 'output': str(tmp_path / 'r.mcap'),
                       'fault_key': str(key), 'strict': 'true', 'run_id': 'a1b2', 'live': 8765})
    for x in s:
        keyed = x['executable'] in ('fault_injector', 'leader', 'follower', 'monitor',
                                    'recorder', 'live_view')
        assert (x['parameters'].get('fault_key') == str(key.resolve())) == keyed, x
        assert x['parameters'].get('strict', False) == \
            (x['executable'] not in ('recorder', 'live_view')), x
        # the run's id to the nodes that take or sign commands and fault sets: bound to this run
        assert (x['parameters'].get('run_id') == 'a1b2') == \
            (x['executable'] in ('fault_injector', 'live_view', 'follower')), x
    assert all('fault_key' not in x['parameters'] and 'strict' not in x['parameters']
               and 'run_id' not in x['parameters']
               for x in specs('team', {'run_id': 'a1b2'}))   # no key: nothing to bind


@pytest.mark.ros
@pytest.mark.timeout(180)
def test_team_from_the_launch_specs_runs(ros_env, tmp_path):
    """
    The processes the team launch file starts, started without launch.

    The run finishes and every node exits 0 (the injector and the recorder on SIGINT, as launch
    stops them); the team's one design, made as the launch makes it (with_design_file: beside
    the recording), is what every follower loads and what the recording carries, so its report
    checks the H-infinity bound.
    """
    from resilient_mas_ros.recording.analysis import hinf_empirical, load_run

    procs = Procs(ros_env, tmp_path / 'logs')
    mcap = tmp_path / 'team.mcap'
    try:
        names = []
        args = with_design_file({'scenario': 'paper_theorem4', 'duration': '0.3',
                                 'followers_per_process': '2', 'telemetry_rate': '50',
                                 'record': 'true', 'output': str(mcap)})
        assert args['design_file'] == str(tmp_path / 'team.design.json')
        for x in specs('team', args):
            names.append(x['name'])
            procs.start(x['name'], spec_argv(x))
        assert 'followers_1-2' in names and 'followers_3-4' in names, names
        run = [n for n in names if n not in ('fault_injector', 'recorder')]
        codes = procs.wait(run, timeout=150)
        assert all(c == 0 for c in codes.values()), (codes, procs.log('leader')[-2000:])
        line = [ln for ln in procs.log('monitor').splitlines() if 'MONITOR_SUMMARY' in ln]
        assert line, procs.log('monitor')[-2000:]
        summary = json.loads(line[-1].split('MONITOR_SUMMARY ', 1)[1])
        # 0.3 s at 1 ms, telemetry every 20th step and the last: 16 scored samples
        assert summary['telemetry_rate'] == 50.0
        assert summary['steps_scored'] == summary['steps_expected'] == 16
        for name in ('fault_injector', 'recorder'):
            procs.signal(name, signal.SIGINT)
        assert procs.wait(['fault_injector', 'recorder'], timeout=20) == \
            {'fault_injector': 0, 'recorder': 0}
        assert 'computed (fingerprint ' not in procs.log('recorder'), procs.log('recorder')
        for n in names:
            if n.startswith('followers'):
                assert f"design {args['design_file']} (fingerprint" in procs.log(n), procs.log(n)
        fingerprints = {ln.rsplit('fingerprint ', 1)[1].split(')')[0]
                        for n in names if n.startswith('followers')
                        for ln in procs.log(n).splitlines() if 'fingerprint ' in ln}
        run = load_run(mcap)
        assert fingerprints == {run.design['fingerprint']}, (fingerprints, run.design.keys())
        check = hinf_empirical(run)
        assert 'unavailable' not in check and np.isfinite(check['ratio']), check
    finally:
        procs.stop_all()


@pytest.mark.ros
@pytest.mark.timeout(240)
@pytest.mark.skipif(bool(_launch_missing()), reason=_launch_missing() or 'runs')
def test_team_launch_file_runs(ros_env, tmp_path):
    """
    launch/team.launch.py through LaunchService.

    The run ends by itself, status 0, and the recording is complete (the recorder was stopped with
    SIGINT and finalized it).
    """
    from launch import LaunchService
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    from resilient_mas_ros.recording.mcap_io import RecordingReader

    out = tmp_path / 'run.mcap'
    ls = LaunchService()
    ls.include_launch_description(IncludeLaunchDescription(
        PythonLaunchDescriptionSource(str(ROOT / 'launch' / 'team.launch.py')),
        launch_arguments={'scenario': 'paper_theorem4', 'mode': 'lockstep',
                          'duration': '0.3', 'record': 'true', 'output': str(out)}.items()))
    assert ls.run() == 0
    summary = RecordingReader(out).summary()
    assert summary.complete and summary.topics['/follower_1/measured_state'].count == 301


def test_enclaves_are_named_as_the_per_agent_scripts_name_them():
    """Under SROS2 each composed process gets the enclave scripts/_agent.sh would give it."""
    from resilient_mas_ros.launch_specs import enclave_args

    team = {x['name']: x for x in specs('team', {'followers_per_process': '2', 'alone': [3]})}
    secure = {'ROS_SECURITY_ENABLE': 'true'}
    assert enclave_args(team['follower_3'], secure) == ['--enclave', '/resilient_mas/follower_3']
    assert enclave_args(team['followers_1-2'], secure) == ['--enclave', '/resilient_mas/followers']
    assert enclave_args(team['leader'], secure) == ['--enclave', '/resilient_mas/leader']
    assert enclave_args(team['leader'], {}) == []
    assert enclave_args(team['leader'], dict(secure, ROS_SECURITY_ENCLAVE_OVERRIDE='/x')) == []
