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

"""Fault injector: the real node process, driven from a private rclpy Context, and its CLI."""
import json
import os
import signal
import subprocess
import sys
import time

from forked import cli
from paths import ROOT
import pytest
from resilient_mas_ros.cli import build_parser
from resilient_mas_ros.cli.inject import ros2_pub_line, with_id
from test_fault_commands import MALFORMED
import yaml

SCENARIO = 'config/paper_theorem4.yaml'
N = 4
START_NS = 1_700_000_000 * 10**9
DT_NS = 10**6
DISCOVERY_TIMEOUT = 20.0
# the injector's start (interpreter, imports, scenario, node) and discovery: 3-5 s on a quiet
# machine; beside the soak's burners and another test run it once took more than 20 s
INJECTOR_UP_TIMEOUT = 60.0
REPLY_TIMEOUT = 10.0

# At scenario time 0 an onset of 1 s is in the future: keep those for the clock phase.
REMOTE_MALFORMED = [(t, r) for t, r in MALFORMED if 'in the past' not in r]


# -- CLI without ROS ---------------------------------------------------------------------------

def _inject_args(*argv):
    return build_parser().parse_args(['inject', *argv])


def test_cli_builds_set_json():
    args = _inject_args('set', '--agent', '2', '--channel', 'sensor', '--profile', 'sinusoid',
                        '--components', 'y1,2', 'y2_dot', '--onset', '12', '--duration', '3',
                        '--param', 'amplitude=[0.1, 0.2, 0.3]', '--param', 'relative=true',
                        '--param', 'frequency=2')
    cmd = json.loads(args.build(args))
    assert cmd == {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'sinusoid',
                   'components': ['y1', 2, 'y2_dot'], 'onset': 12.0, 'duration': 3.0,
                   'amplitude': [0.1, 0.2, 0.3], 'relative': True, 'frequency': 2}
    args = _inject_args('set', '--agent', '1', '--channel', 'actuator', '--profile', 'bias',
                        '--value', '0.5', '--components', 'all')
    assert json.loads(args.build(args))['components'] == 'all'
    args = _inject_args('clear')
    assert json.loads(args.build(args)) == {'command': 'clear', 'agent': 'all', 'channel': 'all'}
    args = _inject_args('clear', '--agent', '3', '--channel', 'sensor')
    assert json.loads(args.build(args)) == {'command': 'clear', 'agent': 3, 'channel': 'sensor'}


def test_cli_in_gives_the_onset_from_the_injectors_now(capsys):
    args = _inject_args('set', '--agent', '1', '--channel', 'sensor', '--profile', 'ramp',
                        '--param', 'slope=0.2', '--in', '5')
    assert json.loads(args.build(args))['onset_in'] == 5.0
    with pytest.raises(SystemExit):   # one or the other
        _inject_args('set', '--agent', '1', '--channel', 'sensor', '--profile', 'ramp',
                     '--onset', '3', '--in', '5')
    assert 'not allowed with argument' in capsys.readouterr().err


def test_cli_run_dir_takes_the_runs_domain_and_key(tmp_path, monkeypatch):
    from resilient_mas_ros.cli.inject import use_run_dir
    from resilient_mas_ros.run_dir import write_run_file
    monkeypatch.setenv('ROS_DOMAIN_ID', '3')   # both restored afterwards
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    write_run_file(tmp_path, 117, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
                   str(tmp_path / 'fault.key'))
    args = _inject_args('list', '--run-dir', str(tmp_path))
    assert use_run_dir(args) is None
    assert os.environ['ROS_DOMAIN_ID'] == '117' and args.fault_key == str(tmp_path / 'fault.key')
    args = _inject_args('list', '--run-dir', str(tmp_path), '--fault-key', 'mine.key')
    assert use_run_dir(args) is None and args.fault_key == 'mine.key'   # --fault-key wins
    assert 'does not exist' in use_run_dir(_inject_args('list', '--run-dir', str(tmp_path / 'x')))


