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
Realtime steps fired by the spin loop at their slots, and inputs taken at the step.

``stepping.fire_due_steps`` and ``PolledInputs`` on their own (the latter with a real rclpy
publisher and subscription in one process), then a real team: every follower tick comes at or
after its slot ``start + k dt + i dt / (N + 1)`` and does exactly the steps due then.
"""
import time

import numpy as np
import pytest

from ros_procs import Procs, start_team


class _Node:
    def __init__(self):
        self.done = None
        self._step_deadlines = []


def _deadline(node, at_ns, calls, then=None):
    from resilient_mas_ros.nodes.stepping import StepDeadline

    box = {'at': at_ns}

    def fire():
        calls.append(node)
        box['at'] += 10**9   # the next step, a second later
        if then is not None:
            then()
    d = StepDeadline(fire, lambda: box['at'])
    node._step_deadlines.append(d)
    return d


def test_fire_due_steps_calls_what_is_due_and_says_how_long_to_wait():
    from resilient_mas_ros.nodes.stepping import fire_due_steps

    now = time.time_ns()
    due, later, finished = _Node(), _Node(), _Node()
    calls = []
    _deadline(due, now - 1, calls)
    _deadline(later, now + 50_000_000, calls)   # in 50 ms
    _deadline(finished, now - 1, calls)
    finished.done = 0
    wait = fire_due_steps([due, later, finished], 0.1)
    assert calls == [due], 'only the running node whose step was due was called'
    assert 0 < wait <= 0.05, wait
    assert fire_due_steps([], 0.1) == pytest.approx(0.1)   # nothing to fire: the longest wait
    # a node that ends in its step is not asked for its next one
    stops = _Node()
    _deadline(stops, now - 1, calls, then=lambda: setattr(stops, 'done', 0))
    assert fire_due_steps([stops], 0.1) == pytest.approx(0.1) and calls[-1] is stops


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_polled_inputs_are_not_served_by_the_executor_and_taken_in_order(ros_env, monkeypatch):
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Int64

    from resilient_mas_ros.nodes.lifecycle import make_executor
    from resilient_mas_ros.nodes.stepping import PollingNode

    for k, v in ros_env.items():
        monkeypatch.setenv(k, v)
    rclpy.init()
    try:
        node, pub_node = PollingNode('polling'), Node('publisher')
        got = []
        sub = node.polled.add(node.create_subscription(Int64, 'polled', got.append, 10),
                              got.append)
        served = []
        node.create_subscription(Int64, 'served', served.append, 10)
        pub = pub_node.create_publisher(Int64, 'polled', 10)
        pub2 = pub_node.create_publisher(Int64, 'served', 10)
        ex = make_executor()
        ex.add_node(node)
        ex.add_node(pub_node)
        deadline = time.monotonic() + 20
        while (pub.get_subscription_count() < 1 or pub2.get_subscription_count() < 1) and \
                time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 1, 'the polled subscription did not match in 20 s'
        assert sub in list(node._subscriptions) and sub not in list(node.subscriptions)
        assert node.unserved_subscriptions == [sub]   # what the intruder check adds
        for i in range(3):
            pub.publish(Int64(data=i))
            pub2.publish(Int64(data=i))
        deadline = time.monotonic() + 20
        while len(served) < 3 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert [m.data for m in served] == [0, 1, 2], 'the served subscription got ' \
            f'{[m.data for m in served]} in 20 s'
        assert got == [], 'the executor handed a polled sample to its callback'
        deadline = time.monotonic() + 20
        while len(got) < 3 and time.monotonic() < deadline:
            node.polled.take()
            time.sleep(0.01)
        assert [m.data for m in got] == [0, 1, 2]
        node.polled.take()
        assert len(got) == 3, 'a sample was handed over twice'
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()   # also the polled subscription: it is the node's own
        assert not list(node._subscriptions)
        pub_node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.ros
@pytest.mark.timeout(180)
@pytest.mark.parametrize('per_process', [1, 2])
@pytest.mark.realtime
def test_realtime_follower_ticks_come_at_their_slots(ros_env, tmp_path, per_process):
    """One follower per process: slot i; two (1-2, 3-4): the slot of the first, 1 and 3."""
    procs = Procs(ros_env, tmp_path / 'logs')
    ids = (1, 2, 3) if per_process > 1 else (1, 3)
    try:
        if per_process > 1:
            start_team(procs, 'config/paper_theorem4.yaml', 'realtime', 3.0,
                       per_process=per_process, trajectory_dir=tmp_path)
            names = ['followers_1-2', 'followers_3-4']
        else:
            start_team(procs, 'config/paper_theorem4.yaml', 'realtime', 3.0,
                       follower_extra={i: {'trajectory_file': str(tmp_path / f'follower_{i}.npz')}
                                       for i in ids})
            names = [f'follower_{i}' for i in range(1, 5)]
        codes = procs.wait(['leader'] + names, timeout=120)
    finally:
        procs.stop_all()
    assert set(codes.values()) == {0}, codes
    for i in ids:
        d = np.load(tmp_path / f'follower_{i}.npz')
        tick_ns, steps = d['tick_ns'].astype(np.int64), d['tick_steps'].astype(np.int64)
        start, dt = int(d['start_ns']), int(d['dt_ns'])
        K = len(d['x']) - 1
        slot = i if per_process == 1 else 1 + (i - 1) // 2 * 2
        phase = dt * slot // 5   # N = 4: slot dt / (N + 1)
        first = np.concatenate([[0], np.cumsum(steps)[:-1]])   # the first step of each tick
        early = tick_ns < start + first * dt + phase
        assert not early.any(), (f'follower {i}: {int(early.sum())} of {len(tick_ns)} ticks '
                                 f'came before their slot (phase {phase} ns)')
        due = np.minimum((tick_ns - start - phase) // dt + 1, K)   # a period late: 2 steps
        assert np.array_equal(np.cumsum(steps), due), f'follower {i}: a tick did other steps ' \
            'than were due'
        assert int(steps.sum()) == K
