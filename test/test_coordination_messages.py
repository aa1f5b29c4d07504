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
Malformed and spoofed coordination messages.

Every node survives, reports, and the run is unchanged. Real processes: a lockstep team,
and stranger processes that publish crafted messages on coordination topics, one at a time, then
leave.
"""
import json
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from resilient_mas_ros.nodes.peers import PEER_JUDGE_S
from ros_peer import diag_level, Peer
from ros_procs import ROOT, start_team, wait_line, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]
HOSTILE = ROOT / 'test' / 'helpers' / 'hostile_pub.py'
SCEN = 'config/paper_theorem4.yaml'


def _stranger(procs, env, topic, kind, payload, qos='LATCHED_QOS', subscribers=1):
    _stranger_done(procs, topic, _stranger_start(env, topic, kind, payload, qos, subscribers))


def _strangers(procs, env, items):
    """
    One stranger publishes each (topic, kind, payload, qos, subscribers, judged, what) in turn.

    The next message only once ``judged()`` (the team's verdict on this one: its readers keep
    the newest sample only, and one not yet taken would be overwritten), within 60 s.
    """
    proc = subprocess.Popen([sys.executable, str(HOSTILE), '--each',
                             json.dumps([item[:5] for item in items])], env=env, cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        for topic, _, _, _, _, judged, what in items:
            proc.stdin.write('go\n')
            proc.stdin.flush()
            if wait_line(proc.stdout, 'published on', 120) is None:
                _stranger_done(procs, topic, proc)
                raise AssertionError(f'the stranger did not publish on {topic} within 120 s')
            wait_until(judged, 60, what)
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    _stranger_done(procs, ', '.join(sorted({item[0] for item in items})), proc)


def _stranger_start(env, topic, kind, payload, qos='LATCHED_QOS', subscribers=1, wait_s=30,
                    stay_s=0):
    """Start a stranger: it waits for its readers (wait_s), publishes, stays stay_s, exits."""
    return subprocess.Popen([sys.executable, str(HOSTILE), topic, kind, payload, qos,
                             str(subscribers), str(stay_s), str(wait_s)], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stranger_up(procs, topic, proc, timeout=120):
    """Wait until a stranger's publisher exists (its ``up on TOPIC`` line on stderr)."""
    if wait_line(proc.stderr, 'up on', timeout) is not None:
        return
    try:
        ended = proc.wait(timeout=5) is not None   # it closed its stderr: it ended
    except subprocess.TimeoutExpired:
        ended = False
    if ended:
        _stranger_done(procs, topic, proc)
        raise AssertionError(f'the stranger on {topic} exited before its publisher was up')
    proc.kill()
    raise AssertionError(f'the stranger on {topic} was not up within {timeout} s')


def _stranger_done(procs, topic, proc, timeout=60):
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    dead = [n for n in procs.p if not procs.alive(n)]   # who left, and why
    assert proc.returncode == 0, f'the stranger could not publish on {topic}: {err[-1500:]}' + \
        ''.join(f'\n{n} is not running; its log ends:\n{procs.log(n)[-1500:]}' for n in dead)


