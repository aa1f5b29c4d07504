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
A node process: its stall dump, and how a stop signal ends it.

A thread held away from its executor prints every thread's stack (real processes: faulthandler
prints from its own thread, so the process must be one of its own). SIGINT stops a node with
StopRequested, so the interpreter never turns a caught interrupt into death by SIGINT.
"""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from ros_procs import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


HELD = r"""
import sys, time
from resilient_mas_ros.nodes.lifecycle import StallDump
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
    code = ('import time\nfrom resilient_mas_ros.nodes.lifecycle import StallDump\n'
            'StallDump()\nStallDump.cancel()\nprint("ready", flush=True)\ntime.sleep(20)\n')
    errf = tmp_path / 'stderr'
    with open(errf, 'w') as err:
        proc = subprocess.Popen([sys.executable, '-c', code], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=err, text=True)
    try:
        assert proc.stdout.readline().strip() == 'ready'
        os.kill(proc.pid, signal.SIGUSR1)
        # the stack of the moment the signal came: on a loaded machine that can still be the
        # print of line 5 (the parent read its output before the child left that line)
        deadline = time.monotonic() + 10
        while 'in <module>' not in errf.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert re.search(r'File "<string>", line [56] in <module>', errf.read_text()), \
            f'no stack on stderr within 10 s of SIGUSR1: {errf.read_text()!r}'
        assert proc.poll() is None, 'SIGUSR1 ended the process'
    finally:
        proc.kill()
        proc.wait(timeout=10)


INTERRUPTED_IN_C = r"""
import ctypes, signal, sys
from resilient_mas_ros.nodes import lifecycle
# as started from a terminal (a background job of a shell without job control, such as a
# script's "cmd &", inherits SIGINT ignored, and Python then keeps it so)
signal.signal(signal.SIGINT, signal.default_int_handler)
if sys.argv[1] == 'stop_on_sigint':
    lifecycle.stop_on_sigint()
# SIGINT while a C extension runs Python code through PyRun_String (as rclpy's pybind11 module
# does); the exception ends that code, as a node's try/except would catch it
ctypes.pythonapi.PyRun_SimpleString(
    b"import os, signal; os.kill(os.getpid(), signal.SIGINT)\nfor _ in range(10**7): pass")
print('caught; exiting 0', flush=True)
sys.exit(0)
"""


@pytest.mark.parametrize('handler,status', [('default', -signal.SIGINT), ('stop_on_sigint', 0)])
def test_a_caught_interrupt_ends_the_process_with_its_status(handler, status, tmp_path):
    """
    The interpreter kills itself with SIGINT at exit after such an interrupt, not after a stop.

    Run with ``python -m`` as the nodes are (the interpreter checks its mark on that way out).
    """
    (tmp_path / 'interrupted_in_c.py').write_text(INTERRUPTED_IN_C)
    res = subprocess.run([sys.executable, '-m', 'interrupted_in_c', handler], cwd=tmp_path,
                         capture_output=True, text=True, timeout=30,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert 'caught; exiting 0' in res.stdout, res.stdout + res.stderr
    assert res.returncode == status, res.stdout + res.stderr


LATE_STOP = r"""
import signal, sys
import rclpy.node
from resilient_mas_ros.nodes import lifecycle

signal.signal(signal.SIGINT, signal.default_int_handler)   # as started from a terminal


class Done(rclpy.node.Node):
    def __init__(self):
        super().__init__('late_stop_probe')
        self.done = None
        self.create_timer(0.05, self.end_run)

    def end_run(self):
        self.done = 0


calls = []
real_cancel = lifecycle.StallDump.cancel


def cancel_then_sigint():
    real_cancel()
    calls.append(1)
    if len(calls) == 2:   # the clean-up's first step (the first call ends the spin loop)
        signal.raise_signal(signal.SIGINT)
        print('SIGINT handled in the clean-up', flush=True)


lifecycle.StallDump.cancel = staticmethod(cancel_then_sigint)
sys.exit(lifecycle.run_node(Done))
"""


def test_a_stop_signal_handled_during_the_clean_up_does_not_cut_it_short(ros_env, tmp_path):
    """
    SIGINT whose Python handler runs only once the node's clean-up has begun: exit 0, clean.

    (rclpy's own handler shuts the context down at once, so the spin loop can end by itself
    before the interpreter runs the Python handler: a monitor stopped with SIGINT exited 1 so, its
    StopRequested raised inside the clean-up.) Here the signal comes at the clean-up's first step.
    """
    res = subprocess.run([sys.executable, '-c', LATE_STOP], cwd=ROOT, capture_output=True,
                         text=True, timeout=60, env=ros_env)
    assert 'SIGINT handled in the clean-up' in res.stdout, res.stdout + res.stderr
    assert res.returncode == 0 and 'Traceback' not in res.stderr, res.stdout + res.stderr


HELD_AFTER_STOP = r"""
import ctypes, sys
import rclpy.node
from resilient_mas_ros.nodes import lifecycle

lifecycle.STOP_LIMIT = 2.0


class Held(rclpy.node.Node):
    def __init__(self):
        super().__init__('held_probe')
        self.done = None
        self.create_timer(0.05, lambda: print('spinning', flush=True))

    def finish(self):
        # a thread that keeps the interpreter lock and never gives it back (libc's sleep called
        # through PyDLL holds it), as the middleware's threads once did
        ctypes.PyDLL(None).sleep(120)


sys.exit(lifecycle.run_node(Held))
"""


def test_a_node_held_after_its_stop_signal_still_exits_with_its_status(ros_env):
    """
    SIGINT, then a hang with the interpreter lock held: the process still ends, status 0.

    Within STOP_LIMIT (2 s here) of the clean-up's start, saying so, by the native watchdog of
    exit_watch (no Python code can run while the lock is held); the signal armed it already.
    """
    proc = subprocess.Popen([sys.executable, '-c', HELD_AFTER_STOP], cwd=ROOT, env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'spinning', proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, out + err
    assert 'warning: the node did not finish its clean-up in 2 s; exiting with status 0 ' \
        'anyway' in out, out + err