def test_cli_print_only_line_round_trips(capsys):
    args = _inject_args('set', '--agent', '2', '--channel', 'sensor', '--profile', 'bias',
                        '--value', '0.5', '--components', 'y1', '--param', "note=it's $HOME `x`",
                        '--print-only')
    assert args.func(args) == 0
    text, line = capsys.readouterr().out.strip().split('\n')
    assert line.startswith('ros2 topic pub --once -w 1 --keep-alive 2 /fault_injector/command '
                           'std_msgs/msg/String ')
    # What bash hands to ros2: run the line with printf in place of ros2.
    out = subprocess.run(['bash', '-c', "printf '%s\\0' " + line[len('ros2 '):]],
                         capture_output=True, text=True, check=True).stdout
    words = out.split('\0')[:-1]
    assert words[:8] == ['topic', 'pub', '--once', '-w', '1', '--keep-alive', '2',
                         '/fault_injector/command'], words
    assert words[8] == 'std_msgs/msg/String'
    assert yaml.safe_load(words[9]) == {'data': text}
    assert json.loads(text)['note'] == "it's $HOME `x`"
    assert ros2_pub_line('{}').endswith('"{data: \'{}\'}"')


def test_the_command_reader_gets_its_own_history_profile(tmp_path):
    """
    The team's Fast DDS profile in the injector: taken when none is set, or one holding it.

    Another profile file is left as it is, with a note (the middleware then keeps the big
    refused commands' buffers); so are RMW_FASTRTPS_USE_QOS_FROM_XML set otherwise and
    RMW_FASTRTPS_PUBLICATION_MODE (the profile would override it).
    """
    from resilient_mas_ros.nodes.fault_injector import command_reader_profile

    env = {}
    assert command_reader_profile(env) is None
    assert env == {'FASTDDS_DEFAULT_PROFILES_FILE': str(ROOT / 'config' / 'fastdds_team.xml'),
                   'RMW_FASTRTPS_USE_QOS_FROM_XML': '1'}
    network = str(ROOT / 'config' / 'fastdds_network.xml')
    env = {'FASTDDS_DEFAULT_PROFILES_FILE': network}
    assert command_reader_profile(env) is None
    assert env == {'FASTDDS_DEFAULT_PROFILES_FILE': network, 'RMW_FASTRTPS_USE_QOS_FROM_XML': '1'}
    for set_by_user in ({'RMW_FASTRTPS_USE_QOS_FROM_XML': '0'},
                        {'RMW_FASTRTPS_PUBLICATION_MODE': 'ASYNCHRONOUS'}):
        env = dict(set_by_user)
        note = command_reader_profile(env)
        assert note and next(iter(set_by_user)) in note and 'memory' in note, note
        assert env == set_by_user          # left as the user set it, nothing added
    other = tmp_path / 'mine.xml'
    other.write_text('<dds xmlns="http://www.eprosima.com"><profiles/></dds>')
    env = {'FASTDDS_DEFAULT_PROFILES_FILE': str(other)}
    note = command_reader_profile(env)
    assert note and str(other) in note and 'memory' in note
    assert env == {'FASTDDS_DEFAULT_PROFILES_FILE': str(other)}
    env = {'FASTDDS_DEFAULT_PROFILES_FILE': str(tmp_path / 'gone.xml')}
    assert 'gone.xml' in command_reader_profile(env)


def test_cli_with_id():
    assert with_id('{"command": "clear"}', 'k') == ('{"id": "k", "command": "clear"}', 'k')
    assert with_id(' {} ', 'k') == ('{"id": "k"} ', 'k')
    assert with_id('{"id": "mine", "command": "clear"}', 'k')[1] == 'mine'
    assert with_id('[1]', 'k') == ('[1]', None)
    assert with_id('garbage', 'k') == ('garbage', None)
    text, _ = with_id('{"command": "set", "value": NaN}', 'k')
    assert 'NaN' in text       # mistakes reach the injector unchanged


# -- real processes ------------------------------------------------------------------------------

def _env(ros_env):
    env = dict(ros_env)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in
                                                       env.get('PYTHONPATH', '').split(os.pathsep)
                                                       if p])
    return env


@pytest.fixture
def injector(ros_env, tmp_path):
    """Return the real fault injector process on the test's private domain."""
    log_path = tmp_path / 'fault_injector.log'
    with open(log_path, 'w') as log:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'resilient_mas_ros.nodes.fault_injector', '--ros-args',
             '-p', f'scenario:={SCENARIO}'],
            cwd=ROOT, env=_env(ros_env), stdout=log, stderr=subprocess.STDOUT)
    proc.log_path = log_path
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _sha(text):
    import hashlib
    return hashlib.sha256(text.encode()).hexdigest()