def test_spoofed_coordination_is_rejected_and_the_run_is_unchanged(procs, ros_env, tmp_path):
    duration = 3.0   # long enough that the stranger still finds the leader running
    traj = tmp_path / 'f2.npz'
    # the followers wait for the real leader through the whole stranger phase: each stranger is
    # a process that waits for its readers, over a minute in all beside two CPU burners, longer
    # than the default start_timeout (60 s)
    wait = {'start_timeout': 300.0}
    start_team(procs, SCEN, 'lockstep', duration, leader=False, monitor=True,
               follower_extra={i: dict(wait, **({'trajectory_file': str(traj)} if i == 2 else {}))
                               for i in range(1, 5)})
    for n in ('follower_1', 'follower_2', 'monitor'):
        wait_until(lambda n=n: 'fault set' in procs.log(n) or 'listening' in procs.log(n)
                   or n == 'monitor', 60, f'{n} to come up')
    # followers 1..4, the monitor and the injector read /mas/start: wait until all six match
    start = {'dt_ns': 10**6, 'steps': 3000, 'mode': 'lockstep', 'protocol': 'theorem4',
             'num_followers': 4, 'telemetry_every': 10}
    future = dict(start, start_ns=time.time_ns() + 3600 * 10**9)

    def logged(n, text):
        return lambda: text in procs.log(n)
    _strangers(procs, ros_env, [
        ('/mas/start', 'string', json.dumps(start), 'LATCHED_QOS', 6,
         lambda: all('no start_ns' in procs.log(n) for n in ('follower_2', 'monitor')),
         'follower 2 and the monitor to refuse a start without start_ns'),
        ('/mas/start', 'string', json.dumps(future), 'LATCHED_QOS', 6,
         logged('follower_2', 'in the future'), 'follower 2 to refuse a start in the future'),
        ('/mas/start', 'string', 'not json at all', 'LATCHED_QOS', 6,
         logged('follower_2', 'not JSON'), 'follower 2 to refuse a start that is not JSON'),
        # a fake ready of follower 1 saying another protocol, read by follower 2 (and the
        # leader, not yet started)
        ('/follower_1/ready', 'string', json.dumps(
            {'agent': 1, 'protocol': 'theorem3', 'shared': 'xhat', 'mode': 'lockstep',
             'dt_ns': 10**6, 'steps': 3000, 'ready': True}), 'LATCHED_QOS', 1,
         logged('follower_2', 'rejected ready announcement of follower 1'),
         "follower 2 to reject the stranger's ready announcement of follower 1"),
        # one shared vector with a frame_id (not this run's layout: its vectors have none) on
        # follower 1's topic (follower 2 reads it); judged when the graph knows who published
        # (up to PEER_JUDGE_S after receipt)
        ('/follower_1/shared', 'shared', json.dumps(
            {'frame_id': 'theorem3', 'values': [1.0, 2.0, 3.0, 4.0], 'stamp_ns': 1}),
         'STATE_QOS', 1, logged('follower_2', 'rejected shared vector of follower 1'),
         'follower 2 to reject the shared vector with a frame')])
    for n in ('follower_1', 'follower_2', 'follower_3', 'follower_4', 'monitor'):
        assert procs.alive(n), f"{n} died of a stranger's message:\n{procs.log(n)[-2000:]}"
    # ... and on /diagnostics (republished every second: a listener that comes now sees it)
    peer = Peer('diagnostics_listener')
    try:
        peer.listen_diagnostics()
        peer.spin_until(lambda: peer.diag('follower_2/follower: rejected messages') is not None,
                        30, "follower 2's 'rejected messages' status on /diagnostics",
                        procs, ['follower_2'])
        st = peer.diag('follower_2/follower: rejected messages')
        values = {kv.key: kv.value for kv in st.values}
        assert diag_level(st) == 1 and st.message.startswith('rejected '), st
        assert int(values['total']) >= 5, values
    finally:
        peer.close()
    # now the real leader: the run must go through exactly as without the strangers, who are up
    # and waiting for it (the leader is their only reader here) before it starts: they publish
    # as soon as its readers match, before or around the start of its run (started after it,
    # each stranger's start-up beside CPU burners outlasted the whole 3 s run: soak, 3 of 3)
    strangers = {
        # spoofed progress: a measured state of follower 3 stamped an hour ahead says
        # "follower 3 is done" -- the leader must not believe it
        '/follower_3/measured_state': _stranger_start(
            ros_env, '/follower_3/measured_state', 'shared', json.dumps(
                {'frame_id': '', 'values': [0.0, 0.0, 0.0, 0.0],
                 'stamp_ns': time.time_ns() + 3600 * 10**9}), wait_s=240),
        # a stranger's monitor progress that its content cannot give away (step 0: within any
        # window): the leader counts only the monitor's own (keyed by writer) and drops it
        # it stays on the graph longer than the leader's judging window (PEER_JUDGE_S) so the
        # leader can name it: one that left at once was dropped unnamed ("its writer did not
        # appear on the ROS graph", fresh-clone CI of stop 32)
        '/monitor/progress': _stranger_start(ros_env, '/monitor/progress', 'int64', '0',
                                             wait_s=240, stay_s=3 * PEER_JUDGE_S)}
    # ... up, not merely started: a stranger whose start-up outlasted the leader's whole life
    # never matched it ("only 0 subscribers on /monitor/progress within 240 s", soak)
    for topic, proc in strangers.items():
        _stranger_up(procs, topic, proc)
    procs.start('leader', [sys.executable, '-m', 'resilient_mas_ros.nodes.leader', '--ros-args',
                           '-p', f'scenario:={ROOT / SCEN}', '-p', 'mode:=lockstep',
                           '-p', f'duration:={duration}',
                           '-p', "lockstep_clients:=['/monitor/progress']",
                           # the monitor's start barrier: without it the leader could start
                           # before the monitor matched its state topic and the monitor would
                           # never score step 0 (fresh-clone CI of stop 15)
                           '-p', "clients:=['/monitor/ready']"])
    for topic, proc in strangers.items():
        _stranger_done(procs, topic, proc, timeout=300)
    codes = procs.wait(['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)],
                       timeout=180)
    assert all(c == 0 for c in codes.values()), (codes, procs.log('leader')[-2000:])
    assert 'rejected lockstep progress of follower 3' in procs.log('leader'), \
        procs.log('leader')[-2000:]
    assert 'rejected lockstep progress on /monitor/progress: written by /stranger' in \
        procs.log('leader'), procs.log('leader')[-2000:]
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate
    sc = load_scenario(ROOT / SCEN).with_overrides(duration=duration)
    ref = simulate(sc, design_for(sc), engine='agents')
    f = np.load(traj)
    assert bool(f['completed'])
    assert np.array_equal(f['x'], ref.x[1]), 'the stranger changed the run'


def test_strangers_starts_neither_hijack_nor_block_the_run(procs, ros_env, tmp_path):
    """
    Two strangers' starts, then the leader's: the run is the leader's, bit for bit.

    (The fault injector drops the strangers' starts too: its clock is the leader's run's.)

    With the per-host order (leader last), a stranger's latched start of 25 s ago would make the
    followers rush through a run that is mostly over: refused, it began before they came up. A
    second stranger's plausible start, still published while the leader starts, is dropped as
    not the leader's, and the leader's start -- on the same topic at the same time -- is taken.
    """
    duration = 3.0
    traj = tmp_path / 'f2.npz'
    wait = {'start_timeout': 300.0}
    start_team(procs, SCEN, 'lockstep', duration, leader=False, monitor=True,
               follower_extra={i: dict(wait, **({'trajectory_file': str(traj)} if i == 2 else {}))
                               for i in range(1, 5)})
    for n in ('follower_1', 'follower_2', 'follower_3', 'follower_4'):
        wait_until(lambda n=n: 'fault set' in procs.log(n), 60, f'{n} to come up')
    start = {'dt_ns': 10**6, 'steps': 3000, 'mode': 'lockstep', 'protocol': 'theorem4',
             'num_followers': 4, 'telemetry_every': 10}
    _stranger(procs, ros_env, '/mas/start', 'string',
              json.dumps(dict(start, start_ns=time.time_ns() - 25 * 10**9)), subscribers=6)
    wait_until(lambda: all('before this node came up' in procs.log(f'follower_{i}')
                           for i in range(1, 5)) and
               'before this node came up' in procs.log('monitor'), 60,
               'every follower and the monitor to refuse the start from the past')
    stays = subprocess.Popen([sys.executable, str(HOSTILE), '/mas/start', 'string',
                              json.dumps(dict(start, start_ns=time.time_ns() + 10**9)),
                              'LATCHED_QOS', '6', '600'], env=ros_env, cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert stays.stdout.readline().startswith('published'), stays.stderr.read()[-1500:]
        wait_until(lambda: all('written by /stranger, not by the leader' in
                               procs.log(f'follower_{i}') for i in range(1, 5)), 60,
                   "every follower to drop the staying stranger's start")
        # the injector, which follows each new start of the leader, takes no stranger's either
        wait_until(lambda: 'written by /stranger, not by the leader' in
                   procs.log('fault_injector'), 60, "the injector to drop the strangers' starts")
        assert all(procs.alive(n) for n in procs.p), [n for n in procs.p if not procs.alive(n)]
        procs.start('leader', [sys.executable, '-m', 'resilient_mas_ros.nodes.leader',
                               '--ros-args', '-p', f'scenario:={ROOT / SCEN}',
                               '-p', 'mode:=lockstep', '-p', f'duration:={duration}',
                               '-p', "lockstep_clients:=['/monitor/progress']",
                               '-p', "clients:=['/monitor/ready']"])
        codes = procs.wait(['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)],
                           timeout=180)
    finally:
        stays.kill()
        stays.wait(timeout=30)
    assert all(c == 0 for c in codes.values()), (codes, procs.log('follower_2')[-2000:])
    m = re.search(r'MONITOR_SUMMARY (.*)', procs.log('monitor'))
    summary = json.loads(m.group(1))
    assert summary['steps_scored'] == summary['steps_expected'] == 301, summary
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate
    sc = load_scenario(ROOT / SCEN).with_overrides(duration=duration)
    ref = simulate(sc, design_for(sc), engine='agents')
    f = np.load(traj)
    assert bool(f['completed']) and np.array_equal(f['x'], ref.x[1]), "not the leader's run"


@pytest.mark.realtime
def test_a_running_run_announcement_of_a_stranger_never_undoes_a_followers_ready(
        ros_env, monkeypatch):
    """
    The leader's verdict on a "the run is going on" announcement, by who the graph says sent it.

    In-process (the leader node, its decision called directly): which publisher the graph shows
    at the moment a message arrives cannot be arranged between real processes (a name the graph
    does not know yet lasts milliseconds), so the graph's answer is what this test sets.
    """
    import rclpy
    from std_msgs.msg import String

    from resilient_mas_ros.nodes import leader as leader_mod

    rclpy.init(args=['--ros-args', '-p', f'scenario:={ROOT / SCEN}', '-p', 'mode:=realtime'])
    node = None
    try:
        node = leader_mod.LeaderNode()
        base = {'agent': 3, 'protocol': 'theorem4', 'mode': 'realtime', 'dt_ns': node.step_ns,
                'steps': node.steps, 'telemetry_every': node.tel_every, 'ready': True}
        graph = {'pubs': ['/follower_3/follower']}
        monkeypatch.setattr(leader_mod, 'publishers_of', lambda n, topic: graph['pubs'])

        def say(d):
            node.on_ready(3, String(data=json.dumps(d)))
        say(base)
        assert node.ready[3] == base
        running = dict(base, start_ns=time.time_ns() - 10**9)
        # the sender's name is not known yet: judged later, meanwhile not ready for a new run
        graph['pubs'] = ['/follower_3/follower', '/_NODE_NAME_UNKNOWN_']
        say(running)
        assert 3 not in node.ready and 3 in node.resume_pending
        # then the graph names a stranger: rejected, and the follower's own ready holds again
        graph['pubs'] = ['/follower_3/follower', '/intruder']
        node.rejudge_resumes()
        assert node.ready[3] == base and not node.resume_pending and node.start_ns is None
        # a named stranger's is rejected at once, the same way
        say(running)
        assert node.ready[3] == base and not node.resume_pending and node.start_ns is None
        # two processes of follower 3 itself (a killed one stays listed for the DDS lease):
        # the run is going on, and the leader resumes it
        graph['pubs'] = ['/follower_3/follower', '/follower_3/follower']
        say(running)
        assert node.start_ns == running['start_ns'] and node.k > 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def test_a_leader_state_that_is_not_n_finite_values_is_rejected(ros_env):
    """
    A pinned follower takes a /leader/state sample only if it is n finite values.

    In-process (the follower node, its leader callback called with the serialized sample):
    what it does with the bytes, before and after the start, is the point here.
    """
    import rclpy
    from rclpy.serialization import serialize_message

    from resilient_mas_ros.nodes import follower as follower_mod
    from resilient_mas_ros.nodes import messages

    rclpy.init(args=['--ros-args', '-r', '__ns:=/follower_1', '-p', f'scenario:={ROOT / SCEN}',
                     '-p', 'mode:=lockstep', '-p', 'agent_id:=1', '-p', 'use_injector:=false'])
    node = None
    try:
        node = follower_mod.FollowerNode()
        assert node.pinned

        def sample(values, stamp_ns):
            return serialize_message(messages.joint_state(
                [f'c{i}' for i in range(len(values))], values, stamp_ns))
        for values in ([1.0, 2.0, 3.0], [0.0, float('nan'), 0.0, 0.0]):
            before = node.__dict__.get('_rejected_total', 0)
            node.inputs.leader(sample(values, 1))
            # rejected at once (not kept for the start), and counted on /diagnostics
            assert node.__dict__.get('_rejected_total', 0) == before + 1, values
            assert not node.inputs.pending
        node.inputs.leader(sample([0.0, 0.0, 0.0, 0.0], 1))
        assert len(node.inputs.pending) == 1          # a well-formed one waits for the start
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


@pytest.mark.parametrize('mode', ['realtime', 'lockstep'])
@pytest.mark.realtime
def test_state_messages_before_the_start_are_kept_newest_per_sender_in_realtime(ros_env, mode):
    """
    What a follower keeps of the state messages that come before its start, and hands on.

    In-process (follower 1, pinned, in-neighbor 4; its callbacks called with serialized
    samples, the leader's and follower 4's interleaved): a restarted follower waits up to
    ``takeover_timeout`` before it takes over its plant, and in realtime it needs only each
    sender's newest sample, so it keeps one per sender, not all of the wait; at the start they
    reach the same state a started follower would have. In lockstep every one is a step's data
    and is kept.
    """
    import rclpy
    from rclpy.serialization import serialize_message

    from resilient_mas_ros.nodes import follower as follower_mod
    from resilient_mas_ros.nodes import messages

    rclpy.init(args=['--ros-args', '-r', '__ns:=/follower_1', '-p', f'scenario:={ROOT / SCEN}',
                     '-p', f'mode:={mode}', '-p', 'agent_id:=1', '-p', 'use_injector:=false'])
    node = None
    try:
        node = follower_mod.FollowerNode()
        assert node.pinned and list(node.neighbors) == [4]
        step = node.step_ns
        for k in range(50):
            node.inputs.shared(4, serialize_message(messages.joint_state(
                node.names, [float(k)] * 4, k * step)))
            node.inputs.leader(serialize_message(messages.joint_state(
                node.names, [-float(k)] * 4, k * step)))
        kept = [sender for sender, _, _ in node.inputs.pending]
        if mode == 'realtime':
            assert kept == [4, 'leader'], kept       # the newest of each, in arrival order
        else:
            assert kept == [4, 'leader'] * 50, kept
        node.start_ns = 0
        if node.live is not None:
            node.live.start(0)
        node.inputs.replay()
        assert not node.inputs.pending
        if mode == 'realtime':
            assert list(node.inputs.latest_shared[4]) == [49.0] * 4
            assert list(node.inputs.latest_leader) == [-49.0] * 4
            assert node.live.tracker.latest == {'follower 4': 49 * step, 'leader': 49 * step}
        else:   # every step's data is there for the lockstep steps (the window holds them)
            window = 'the lockstep window from the leader (a slower agent holds it)'
            assert all(node.inbox.missing(k) == [window] for k in range(50))
            assert node.inbox.missing(50) == ['follower 4', 'the leader', window]
            node.inbox.open_window(49)
            shared, leader = node.inbox.take(7)
            assert list(shared[4]) == [7.0] * 4 and list(leader) == [-7.0] * 4
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def test_a_lockstep_follower_shares_step_0_before_it_takes_what_came_before_its_start(ros_env):
    """
    A lockstep follower whose step-0 inputs (and window) all came before its start.

    In-process (follower 1, pinned, in-neighbor 4): at its start it must publish its step-0
    shared vector before it computes step 0 from the kept messages; the other way round it
    published step 1 twice and never step 0, and its readers waited for step 0 for ever (seen
    as a lockstep run stalled at step 0 across a lossy link, where such a follower is the one
    whose start signal came last).
    """
    import rclpy
    from rclpy.serialization import serialize_message

    from resilient_mas_ros.nodes import follower as follower_mod
    from resilient_mas_ros.nodes import messages

    rclpy.init(args=['--ros-args', '-r', '__ns:=/follower_1', '-p', f'scenario:={ROOT / SCEN}',
                     '-p', 'mode:=lockstep', '-p', 'agent_id:=1', '-p', 'use_injector:=false'])
    node = None
    try:
        node = follower_mod.FollowerNode()
        assert node.pinned and list(node.neighbors) == [4]
        step = node.step_ns
        node.inputs.shared(4, serialize_message(messages.joint_state(node.names, [0.1] * 4, 0)))
        node.inputs.leader(serialize_message(messages.joint_state(node.names, [0.2] * 4, 0)))
        node.inbox.open_window(5)
        stamps = []

        class Recorder:
            def publish(self, msg):
                stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        node.pub_shared = Recorder()
        node.on_start({'start_ns': 0})
        assert stamps == [0, step], stamps   # step 0's vector, then step 1's once computed
        assert node.k == 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
