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
A run's step timer that goes silent is replaced; a node's thread that is held shows its stack.

The step timer: in-process, with the nodes' executor (an rclpy EventsExecutor) and a real
node clock; the silence is made by cancelling the timer underneath. The stack dump: a real
process (faulthandler prints from its own thread, so the process must be one of its own).
"""
import os
import signal
import subprocess
import sys
import time

import pytest

from ros_procs import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


def _spin_checking(ex, st, seconds):
    """Spin ``seconds`` s, calling ``st.check()`` every 0.1 s; returns the checks that replaced."""
    end, nxt, replaced = time.monotonic() + seconds, 0.0, []
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
        if time.monotonic() >= nxt:
            nxt = time.monotonic() + 0.1
            if st.check():
                replaced.append(time.monotonic())
    return replaced


@pytest.fixture
def spun_node(ros_env):
    """Return ``make(name, **kwargs)``: a node on the default context, in its own executor."""
    import rclpy

    from resilient_mas_ros.nodes import node_support as ns

    rclpy.init()
    made = []

    def make(name, **kwargs):
        node = rclpy.create_node(name, **kwargs)
        ex = ns.make_executor()
        ex.add_node(node)
        made.append((node, ex))
        return node, ex
    try:
        yield make
    finally:
        for node, ex in made:
            ex.shutdown(timeout_sec=1.0)
            node.destroy_node()
        rclpy.try_shutdown()


def test_a_silent_step_timer_is_replaced_and_the_due_steps_are_taken(spun_node):
    from resilient_mas_ros.nodes import node_support as ns

    node, ex = spun_node('step_timer_probe')
    calls = []
    st = ns.step_timer(node, 0.01, lambda: calls.append(time.monotonic()))
    # a timer that fires is left alone
    assert _spin_checking(ex, st, 1.5) == []
    assert st.fired >= 50 and len(calls) == st.fired, (st.fired, len(calls))
    # silenced underneath (as if the executor stopped dispatching it): replaced once, not
    # before STALL_S of silence, the callback called at once, and the new timer fires
    st.timer.cancel()
    silenced, n = time.monotonic(), len(calls)
    replaced = _spin_checking(ex, st, 0.3)
    assert replaced == [] and len(calls) == n, 'replaced before STALL_S of silence'
    replaced = _spin_checking(ex, st, 1.5)
    assert len(replaced) == 1 and st.replaced == 1, replaced
    assert replaced[0] - silenced >= ns.STALL_S, replaced[0] - silenced
    assert calls[n] <= replaced[0] and len(calls) > n + 1   # the due steps, in the check
    after = [t for t in calls if t > replaced[0]]
    assert len(after) >= 20, len(after)                     # the new timer fires
    assert not st.timer.is_canceled()


def test_a_step_timer_on_a_clock_that_stands_still_is_not_replaced(spun_node):
    """On sim time with no /clock the node clock stands at 0: silence there is no stall."""
    from rclpy.parameter import Parameter

    from resilient_mas_ros.nodes import node_support as ns

    node, ex = spun_node('step_timer_probe_sim', parameter_overrides=[
        Parameter('use_sim_time', Parameter.Type.BOOL, True)])
    st = ns.step_timer(node, 0.01, lambda: None)
    assert node.get_clock().now().nanoseconds == 0
    assert _spin_checking(ex, st, 1.5) == [] and st.fired == 0 and st.replaced == 0


HELD = r"""
import sys, time
from resilient_mas_ros.nodes.node_support import StallDump
dump = StallDump()
print('armed', flush=True)
if sys.argv[1] == 'held':
    time.sleep(3.5)          # the spin loop does not come back: held
else:
    for _ in range(35):      # the spin loop comes back every 0.1 s
        time.sleep(0.1)
        dump.arm()
    StallDump.cancel()
print('done', flush=True)
"""


@pytest.mark.parametrize('how', ['held', 'spinning'])
def test_a_held_node_thread_prints_every_stack(how):
    proc = subprocess.run([sys.executable, '-c', HELD, how], cwd=ROOT, capture_output=True,
                          text=True, timeout=30)
    assert proc.returncode == 0 and proc.stdout.split() == ['armed', 'done'], proc
    if how == 'held':
        assert 'Timeout (0:00:02)!' in proc.stderr, proc.stderr
        assert 'line 7 in <module>' in proc.stderr, proc.stderr    # where it is held
    else:
        assert proc.stderr == '', proc.stderr


def test_sigusr1_prints_every_stack_on_demand(tmp_path):
    code = ('import time\nfrom resilient_mas_ros.nodes.node_support import StallDump\n'
            'StallDump()\nStallDump.cancel()\nprint("ready", flush=True)\ntime.sleep(20)\n')
    errf = tmp_path / 'stderr'
    with open(errf, 'w') as err:
        proc = subprocess.Popen([sys.executable, '-c', code], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=err, text=True)
    try:
        assert proc.stdout.readline().strip() == 'ready'
        os.kill(proc.pid, signal.SIGUSR1)
        deadline = time.monotonic() + 10
        while 'line 6 in <module>' not in errf.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert 'line 6 in <module>' in errf.read_text(), \
            f'no stack on stderr within 10 s of SIGUSR1: {errf.read_text()!r}'
        assert proc.poll() is None, 'SIGUSR1 ended the process'
    finally:
        proc.kill()
        proc.wait(timeout=10)
