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

"""Live fault injection during a realtime run, through the command topic, checked exactly."""
import json
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from ros_procs import Procs, ROOT, start_team, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]

# the live-fault run: 15 s at 100 Hz, so that a fault 2 s long set 2 s ahead fits in it even when
# the test gets to its command late (beside CPU burners an 8 s run ended inside the window)
RUN_S, SAMPLES = 15.0, 1501
MALFORMED = [
    'not json', '[]', '42', '{}', '{"command": "explode"}',
    '{"command": "set"}',
    '{"command": "set", "agent": 9, "channel": "sensor", "profile": "bias", "value": 1}',
    '{"command": "set", "agent": 0, "channel": "sensor", "profile": "bias", "value": 1}',
    '{"command": "set", "agent": true, "channel": "sensor", "profile": "bias", "value": 1}',
    '{"command": "set", "agent": 1, "channel": "radio", "profile": "bias", "value": 1}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "wobble", "value": 1}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias"}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": NaN}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": Infinity}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": "big"}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": 1, '
    '"components": [7]}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": 1, '
    '"components": ["y9"]}',
    '{"command": "set", "agent": 1, "channel": "actuator", "profile": "bias", "value": 1, '
    '"components": [1]}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": [1, 2], '
    '"components": [0]}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": 1, '
    '"onset": 0.0}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": 1, '
    '"duration": -1}',
    '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", "value": 1, '
    '"colour": "red"}',
    '{"command": "set", "agent": 1, "channel": "actuator", "profile": '
    '"loss_of_effectiveness", "effectiveness": 1.5}',
    '{"command": "clear", "agent": 77}',
    '{"command": "clear", "channel": "both"}',
]


def _bias_on(t, onset, duration, slope, offset):
    return offset + slope * (t - onset) if onset - 1e-12 <= t < onset + duration - 1e-12 else 0.0


