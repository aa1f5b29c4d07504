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
When a node acts: watchdog timers, step timers and deadlines, polled inputs.

A realtime run steps on deadlines that :func:`.lifecycle.run_node`'s loop fires
(:func:`fire_due_steps`), and takes the inputs of a step when it steps
(:class:`PolledInputs`), not when the executor hands them over.
"""
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node


def watchdog_timer(node, period, callback):
    """
    Return a timer on the steady (wall) clock.

    Timeouts count wall seconds even on sim time, where a node-clock timer would never fire while
    /clock is silent.
    """
    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def step_timer(node, period, callback, next_ns=None):
    """
    Call ``callback()`` once per step of a run (``period`` s); returns the timer or deadline.

    A node that :func:`run_node` spins on the system clock (not sim time) and that says when its
    next step is due (``next_ns()``: ROS time in ns) gets a :class:`StepDeadline`: the spin loop
    itself waits until then and calls it, one wake-up of one thread per step. Otherwise a
    node-clock timer: rclpy's EventsExecutor wakes its timer thread, which wakes the executor's
    thread (``benchmarks/bench_delivery.py``: 78-114 us of CPU per tick at 1 kHz).

    rclpy's EventsExecutor looks up a timer callback's signature at every call (to hand a
    TimerInfo to a callback that takes one): about 8.6 us for a bound method, 1.5 us for a
    function that carries its signature. At 1 kHz in every run process that is worth the
    wrapper.
    """
    import inspect

    deadlines = node.__dict__.get('_step_deadlines')
    if next_ns is not None and deadlines is not None and \
            not node.get_clock().ros_time_is_active:
        deadline = StepDeadline(callback, next_ns)
        deadlines.append(deadline)
        return deadline

    def tick():
        callback()
    tick.__signature__ = inspect.Signature()
    return node.create_timer(period, tick)


class StepDeadline:
    """A step that :func:`run_node`'s loop calls when ROS time reaches ``next_ns()``."""

    __slots__ = ('callback', 'next_ns')

    def __init__(self, callback, next_ns):
        self.callback = callback
        self.next_ns = next_ns


def fire_due_steps(nodes, longest):
    """
    Call the :class:`StepDeadline` of every running node that is due; return the s to the next.

    ROS time here is the system clock (``time.time_ns()``, as rcl reads it; never sim time: see
    :func:`step_timer`). The wait returned is at most ``longest`` and never negative.
    """
    wait_ns = int(longest * 1e9)
    for node in nodes:
        if node.done is not None:
            continue
        for deadline in node._step_deadlines:
            gap = deadline.next_ns() - time.time_ns()
            if gap <= 0:
                deadline.callback()
                if node.done is not None:
                    break
                gap = deadline.next_ns() - time.time_ns()
            wait_ns = min(wait_ns, max(gap, 0))
    return wait_ns * 1e-9


class PolledInputs:
    """
    Subscriptions that no executor serves: their samples are taken when the node asks.

    For inputs of which only the newest samples matter when the node acts on them: a realtime
    follower's state inputs (the in-neighbors' shared vectors, the leader's state), taken at
    each step in the thread that steps instead of waking that thread once per arriving sample
    (a delivery from another process cost 104-124 us of the receiver's CPU through the
    EventsExecutor, ``benchmarks/bench_delivery.py``), and the injector's clock (the newest
    leader stamp, read when a command comes). The subscriptions are the node's own: the ROS
    graph shows them as any other, the node's intruder check watches them, and they are
    destroyed with the node. :class:`PollingNode` leaves them out of what its executor serves.
    """

    def __init__(self):
        self._subs = {}
        self._aside = []

    def add(self, sub, callback, info=False):
        """
        Poll ``sub`` from now on; ``take()`` hands its samples to ``callback(msg)``.

        With ``info``, to ``callback(msg, info)``: ``info`` is the sample's rclpy MessageInfo
        (source and reception times, the writer's sequence number).
        """
        self._subs[sub] = (callback, bool(info))
        return sub

    def set_aside(self, sub):
        """Serve ``sub`` neither by the executor nor by ``take()``: its owner takes its samples."""
        self._aside.append(sub)
        return sub

    @property
    def subscriptions(self):
        """Return the polled subscriptions."""
        return list(self._subs) + self._aside

    def served(self, subscriptions):
        """Return the ``subscriptions`` an executor should serve: all but the polled ones."""
        return (s for s in subscriptions if s not in self._subs and s not in self._aside)

    def take(self):
        """Hand every waiting sample to its callback, oldest first per subscription."""
        for sub, (callback, info) in self._subs.items():
            handle, mtype, raw = sub.handle, sub.msg_type, sub.raw
            with handle:
                while (got := handle.take_message(mtype, raw)) is not None:
                    if info:
                        callback(*got)
                    else:
                        callback(got[0])


class PollingNode(Node):
    """A node with :class:`PolledInputs` (``self.polled``), which its executor does not serve."""

    def __init__(self, *args, **kwargs):
        self.polled = PolledInputs()
        super().__init__(*args, **kwargs)

    @property
    def subscriptions(self):
        """Return the subscriptions an executor serves: all but the polled ones."""
        return self.polled.served(super().subscriptions)

    @property
    def unserved_subscriptions(self):
        """Return the polled subscriptions (the intruder check watches them too: graph_watch)."""
        return self.polled.subscriptions
