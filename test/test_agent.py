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

"""The per-agent scripts' front end: the table's options become the node's --ros-args."""
import pytest
from resilient_mas_ros.cli.agent import build_parser, help_text, node_argv
from resilient_mas_ros.run_options import RUN_OPTIONS

from ros_procs import ROOT

SC = str(ROOT / 'config' / 'paper_theorem4.yaml')
SCRIPT = str(ROOT / 'scripts' / 'follower.sh')


def _argv(argv, env=None, ns='/follower_2', scenario=SC):
    env = {} if env is None else env
    return node_argv(SCRIPT, 'resilient_mas_ros.nodes.follower', ns, scenario, ['--x'], argv, env)


def test_every_run_option_is_a_flag_of_the_agent_scripts():
    flags = {s for a in build_parser()._actions for s in a.option_strings}
    assert {o.flag for o in RUN_OPTIONS} <= flags


def test_given_options_become_typed_node_parameters():
    out = _argv(['--rate', '250', '--seed', '3', '--mode', 'realtime', '--dt', '1e-3',
                 '--strict', '-p', 'agent_id:=2', '--', '--log-level', 'debug'])
    assert out[:2] == ['resilient_mas_ros.nodes.follower', '--x']
    ros = out[2:]
    assert ros[:3] == ['--ros-args', '-r', '__ns:=/follower_2']
    params = [ros[i + 1] for i, x in enumerate(ros) if x == '-p']
    assert params == [f'scenario:={SC}', 'mode:=realtime', 'seed:=3', 'realtime_rate:=250.0',
                      'dt:=0.001', 'strict:=true', 'agent_id:=2']
    assert ros[-2:] == ['--log-level', 'debug']


def test_nothing_given_is_nothing_passed_and_the_host_part_sets_the_environment(tmp_path):
    env = {}
    ros = _argv(['--domain', '17', '--network', '--keystore', str(tmp_path)], env)[2:]
    assert [x for x in ros if x.startswith(('mode', 'seed', 'realtime_rate'))] == []
    assert env['ROS_DOMAIN_ID'] == '17' and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert env['FASTDDS_DEFAULT_PROFILES_FILE'].endswith('config/fastdds_network.xml')
    assert env['ROS_SECURITY_ENABLE'] == 'true' and env['ROS_SECURITY_STRATEGY'] == 'Enforce'
    assert ros[ros.index('--enclave') + 1] == '/resilient_mas/follower_2'


def test_network_replaces_an_inherited_team_profile_but_not_a_users():
    from resilient_mas_ros.fastdds_profile import ENV, team_profile
    network = str(ROOT / 'config' / 'fastdds_network.xml')
    for inherited, want in ((team_profile(), network), ('/my/own.xml', '/my/own.xml')):
        env = {ENV: inherited}
        _argv(['--network'], env)
        assert env[ENV] == want, (inherited, env)


def test_a_run_directory_gives_the_domain_key_and_the_run_id_to_the_command_takers(tmp_path):
    """``--run-dir DIR``: the run's domain, range and key; its id for injector, followers, view."""
    from resilient_mas_ros.core.fault_auth import generate_key_file
    from resilient_mas_ros.run_dir import write_run_file
    key = tmp_path / 'fault.key'
    generate_key_file(key)
    write_run_file(tmp_path, 42, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}, str(key),
                   'a1b2c3d4')
    for module, bound in (('live_view', True), ('fault_injector', True), ('follower', True),
                          ('leader', False)):
        env = {}
        ros = node_argv(SCRIPT, f'resilient_mas_ros.nodes.{module}', '', SC, [],
                        ['--run-dir', str(tmp_path)], env)
        params = [ros[i + 1] for i, x in enumerate(ros) if x == '-p']
        assert env['ROS_DOMAIN_ID'] == '42' and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
        assert f'fault_key:={key}' in params
        assert ('run_id:=a1b2c3d4' in params) == bound, (module, params)
    env = {}
    node_argv(SCRIPT, 'resilient_mas_ros.nodes.live_view', '', SC, [],
              ['--run-dir', str(tmp_path), '--domain', '7'], env)
    assert env['ROS_DOMAIN_ID'] == '7'   # --domain still wins


@pytest.mark.parametrize('argv,message', [
    (['--rate', 'nan'], "follower.sh: --rate must be a positive number, got 'nan'"),
    (['--telemetry-rate', '-1'], "follower.sh: --telemetry-rate must be a number >= 0, got '-1'"),
    (['--sched-priority', '100'], 'follower.sh: --sched-priority must be 0 (the normal '
     "scheduler) or 1-99, got '100'"),
    (['--protocol', 'theorem9'], 'follower.sh: --protocol invalid choice'),
    (['--design-file', '/nonexistent.json'], 'follower.sh: --design-file /nonexistent.json '
     'not found'),
])
def test_a_bad_value_is_one_line_and_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as e:
        _argv(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and len(err.strip().splitlines()) == 1, err


def test_a_missing_scenario_file_is_named(capsys):
    with pytest.raises(SystemExit):
        _argv([], scenario='nope.yaml')
    assert 'scenario file nope.yaml not found' in capsys.readouterr().err


def test_help_is_the_scripts_comment_then_the_table():
    text = help_text(SCRIPT)
    assert text.startswith('Start follower ID') and 'Common options:' in text
    words = ' '.join(text.split())
    for o in RUN_OPTIONS:
        assert o.flag in text and o.text in words, o