@pytest.mark.realtime
def test_live_fault_changes_measurement_exactly(ros_env, tmp_path):
    """
    A ramp injected mid-run shows in xbar - x exactly as the profile says.

    Bad commands are rejected with reasons and no node dies.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import messages
    from resilient_mas_ros.nodes import qos

    procs = Procs(ros_env, tmp_path / 'logs')
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('live_fault_test', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    meas, truth, events, start, leader_t = {}, {}, [], {}, [0]
    try:
        node.create_subscription(String, topics.START,
                                 lambda m: start.update(json.loads(m.data)), qos.LATCHED_QOS)

        def stamp_k(m):
            return (messages.ns_from_stamp(m.header.stamp) - start['start_ns']) // start['dt_ns']

        # keyed by stamp (ns): samples may arrive before the start signal does
        node.create_subscription(
            JointState, topics.follower_topic(2, topics.MEASURED_STATE),
            lambda m: meas.__setitem__(messages.ns_from_stamp(m.header.stamp), messages.values(m)),
            qos.STATE_QOS)
        node.create_subscription(
            JointState, topics.follower_topic(2, topics.EVAL_GROUND_TRUTH),
            lambda m: truth.__setitem__(messages.ns_from_stamp(m.header.stamp),
                                        messages.values(m)),
            qos.STATE_QOS)
        node.create_subscription(
            JointState, topics.LEADER_STATE,
            lambda m: start and leader_t.__setitem__(0, stamp_k(m) * start['dt_ns'] * 1e-9),
            qos.STATE_QOS)
        node.create_subscription(String, topics.INJECTOR_EVENTS,
                                 lambda m: events.append(json.loads(m.data)), qos.EVENTS_QOS)
        cmd_pub = node.create_publisher(String, topics.INJECTOR_COMMAND, qos.COMMAND_QOS)
        ready2 = {}
        node.create_subscription(String, topics.follower_topic(2, topics.READY),
                                 lambda m: ready2.update(json.loads(m.data)), qos.LATCHED_QOS)
        start_team(procs, 'config/no_faults.yaml', 'realtime', RUN_S, leader=False)

        def spin():
            # drain: the streams arrive at 3 x 100 Hz, one callback per spin_once
            t_end = time.monotonic() + 0.05
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.005)

        # the state streams are volatile and this reader is no participant of the start
        # barrier: it gets step 0 only if follower 2's writers matched it before the start.
        # Wait for that on follower 2's own announcement (nobody else reads these two
        # streams here), then start the leader.
        def matched():
            out = ready2.get('outputs', {})
            return all(out.get(topics.follower_topic(2, t), [0])[0] >= 1
                       for t in (topics.MEASURED_STATE, topics.EVAL_GROUND_TRUTH))
        wait_until(matched, 60, "follower 2's writers to match this test's readers", spin)
        start_team(procs, 'config/no_faults.yaml', 'realtime', RUN_S, followers=[],
                   injector=False)
        wait_until(lambda: start, 40, 'the start signal', spin)
        wait_until(lambda: leader_t[0] > 1.0 and cmd_pub.get_subscription_count() > 0, 20,
                   'the run to pass t = 1 s with the injector listening', spin)
        # 2 s ahead of the run's time now, by the wall clock (the newest leader sample this
        # process has read lags behind under load: an onset set from it alone was once already
        # past for the injector, and rejected)
        slope, offset, duration = 0.5, 0.1, 2.0
        now = max(leader_t[0], (time.time_ns() - start['start_ns']) * 1e-9)
        onset = round(now + 2.0, 3)
        assert onset + duration < RUN_S, f'the command was ready only at t = {now:.2f} s'
        good = {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'ramp',
                'slope': slope, 'offset': offset, 'components': ['y1'], 'onset': onset,
                'duration': duration}
        for text in MALFORMED:
            cmd_pub.publish(String(data=text))
        cmd_pub.publish(String(data=json.dumps(good)))
        wait_until(lambda: len(events) >= len(MALFORMED) + 1, 20,
                   f'{len(MALFORMED) + 1} injector events (got {len(events)})', spin)
        rejected = [e for e in events if e['event'] == 'rejected']
        accepted = [e for e in events if e['event'] == 'accepted']
        assert len(rejected) == len(MALFORMED), \
            [e['reason'] for e in rejected][len(MALFORMED) - 1:]   # the last, extra ones
        assert all(e['reason'] for e in rejected)
        assert len(accepted) == 1
        team = ['leader'] + [f'follower_{i}' for i in range(1, 5)]
        # spinning meanwhile: this reader's queues (STATE_QOS depth) hold less than the run
        wait_until(lambda: not any(procs.alive(n) for n in team), RUN_S + 60,
                   'the run to end', spin)
        codes = procs.wait(team, timeout=10)
        assert all(c == 0 for c in codes.values()), codes
        assert procs.alive('fault_injector'), 'the fault injector died'
        wait_until(lambda: len(set(meas) & set(truth)) >= SAMPLES, 20,
                   f'all {SAMPLES} samples of follower 2 to arrive', spin)
        dt = start['dt_ns'] * 1e-9
        common = sorted(set(meas) & set(truth))
        assert len(common) == SAMPLES, f'got {len(common)} of {SAMPLES} samples'
        in_window = 0
        for ns in common:
            t = (ns - start['start_ns']) // start['dt_ns'] * dt
            delta = meas[ns] - truth[ns]
            want = np.zeros(4)
            want[0] = _bias_on(t, onset, duration, slope, offset)
            assert np.allclose(delta, want, rtol=0, atol=1e-12), (t, delta, want)
            in_window += want[0] != 0
        assert in_window >= int(duration / dt) - 1, in_window
    finally:
        node.destroy_node()   # before the team: ros_peer.Peer.close
        rclpy.shutdown(context=ctx)
        procs.stop_all()


def _equivalent_echo_and_pub(procs, ros_env):
    """Separate rclpy processes do what ros2 topic echo --once / pub --once would."""
    helpers = ROOT / 'test' / 'helpers'
    echo = subprocess.run([sys.executable, str(helpers / 'echo_once.py'),
                           topics_measured(1), 'sensor_msgs/msg/JointState', '30'],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert echo.returncode == 0, echo.stderr
    assert "name: ['y1', 'y1_dot', 'y2', 'y2_dot']" in echo.stdout, echo.stdout
    assert 'position:' in echo.stdout
    text = json.dumps({'command': 'set', 'agent': 1, 'channel': 'actuator',
                       'profile': 'bias', 'value': 0.25})
    pub = subprocess.run([sys.executable, str(helpers / 'pub_once.py'),
                          '/fault_injector/command', text, '30'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert pub.returncode == 0, pub.stderr
    ev = subprocess.run([sys.executable, str(helpers / 'echo_once.py'),
                         '/follower_1/faults', 'std_msgs/msg/String', '30', 'transient_local'],
                        env=ros_env, capture_output=True, text=True, timeout=60)
    assert ev.returncode == 0, ev.stderr
    assert '"value": 0.25' in ev.stdout, ev.stdout
    # and the effect: the follower now applies u + 0.25 (applied fault, actuator component)
    _wait_echo([sys.executable, str(helpers / 'echo_once.py'), '/follower_1/eval/applied_fault',
                'sensor_msgs/msg/JointState', '30'], ros_env, '0.25])')


def _wait_echo(argv, env, needle, tries=10):
    """Echo one message at a time until one contains ``needle`` (the effect is seen)."""
    out = ''
    for _ in range(tries):
        res = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        out = res.stdout
        if needle in out:
            return out
        time.sleep(0.5)
    raise AssertionError(f'{needle!r} never appeared in {argv[-3:]}; last: {out[-600:]}')


def topics_measured(i):
    from resilient_mas_ros import topics
    return topics.follower_topic(i, topics.MEASURED_STATE)


@pytest.fixture
def running_team(ros_env, tmp_path):
    procs = Procs(ros_env, tmp_path / 'logs')
    # stopped when the test is done: the run only has to outlast it (beside CPU burners the
    # five helper processes, each started afresh, took longer than a 60 s run); at 20 Hz, not the
    # scenario's 100: the team runs as long as the helpers take (up to 130 s under load) and the
    # checks need only live samples, at a fifth of the CPU
    start_team(procs, 'config/no_faults.yaml', 'realtime', 600.0, rate=20.0)
    yield procs
    procs.stop_all()


def test_echo_and_pub_with_separate_rclpy_processes(running_team, ros_env):
    """Always runs: the ros2 topic echo / pub check done by separate rclpy processes."""
    _equivalent_echo_and_pub(running_team, ros_env)


@pytest.mark.skipif(shutil.which('ros2') is None,
                    reason='the ros2 CLI (ros2cli) is not installed here: it is not on PyPI; '
                           'test_echo_and_pub_with_separate_rclpy_processes does the same check')
def test_ros2_topic_echo_and_pub(running_team, ros_env):
    """With the ros2 CLI on PATH: ros2 topic echo --once and ros2 topic pub --once."""
    echo = subprocess.run(['ros2', 'topic', 'echo', '--once', '--spin-time', '5',
                           topics_measured(1), 'sensor_msgs/msg/JointState'],
                          env=ros_env, capture_output=True, text=True, timeout=90)
    assert echo.returncode == 0, echo.stderr
    assert '- y1' in echo.stdout and 'position:' in echo.stdout, echo.stdout
    cmd = json.dumps({'command': 'set', 'agent': 1, 'channel': 'actuator', 'profile': 'bias',
                      'value': 0.25})
    pub = subprocess.run(['ros2', 'topic', 'pub', '--once', '-w', '1',
                          '/fault_injector/command', 'std_msgs/msg/String',
                          "{data: '" + cmd + "'}"],
                         env=ros_env, capture_output=True, text=True, timeout=90)
    assert pub.returncode == 0, pub.stderr
    ev = subprocess.run(['ros2', 'topic', 'echo', '--once', '--full-length', '--spin-time', '5',
                         '--qos-durability', 'transient_local', '--qos-reliability',
                         'reliable', '/follower_1/faults', 'std_msgs/msg/String'],
                        env=ros_env, capture_output=True, text=True, timeout=90)
    assert ev.returncode == 0, ev.stderr
    assert '0.25' in ev.stdout, ev.stdout
    out = _wait_echo(['ros2', 'topic', 'echo', '--once', '--spin-time', '5',
                      '/follower_1/eval/applied_fault', 'sensor_msgs/msg/JointState'],
                     ros_env, '- 0.25')
    assert '- actuator/force1' in out, out
