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
The fault channel against real processes: delivery, bursts, signatures, forgeries, intruders.

Each test starts the real fault injector (and, where the check needs them, the recorder or
followers) on its own ROS domain and talks to it from a private rclpy Context.
"""
import hashlib
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_peer import diag_level as _lvl, Peer
from ros_procs import node_cmd, ROOT, start_team, wait_until

pytestmark = [pytest.mark.ros]

SCENARIO = str(ROOT / 'config/paper_theorem4.yaml')
DISCOVERY = 20.0


def _sha(text):
    return hashlib.sha256(text.encode()).hexdigest()


@pytest.fixture
def peer(ros_env):
    p = Peer()
    yield p
    p.close()


def _injector(procs, key=None, **params):
    p = {'scenario': SCENARIO}
    if key:
        p['fault_key'] = str(key)
    p.update(params)
    procs.start('fault_injector', node_cmd('fault_injector', p))


def _key(tmp_path, name='fault.key'):
    from resilient_mas_ros.core.fault_auth import generate_key_file
    path = tmp_path / name
    generate_key_file(path)
    return path


# -- delivery ------------------------------------------------------------------------------------

@pytest.mark.timeout(240)
def test_twenty_one_shot_publishers_all_answered_beside_the_recorder(procs, peer, tmp_path):
    """
    20 commands, each from a fresh participant, all answered.

    20 commands, each from a fresh participant that publishes as soon as one subscriber matched
    (what ros2 topic pub --once does), with the recorder running: 20 answered. The recorder records
    the events and does not subscribe to the command topic.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from std_msgs.msg import String

    from resilient_mas_ros import topics

    _injector(procs)
    mcap = tmp_path / 'run.mcap'
    procs.start('recorder', node_cmd('recorder', {'output': str(mcap), 'poll_interval': 0.2}))
    peer.listen_events()
    peer.command_publisher()
    # the recorder is up and recording the events
    peer.spin_until(lambda: peer.node.count_subscribers(topics.INJECTOR_EVENTS) >= 2, DISCOVERY,
                    'the recorder to subscribe to the events', procs, ['recorder'])
    n = 20
    for i in range(n):
        ctx = Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node(f'one_shot_{i}', context=ctx)
        pub = node.create_publisher(String, topics.INJECTOR_COMMAND, 10)   # ros2 pub's QoS
        deadline = time.monotonic() + DISCOVERY
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, f'publisher {i} never matched the injector'
            time.sleep(0.002)
        assert pub.get_subscription_count() == 1, 'a second subscriber on the command topic'
        pub.publish(String(data=json.dumps({'command': 'clear', 'agent': 1, 'id': f'once-{i}'})))
        # the participant stays until its command is answered (the answer is what is tested; a
        # writer's acknowledgement can wait for a heartbeat period or two under load)
        peer.spin_until(lambda: peer.event(cid=f'once-{i}'), 30,
                        f'the answer to one-shot command {i}', procs, ['fault_injector'])
        assert pub.wait_for_all_acked(Duration(seconds=30)), f'command {i} never acknowledged'
        node.destroy_node()
        ctx.try_shutdown()
    assert all(peer.event(cid=f'once-{i}')['event'] == 'accepted' for i in range(n))
    assert peer.node.count_subscribers(topics.INJECTOR_COMMAND) == 1
    procs.signal('recorder')
    assert procs.wait(['recorder'], 30)['recorder'] == 0
    from resilient_mas_ros.recording.mcap_io import RecordingReader
    from resilient_mas_ros.recording.cdr import cdr_string

    reader = RecordingReader(mcap)
    recorded = reader.summary().topics
    assert topics.INJECTOR_COMMAND not in recorded
    ids = {json.loads(cdr_string(m.data)).get('id')
           for m in reader.messages({topics.INJECTOR_EVENTS})}
    assert {f'once-{i}' for i in range(n)} <= ids, 'the recording misses answered commands'