def _log(proc):
    return proc.log_path.read_text()


class Client:
    """rclpy on its own Context: fault-set and event subscribers, command publisher."""

    def __init__(self, proc):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.proc = proc
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('test_fault_injector_client', context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.fault_sets = {a: [] for a in range(1, N + 1)}
        self.events = []

    def close(self):
        self.node.destroy_node()
        self.ctx.try_shutdown()

    def spin_until(self, pred, timeout, what):
        deadline = time.monotonic() + timeout
        while not pred():
            assert self.proc is None or self.proc.poll() is None, \
                f'fault injector died while waiting for {what}:\n{_log(self.proc)}'
            assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
            self.executor.spin_once(timeout_sec=0.05)

    def subscribe_faults(self, agents=range(1, N + 1)):
        from std_msgs.msg import String

        from resilient_mas_ros import topics
        from resilient_mas_ros.nodes import qos

        for a in agents:
            self.node.create_subscription(
                String, topics.follower_topic(a, topics.FAULTS),
                lambda msg, a=a: self.fault_sets[a].append(json.loads(msg.data)),
                qos.LATCHED_QOS)

    def subscribe_events(self):
        from std_msgs.msg import String

        from resilient_mas_ros import topics
        from resilient_mas_ros.nodes import qos

        self.node.create_subscription(String, topics.INJECTOR_EVENTS,
                                      lambda msg: self.events.append(json.loads(msg.data)),
                                      qos.EVENTS_QOS)

    def wait_for_injector(self):
        from resilient_mas_ros import topics

        self.spin_until(lambda: self.node.count_subscribers(topics.INJECTOR_COMMAND) > 0,
                        INJECTOR_UP_TIMEOUT, f'the injector subscription on '
                        f'{topics.INJECTOR_COMMAND}')

    def command_publisher(self):
        from std_msgs.msg import String

        from resilient_mas_ros import topics
        from resilient_mas_ros.nodes import qos

        self.cmd_pub = self.node.create_publisher(String, topics.INJECTOR_COMMAND,
                                                  qos.COMMAND_QOS)
        self.spin_until(lambda: self.cmd_pub.get_subscription_count() > 0, DISCOVERY_TIMEOUT,
                        'the injector to match our command publisher')
        self.spin_until(lambda: self.node.count_publishers(topics.INJECTOR_EVENTS) > 0,
                        DISCOVERY_TIMEOUT, f'the injector publisher on {topics.INJECTOR_EVENTS}')

    def send(self, text):
        from std_msgs.msg import String

        self.cmd_pub.publish(String(data=text))

    def event_for(self, cid):
        return next((e for e in self.events if e.get('id') == cid), None)

    def request(self, cmd, cid):
        """Send a command dict with id ``cid`` and return its event."""
        self.send(json.dumps(dict(cmd, id=cid)))
        self.spin_until(lambda: self.event_for(cid) is not None, REPLY_TIMEOUT,
                        f'the event answering command {cid!r}')
        return self.event_for(cid)

    def latest(self, agent):
        return self.fault_sets[agent][-1] if self.fault_sets[agent] else None

    def wait_seq(self, agent, seq):
        self.spin_until(lambda: self.latest(agent) is not None
                        and self.latest(agent)['seq'] >= seq, REPLY_TIMEOUT,
                        f'fault set seq {seq} of follower {agent}')
        fs = self.latest(agent)
        assert fs['seq'] == seq, f'follower {agent}: expected seq {seq}, got {fs}'
        return fs


@pytest.fixture
def client(injector):
    c = Client(injector)
    try:
        yield c
    finally:
        c.close()


def _profiles(fs, channel):
    return [(f['profile'], f['components']) for f in fs['faults'][channel]]


@pytest.mark.ros
@pytest.mark.timeout(150)
def test_injector_end_to_end(injector, client):
    # 1. Scheduled fault sets, latched: subscribe only after the injector published them (it
    #    creates its command subscription after publishing).
    client.wait_for_injector()
    client.subscribe_faults()
    client.subscribe_events()
    for a in range(1, N + 1):
        fs = client.wait_seq(a, 0)
        assert fs['agent'] == a
        assert fs['faults']['sensor'] == [{'profile': 'ramp', 'components': [0], 'onset': 0.0,
                                           'duration': None, 'slope': 0.2, 'offset': 0.0}]
        assert _profiles(fs, 'actuator') == [('sinusoid', [0])]
        assert fs['faults']['actuator'][0]['amplitude'] == 0.1

    # 2. A burst of malformed commands: each answered by a rejection with its reason.
    client.command_publisher()
    for text, _ in REMOTE_MALFORMED:
        client.send(text)
    rejected = {}

    def all_rejected():
        for e in client.events:
            if e.get('event') == 'rejected':
                rejected[e['sha256']] = e
        return all(_sha(t) in rejected for t, _ in REMOTE_MALFORMED)

    client.spin_until(all_rejected, 30.0, 'a rejection event for every malformed command '
                      f'({len(REMOTE_MALFORMED)} sent)')
    for text, reason in REMOTE_MALFORMED:
        ev = rejected[_sha(text)]
        assert reason in ev['reason'], (text[:80], ev['reason'])
        assert ev['t'] == 0.0
        assert ev['command'] == text[:1000]       # echoed, truncated
        assert ev['size'] == len(text.encode())
    assert not any(e.get('event') == 'accepted' for e in client.events)
    assert injector.poll() is None, f'injector died:\n{_log(injector)}'
    assert all(client.latest(a)['seq'] == 0 for a in range(1, N + 1)), \
        'a rejected command changed a fault set'

    # 3. Still alive: a valid set is accepted and reaches follower 2 (y2 bias added to the
    #    y1 ramp), then clear removes follower 2's sensor faults only.
    ev = client.request({'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'bias',
                         'value': 0.5, 'components': ['y2']}, 'set-1')
    assert ev['event'] == 'accepted', ev
    assert ev['command']['components'] == [2] and ev['command']['onset'] == 0.0
    fs = client.wait_seq(2, 1)
    assert _profiles(fs, 'sensor') == [('ramp', [0]), ('bias', [2])]
    assert fs['faults']['sensor'][1]['value'] == 0.5
    ev = client.request({'command': 'clear', 'agent': 2, 'channel': 'sensor'}, 'clear-1')
    assert ev['event'] == 'accepted', ev
    fs = client.wait_seq(2, 2)
    assert fs['faults']['sensor'] == [] and _profiles(fs, 'actuator') == [('sinusoid', [0])]
    assert client.latest(1)['seq'] == 0 and client.latest(3)['seq'] == 0

    # 4. Scenario time from the start signal and the leader's stamps. The start is judged as
    # every node judges it: written by the leader's node (here a node named so), a whole start.
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos
    from resilient_mas_ros.nodes.messages import joint_state

    lead = rclpy.create_node('leader', context=client.ctx)
    start_pub = lead.create_publisher(String, topics.START, qos.LATCHED_QOS)
    leader_pub = lead.create_publisher(JointState, topics.LEADER_STATE, qos.STATE_QOS)
    start = {'dt_ns': DT_NS, 'steps': 30000, 'mode': 'lockstep', 'protocol': 'theorem4',
             'num_followers': 4}
    start_pub.publish(String(data=json.dumps(dict(start, start_ns=START_NS))))
    client.spin_until(lambda: leader_pub.get_subscription_count() > 0, DISCOVERY_TIMEOUT,
                      f'the injector subscription on {topics.LEADER_STATE}')
    names = ['y1', 'y1_dot', 'y2', 'y2_dot']
    # The start signal and the leader sample travel on other topics than the commands:
    # probe with a harmless clear until the injector reports t = 5 s.
    for k in range(20):
        leader_pub.publish(joint_state(names, [0.0] * 4, START_NS + 5000 * DT_NS))
        ev = client.request({'command': 'clear', 'agent': 4, 'channel': 'sensor'}, f'probe-{k}')
        if ev['t'] == pytest.approx(5.0):
            break
        time.sleep(0.1)
    assert ev['t'] == pytest.approx(5.0), f'scenario time never reached 5 s: {ev}'
    # a stranger's start (2 s later: t would read 3 s) is dropped: the clock stays the leader's
    stranger = client.node.create_publisher(String, topics.START, qos.LATCHED_QOS)
    stranger.publish(String(data=json.dumps(dict(start, start_ns=START_NS + 2 * 10**9))))
    client.spin_until(lambda: 'written by /test_fault_injector_client, not by the leader'
                      in _log(injector), DISCOVERY_TIMEOUT, "the injector to drop the stranger's "
                      'start')
    ev = client.request({'command': 'clear', 'agent': 4, 'channel': 'sensor'}, 'probe-stranger')
    assert ev['t'] == pytest.approx(5.0), ev
    ev = client.request({'command': 'set', 'agent': 1, 'channel': 'actuator',
                         'profile': 'step', 'value': 1.0, 'onset': 1.0}, 'past')
    assert ev['event'] == 'rejected' and 'in the past' in ev['reason'], ev
    ev = client.request({'command': 'set', 'agent': 1, 'channel': 'actuator',
                         'profile': 'step', 'value': 1.0}, 'now')
    assert ev['event'] == 'accepted' and ev['command']['onset'] == pytest.approx(5.0), ev
    assert ev['t'] == pytest.approx(5.0)
    fs = client.wait_seq(1, 1)
    assert _profiles(fs, 'actuator') == [('step', [0])]      # same components: replaced

    assert injector.poll() is None, f'injector died:\n{_log(injector)}'
    log = _log(injector)
    assert 'rejected at t = 0.000 s' in log and 'accepted at t = 5.000 s' in log


def _cli(ros_env, *argv, timeout=30):
    return cli('inject', *argv, env=_env(ros_env), timeout=timeout)


@pytest.mark.ros
@pytest.mark.timeout(150)
def test_inject_cli_against_injector(ros_env, injector, client):
    client.wait_for_injector()
    client.subscribe_faults([3])
    client.wait_seq(3, 0)
    res = _cli(ros_env, 'set', '--agent', '3', '--channel', 'actuator', '--profile', 'bias',
               '--value', '0.2', '--duration', '4', '--timeout', str(DISCOVERY_TIMEOUT))
    assert res.returncode == 0, f'inject set failed ({res.returncode}):\n{res.stdout}{res.stderr}'
    ev = json.loads(res.stdout.strip().splitlines()[-1])
    assert ev['event'] == 'accepted' and 'accepted' in res.stderr
    fs = client.wait_seq(3, 1)
    assert ('bias', [0]) in _profiles(fs, 'actuator')
    assert fs['faults']['actuator'][-1]['duration'] == 4.0

    res = _cli(ros_env, 'set', '--agent', '7', '--channel', 'sensor', '--profile', 'bias',
               '--value', '1', '--timeout', str(DISCOVERY_TIMEOUT))
    assert res.returncode == 1, f'expected rejection:\n{res.stdout}{res.stderr}'
    assert 'agent 7 out of range' in res.stdout

    res = _cli(ros_env, 'raw', '{"command": "clear"', '--timeout', str(DISCOVERY_TIMEOUT))
    assert res.returncode == 1 and 'not valid JSON' in res.stdout, res.stdout + res.stderr
    assert injector.poll() is None, f'injector died:\n{_log(injector)}'


@pytest.mark.ros
@pytest.mark.timeout(120)   # well above the CLI run's own bound: a failure is reported, not cut
def test_inject_cli_without_injector(ros_env):
    res = _cli(ros_env, 'clear', '--timeout', '1', timeout=60)
    assert res.returncode == 2, res.stdout + res.stderr
    assert 'no fault injector found' in res.stderr


@pytest.mark.ros
@pytest.mark.timeout(120)   # well above the run's own bound: a failure is reported, not cut
@pytest.mark.parametrize('params,message', [
    ([], 'parameter is required'),
    (['-p', 'scenario:=does/not/exist.yaml'], 'cannot read scenario file'),
    (['-p', 'scenario:=3'], 'must be a string path'),
])
def test_injector_bad_scenario_parameter(ros_env, params, message):
    res = subprocess.run([sys.executable, '-m', 'resilient_mas_ros.nodes.fault_injector',
                          '--ros-args', *params], cwd=ROOT, env=_env(ros_env),
                         capture_output=True, text=True, timeout=60)   # start-up under load
    assert res.returncode == 2, res.stdout + res.stderr
    assert message in res.stderr and 'Traceback' not in res.stderr