@pytest.mark.timeout(240)
@pytest.mark.parametrize('writer', ['keep_all', 'keep_last_10'])
def test_burst_of_1000_every_command_answered_or_counted(procs, peer, writer):
    """
    1,000 commands back to back.

    Every one answered, or counted in an overloaded event (a writer keeping only 10, like ros2
    topic pub, can lose its own oldest in a burst: the injector hears of it from the middleware and
    says how many).
    """
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    _injector(procs)
    peer.listen_events()
    qos = None if writer == 'keep_all' else QoSProfile(depth=10,
                                                       reliability=ReliabilityPolicy.RELIABLE)
    pub = peer.command_publisher(qos)
    if writer != 'keep_all':
        # A volatile reader never hears of what a writer published before the reader matched
        # it, and a writer that keeps 10 has overwritten those by then: such a writer must
        # first see an answer (then both sides are matched). A keep-all writer needs not: it
        # keeps every command until the injector acknowledged it.
        peer.request(pub, json.dumps({'command': 'list', 'id': 'probe'}), 'probe')
    n = 1000
    for i in range(n):
        pub.publish(String(data=json.dumps({'command': 'clear', 'agent': 1 + i % 4,
                                            'id': f'burst-{i}'})))

    def accounted():
        answered = {e['id'] for e in peer.events if e.get('id', '').startswith('burst-')
                    and e['event'] == 'accepted'}
        dropped = sum(e['dropped'] for e in peer.events if e['event'] == 'overloaded')
        return len(answered), dropped

    peer.spin_until(lambda: sum(accounted()) >= n, 120,
                    f'{n} commands answered or counted as dropped (so far {accounted()})',
                    procs, ['fault_injector'])
    answered, dropped = accounted()
    print(f'{writer}: {answered} answered, {dropped} counted as dropped')
    assert answered + dropped == n
    assert peer.events_lost[0] == 0, 'events were lost on the way to this listener'
    if writer == 'keep_all':
        assert dropped == 0 and answered == n


# -- signatures ----------------------------------------------------------------------------------

def _signed(cmd, key, **kw):
    from resilient_mas_ros.core.fault_auth import sign
    return json.dumps(sign(cmd, key, **kw))


@pytest.mark.timeout(180)
def test_signed_commands_live(procs, peer, tmp_path, ros_env):
    from resilient_mas_ros.core.fault_auth import load_key, sign

    keyfile = _key(tmp_path)
    key = load_key(keyfile)
    _injector(procs, keyfile)
    peer.listen_events()
    pub = peer.command_publisher()
    base = {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'bias', 'value': 0.5}
    ev = peer.request(pub, _signed(dict(base, id='good'), key), 'good')
    assert ev['event'] == 'accepted', ev
    replay = _signed(dict(base, id='replay'), key)
    assert peer.request(pub, replay, 'replay')['event'] == 'accepted'
    peer.events.clear()
    altered = sign(dict(base, id='altered'), key)
    altered['value'] = 50.0
    cases = {
        'unsigned': (json.dumps(dict(base, id='unsigned')), 'unsigned'),
        'wrongkey': (_signed(dict(base, id='wrongkey'), b'not the key, but long enough'),
                     'bad signature'),
        'altered': (json.dumps(altered), 'bad signature'),
        'stale': (_signed(dict(base, id='stale'), key, ts=time.time() - 600), 'stale timestamp'),
        'replay': (replay, 'replayed nonce'),
    }
    for cid, (text, reason) in cases.items():
        ev = peer.request(pub, text, cid)
        assert ev['event'] == 'rejected' and reason in ev['reason'], (cid, ev)
        assert 'command' not in ev, f'a refused command was echoed: {ev}'
        assert ev['sha256'] == _sha(text)
    log = procs.log('fault_injector')
    assert 'the fault channel is open' not in log
    # the CLI signs with --fault-key; without it the injector refuses
    cli = [sys.executable, '-m', 'resilient_mas_ros.cli', 'inject']
    env = dict(ros_env, PYTHONPATH=str(ROOT))
    res = subprocess.run(cli + ['set', '--agent', '3', '--channel', 'actuator', '--profile',
                                'bias', '--value', '0.2', '--onset', '50', '--fault-key',
                                str(keyfile), '--timeout', str(DISCOVERY)],
                         env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    res = subprocess.run(cli + ['clear', '--timeout', str(DISCOVERY)], env=env,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 1 and 'unsigned' in res.stdout, res.stdout + res.stderr
    # inject list: the schedule, signed too
    res = subprocess.run(cli + ['list', '--fault-key', str(keyfile), '--timeout',
                                str(DISCOVERY)], env=env, capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'follower 3' in res.stdout and 'scheduled  actuator bias' in res.stdout, res.stdout
    assert 'in force   sensor   bias' in res.stdout, res.stdout      # follower 2's, from now
    res = subprocess.run(cli + ['list', '--json', '--fault-key', str(keyfile), '--timeout',
                                str(DISCOVERY)], env=env, capture_output=True, text=True,
                         timeout=60)
    sched = json.loads(res.stdout.strip().splitlines()[-1])['schedule']
    assert sched['3']['scheduled']['actuator'][0]['onset'] == 50.0
    assert [f['profile'] for f in sched['1']['in_force']['sensor']] == ['ramp']
    assert procs.alive('fault_injector')


def _parameter_client_seen_by_the_injector(peer, start_injector):
    """
    Return a parameter client of /fault_injector that the injector has surely matched.

    rmw_fastrtps's service drops a response when its writer has not matched the client's
    response reader within 100 ms of the request (``client will not receive response``), and
    a client's services being ready says only that the *client* matched the server. So the
    client's endpoints exist before the injector starts, and a reader of a latched fault set is
    created after them: once the injector's latched set arrives, its participant has matched
    that reader, hence (subscriptions are announced in order) the client's response readers.
    """
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from resilient_mas_ros import topics

    client = AsyncParameterClient(peer.node, '/fault_injector')
    sets = []
    peer.node.create_subscription(
        String, topics.follower_topic(1, topics.FAULTS), sets.append,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    start_injector()
    peer.spin_until(lambda: sets, DISCOVERY, "the injector's latched fault set of follower 1")
    assert client.wait_for_services(timeout_sec=DISCOVERY), 'no parameter services of the injector'
    return client


def _set_command(peer, client, text, timeout=DISCOVERY):
    """Set the injector's ``command`` parameter through ``client``; return the result."""
    from rclpy.parameter import Parameter

    fut = client.set_parameters([Parameter('command', value=text)])
    peer.spin_until(fut.done, timeout, 'the answer to setting the command parameter')
    return fut.result().results[0]


@pytest.mark.timeout(150)
@pytest.mark.parametrize('signed', [False, True], ids=['open', 'signed'])
def test_the_command_parameter_answers_inline(procs, peer, tmp_path, signed):
    """``ros2 param set /fault_injector command '{...}'``: accepted, or refused with the why."""
    from resilient_mas_ros.core.fault_auth import load_key

    keyfile = _key(tmp_path) if signed else None
    peer.listen_events()
    client = _parameter_client_seen_by_the_injector(peer, lambda: _injector(procs, keyfile))
    assert _set_command(peer, client, '').successful   # an empty command does nothing
    # signed once the injector is up: it refuses what was signed before it started
    base = {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'bias', 'value': 0.5}
    good = _signed(dict(base, id='param'), load_key(keyfile)) if signed else \
        json.dumps(dict(base, id='param'))
    res = _set_command(peer, client, good)
    assert res.successful, res.reason
    peer.spin_until(lambda: peer.event('param') is not None, DISCOVERY, 'the accepted event')
    assert peer.event('param')['event'] == 'accepted'
    bad = dict(base, value='much', id='bad')
    res = _set_command(peer, client, json.dumps(bad))
    assert not res.successful and res.reason.startswith('rejected: '), res.reason
    if signed:
        assert 'unsigned' in res.reason, res.reason
        res = _set_command(peer, client, good)     # the same signed text again: a replay
        assert not res.successful and 'replayed nonce' in res.reason, res.reason
    else:
        assert 'value' in res.reason, res.reason
    assert procs.alive('fault_injector')


def test_a_restarted_injector_keeps_live_faults_and_refuses_a_replay(
        procs, peer, tmp_path, ros_env):
    """
    SIGKILL of the injector after a live ``bias 2.0``; a new injector process on the same files.

    It restores the live fault from its command journal (and says so), and refuses the captured
    signed command replayed into it: signed before it came up (a new run with the same key file
    is such a new process too).
    """
    import signal

    from resilient_mas_ros.core.fault_auth import load_key

    keyfile = _key(tmp_path)
    key = load_key(keyfile)
    journal = tmp_path / 'fault_commands.jsonl'
    _injector(procs, keyfile, command_journal=str(journal))
    peer.listen_events()
    pub = peer.command_publisher()
    captured = _signed({'command': 'set', 'agent': 2, 'channel': 'actuator', 'profile': 'bias',
                        'value': 2.0, 'id': 'live'}, key)
    assert peer.request(pub, captured, 'live')['event'] == 'accepted'
    procs.signal('fault_injector', signal.SIGKILL)
    procs.p['fault_injector'][0].wait(timeout=30)
    _injector(procs, keyfile, command_journal=str(journal))
    peer.spin_until(lambda: 'restored 1 live command(s)' in procs.log('fault_injector'), 60,
                    'the new injector to restore the live command', procs, ['fault_injector'])
    assert 'set bias on agent 2 actuator' in procs.log('fault_injector')
    # the killed process's endpoints stay on the graph until their lease ends, so a match count
    # does not say the new one listens: the capture is sent again until it is answered
    from std_msgs.msg import String
    peer.events.clear()
    deadline = time.monotonic() + 3 * DISCOVERY
    while peer.event(cid='live') is None and time.monotonic() < deadline:
        pub.publish(String(data=captured))
        end = time.monotonic() + 1.0
        while peer.event(cid='live') is None and time.monotonic() < end:
            peer.spin_some()
    ev = peer.event(cid='live')
    assert ev is not None, f'the new injector answered nothing in {3 * DISCOVERY} s'
    assert ev['event'] == 'rejected' and 'before this injector came up' in ev['reason'], ev
    cli = [sys.executable, '-m', 'resilient_mas_ros.cli', 'inject', 'list', '--json',
           '--fault-key', str(keyfile), '--timeout', str(DISCOVERY)]
    res = subprocess.run(cli, env=dict(ros_env, PYTHONPATH=str(ROOT)), capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    sched = json.loads(res.stdout.strip().splitlines()[-1])['schedule']
    live = sched['2']['in_force']['actuator']
    assert [(f['profile'], f['value']) for f in live] == [('bias', 2.0)], sched['2']


def test_a_stranger_reading_the_commands_is_reported(procs, peer):
    """Only the injector may read the fault commands: another reader can capture and replay."""
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos

    _injector(procs)
    peer.listen_diagnostics()
    peer.node.create_subscription(String, topics.INJECTOR_COMMAND, lambda m: None,
                                  qos.COMMAND_QOS)
    peer.spin_until(lambda: peer.diag('/fault_injector: eavesdroppers', level=2) is not None,
                    DISCOVERY, "the injector's ERROR about the stranger reading its commands",
                    procs, ['fault_injector'])
    st = peer.diag('/fault_injector: eavesdroppers', level=2)
    assert 'unexpected subscriber on /fault_injector/command: /test_peer' in st.message, st


@pytest.mark.timeout(60)
def test_key_file_readable_by_others_is_refused(procs, tmp_path, ros_env):
    keyfile = _key(tmp_path)
    os.chmod(keyfile, 0o644)
    argv = node_cmd('fault_injector', {'scenario': SCENARIO, 'fault_key': str(keyfile)})
    res = subprocess.run(argv,
                         env=ros_env, cwd=ROOT, capture_output=True, text=True, timeout=40)
    assert res.returncode == 2, res.stdout + res.stderr
    assert 'readable by group or others (mode 0644): chmod 600' in res.stderr
    assert 'Traceback' not in res.stderr


def test_open_channel_warns_once(procs, peer):
    _injector(procs)
    peer.listen_diagnostics()
    peer.spin_until(lambda: peer.diag('fault_injector: fault channel') is not None, DISCOVERY,
                    'the injector fault-channel diagnostic', procs, ['fault_injector'])
    st = peer.diag('fault_injector: fault channel')
    assert _lvl(st) == 1 and 'open' in st.message      # WARN
    assert procs.log('fault_injector').count('the fault channel is open') == 1


@pytest.mark.timeout(300)
def test_forged_fault_set_is_ignored_and_reported(procs, peer, tmp_path):
    """
    With a key, a stranger's fault sets are ignored and reported.

    With a key, a stranger's fault sets on /follower_2/faults (unsigned, wrong key, and a genuine
    set of follower 1 replayed) are ignored by follower 2 and reported; the lockstep run stays
    bit-identical to the in-process run (its index unchanged).
    """
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.fault_auth import key_id, load_key, sign
    from resilient_mas_ros.core.metrics import performance_index
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    keyfile = _key(tmp_path)
    forged_fault = {'profile': 'bias', 'components': [0], 'onset': 0.0, 'duration': None,
                    'value': 100.0}
    forged = {'agent': 2, 'seq': 99, 'faults': {'sensor': [forged_fault], 'actuator': []}}
    peer.listen_diagnostics()
    got_f1 = []
    peer.node.create_subscription(String, topics.follower_topic(1, topics.FAULTS),
                                  lambda m: got_f1.append(m.data), qos.LATCHED_QOS)
    pubs = [peer.node.create_publisher(String, topics.follower_topic(2, topics.FAULTS),
                                       qos.LATCHED_QOS) for _ in range(3)]
    pubs[0].publish(String(data=json.dumps(forged)))
    pubs[1].publish(String(data=json.dumps(sign(forged, b'a guessed key, 16+ bytes'))))
    duration = 1.0
    traj = {i: tmp_path / f'f{i}.npz' for i in range(1, 5)}
    extra = {i: {'trajectory_file': str(traj[i]), 'fault_key': str(keyfile), 'use_injector': True}
             for i in traj}
    _injector(procs, keyfile)
    start_team(procs, 'config/paper_theorem4.yaml', 'lockstep', duration, injector=False,
               follower_extra=extra, extra={'step_timeout': 60.0}, leader=False)
    # follower 1's genuine, signed set, replayed on follower 2's topic
    peer.spin_until(lambda: got_f1, DISCOVERY, "follower 1's signed fault set")
    pubs[2].publish(String(data=got_f1[-1]))
    # follower 2 has taken in the three forged sets before the leader starts the run: a 1 s
    # lockstep run can be over before a stranger's publisher is even discovered
    peer.spin_until(lambda: procs.log('follower_2').count(
        "ignoring a fault set that is not the injector's") >= 3, DISCOVERY,
        'follower 2 to ignore the three forged fault sets', procs, ['follower_2'])
    # the leader with the run's key too: a keyed follower takes only a start signed with it
    start_team(procs, 'config/paper_theorem4.yaml', 'lockstep', duration, injector=False,
               followers=[], extra={'step_timeout': 60.0}, key=keyfile)
    names = ['leader'] + [f'follower_{i}' for i in traj]
    # spin meanwhile: the diagnostics are volatile and arrive while the run goes on
    peer.spin_until(lambda: not any(procs.alive(n) for n in names), 200,
                    'the lockstep run to end')
    codes = procs.wait(names, timeout=10)
    assert all(c == 0 for c in codes.values()), codes
    log = procs.log('follower_2')
    assert log.count("ignoring a fault set that is not the injector's") >= 3, log[-3000:]
    assert 'unsigned' in log and 'bad signature' in log and "agent 1 on follower 2's" in log
    st = peer.diag('/follower_2/follower: fault sets', level=2)
    assert st is not None, 'no ERROR diagnostic about the forged fault sets'
    st = peer.diag('/follower_2/follower: intruders', level=2)
    assert st is not None and '/test_peer' in st.message, st
    assert any(kv.key == topics.follower_topic(2, topics.FAULTS) for kv in st.values)
    # the injector names its key by a public id, not by where the key file lies
    st = peer.diag('/fault_injector: fault channel')
    assert st is not None and {kv.key: kv.value for kv in st.values}.get('key_id') == \
        key_id(load_key(keyfile)) and str(tmp_path) not in repr(st), st
    # the run is the in-process run, bit for bit: the forgery changed nothing
    sc = load_scenario(SCENARIO).with_overrides(duration=duration)
    ref = simulate(sc, design_for(sc), engine='agents')
    xs = np.stack([np.load(traj[i])['x'] for i in traj])
    assert np.array_equal(xs, ref.x)
    idx = performance_index(xs, ref.x0, sc.index_components)
    assert np.array_equal(idx, ref.index)


# -- intruders -----------------------------------------------------------------------------------

@pytest.mark.timeout(180)
@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
@pytest.mark.realtime
def test_second_publisher_on_shared_is_reported(procs, peer, mode):
    """
    A stranger on /follower_2/shared is reported by its reader.

    A stranger publishing on /follower_2/shared is reported by follower 3 (which reads it) on
    /diagnostics with its node name and in the log; the latency is printed (the benchmark
    benchmarks/bench_intruder.py measures it). In realtime follower 3 takes that input at its
    steps, with no executor serving it (stepping.PolledInputs): it is watched all the same.
    """
    from sensor_msgs.msg import JointState

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos

    common = {'scenario': SCENARIO, 'mode': mode, 'duration': 60.0, 'use_injector': False}
    for i in (2, 3):
        procs.start(f'follower_{i}', node_cmd('follower', dict(common, agent_id=i),
                                              ns=f'/follower_{i}'))
    peer.listen_diagnostics()
    peer.spin_until(lambda: peer.diag('/follower_3/follower: intruders') is not None, DISCOVERY,
                    "follower 3's intruder check on /diagnostics", procs, ['follower_3'])
    assert _lvl(peer.diag('/follower_3/follower: intruders')) == 0
    # follower 2 itself publishing on its topic is no intruder
    peer.spin_until(lambda: peer.node.count_publishers('/follower_2/shared') == 1, DISCOVERY,
                    'follower 2 publishing its shared vector')
    time.sleep(1.0)
    assert _lvl(peer.diag('/follower_3/follower: intruders')) == 0
    t0 = time.monotonic()
    peer.node.create_publisher(JointState, topics.follower_topic(2, topics.SHARED),
                               qos.STATE_QOS)

    def reported():
        return any(t >= t0 and _lvl(st) == 2 and '/follower_3/follower: intruders' in st.name
                   for t, st in peer.diags)
    peer.spin_until(reported, 10.0, 'the intruder report of follower 3', procs,
                    ['follower_3'])
    latency = next(t for t, st in peer.diags if t >= t0 and _lvl(st) == 2
                   and 'intruders' in st.name) - t0
    print(f'intruder on /follower_2/shared reported after {latency:.2f} s')
    st = peer.diag('/follower_3/follower: intruders', level=2)
    assert '/follower_2/shared' in st.message and '/test_peer' in st.message, st.message
    # the publishers as follower 3's graph lists them (republished every second): the first
    # report can come while that graph still lacks follower 2's name (seen 1 in 6 here)
    want = '2 publishers: /follower_2/follower, /test_peer'

    def listed():
        st = peer.diag('/follower_3/follower: intruders', level=2)
        return {k.key: k.value for k in st.values}.get('/follower_2/shared')
    peer.spin_until(lambda: listed() == want, 10.0, f'the report to list {want!r}', procs,
                    ['follower_3'])
    wait_until(lambda: 'intruder on /follower_2/shared: 2 publishers' in procs.log('follower_3'),
               10, 'the intruder line in the log of follower 3')
    assert procs.alive('follower_3')


@pytest.mark.timeout(120)
def test_strict_node_stops_on_an_intruder(procs, peer):
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos

    _injector(procs, strict=True)
    peer.command_publisher()
    peer.node.create_publisher(String, topics.START, qos.LATCHED_QOS)
    code = procs.wait(['fault_injector'], 30)['fault_injector']
    log = procs.log('fault_injector')
    assert code == 3, log
    assert 'strict: unexpected publisher on /mas/start: /test_peer' in log, log[-2000:]


def test_expected_publishers_contract():
    from resilient_mas_ros import topics

    assert topics.expected_publishers('/follower_2/shared') == {'/follower_2/follower'}
    assert topics.expected_publishers('/follower_12/faults') == {'/fault_injector'}
    assert topics.expected_publishers('/leader/state') == {'/leader'}
    assert topics.expected_publishers('/mas/start') == {'/leader'}
    assert topics.expected_publishers('/replay/leader/state') is None      # replay --prefix
    assert topics.expected_publishers(topics.INJECTOR_COMMAND) is None     # anyone, signed
    assert topics.expected_publishers('/clock') is None
    assert topics.expected_publishers('/follower_0/shared') is None
