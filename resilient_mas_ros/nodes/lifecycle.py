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
A run node's life: spin until done, fail, linger, shut down.

:func:`run_node` is the one shutdown idiom of every node process: build, spin until
every node is done (or one failed), let reliable subscribers acknowledge the last
samples (:func:`linger`), tear down within bounds (:func:`.exit_watch.exit_guard`);
a thread held away from the executor prints every stack (:class:`StallDump`).
"""
import os
import signal
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .exit_watch import exit_guard
from .realtime_knobs import _cpu_latency, _realtime_priority, CpuLatencyRequest, FifoScheduling
from .stepping import fire_due_steps
from ..core.errors import ResilientMasError
from ..fastdds_profile import use_team_profile


FAIL_LINGER = 5.0   # s a failed run node stays up so that peers can still hear from it


# s a finished node waits at most for its reliable subscribers to acknowledge its last samples
# (it leaves as soon as they have): a recorder starved by a loaded machine (up to 18 s seen on
# 2 cores) lost the last samples of a run when this was 3 s
LINGER_MAX = 10.0


# s the middleware's teardown after a run may take before the process just exits with the run's
# status (it takes well under a second unless Fast DDS livelocks: exit_watch)
CLEANUP_LIMIT = 5.0


# s from a stop signal (SIGINT/SIGTERM) to the process's end, whatever holds it then: a leader
# stopped with SIGINT once never left the line after its StopRequested was caught, held by
# another thread that had the interpreter lock (the middleware's, as in exit_watch)
STOP_LIMIT = LINGER_MAX + CLEANUP_LIMIT


def fail_run(node, msg, status=3):
    """Stop a run node with an error: log it, print it on stderr, set ``node.done``."""
    if node.done is None:
        node.get_logger().error(msg)
        print(f'[{node.get_namespace().strip("/") or node.get_name()}] error: {msg}',
              file=sys.stderr, flush=True)
        node.done = status


def make_executor():
    """
    Return an EventsExecutor where available, else a SingleThreadedExecutor.

    Measured with ``benchmarks/bench_delivery.py`` (1 kHz, 2 cores): a timer tick costs
    78-114 us of CPU and a delivery from another process 152-158 us with the EventsExecutor,
    266-294 us and 298-338 us with the SingleThreadedExecutor (``--executor single``).
    """
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except ImportError:   # pragma: no cover - older rclpy
        return SingleThreadedExecutor()


def linger(node, timeout=LINGER_MAX, deadline=None):
    """
    Wait until every reliable subscriber acknowledged our last samples (or timeout).

    Without it a node that exits right after its last publish loses those samples. Nodes
    sharing a process share one ``deadline`` (time.monotonic() value), so K nodes do not take
    K timeouts. Returns the topics whose samples were not all acknowledged in time (a warning
    names them: a subscriber, a recorder say, may miss their last samples).
    """
    if deadline is None:
        deadline = time.monotonic() + timeout
    unacked = []
    for pub in list(node.publishers):
        try:   # in slices: a run that was stopped (SIGINT/SIGTERM) does not wait
            acked = False
            while not _STOP['requested'] and time.monotonic() < deadline:
                if pub.wait_for_all_acked(Duration(nanoseconds=100_000_000)):
                    acked = True
                    break
            if not acked and not _STOP['requested'] and pub.get_subscription_count():
                unacked.append(pub.topic_name)
        except Exception:   # noqa: BLE001 - best effort on the way out
            pass
    if unacked:
        print(f'[{node.get_name()}] warning: the last samples of {", ".join(unacked)} were '
              f'not acknowledged by every subscriber in {timeout:g} s: a subscriber (a recorder, '
              'say) may miss them', file=sys.stderr, flush=True)
    return unacked


STALL_DUMP_S = 2.0
"""A node's thread away from its executor this long (s) prints every thread's stack."""


class StallDump:
    """
    While a node spins: print every thread's stack if it is held :data:`STALL_DUMP_S` s.

    faulthandler's watchdog thread needs no interpreter lock, so it prints the stacks (on
    stderr, after a line ``Timeout (0:00:02)!``) also when a thread holds that lock in a call
    that does not return. Re-armed at most every 0.5 s from the spin loop (a thread start each
    time). ``kill -USR1 <pid>`` prints them on demand.
    """

    def __init__(self):
        import faulthandler

        self._fh = faulthandler
        self._armed = -1.0
        stacks_on_demand()
        self.arm()

    def arm(self):
        now = time.monotonic()
        if now - self._armed > 0.5:
            self._fh.dump_traceback_later(STALL_DUMP_S)
            self._armed = now

    @staticmethod
    def cancel():
        """Disarm (the teardown has its own watchdog, :func:`exit_guard`)."""
        import faulthandler
        faulthandler.cancel_dump_traceback_later()


def stacks_on_demand():
    """After this, ``kill -USR1 <pid>`` prints every thread's stack on stderr."""
    import faulthandler
    faulthandler.register(signal.SIGUSR1, all_threads=True)


def run_node(factory, args=None):
    """
    Return the one shutdown idiom: build, spin until done, clean up; exit status for main().

    ``factory()`` returns a node, or a list of nodes sharing this process and its executor
    (each with a ``done`` attribute: None while running, else an exit status, and an optional
    ``finish()`` called on the way out). The process runs until every node is done, or one
    failed (its status is the process's).
    """
    nodes = []
    status = 0
    ex = fifo = latency = None
    stop_guard = []

    def failed():
        return next((n.done for n in nodes if n.done), 0)

    def name():
        return nodes[0].get_name() if nodes else os.path.basename(sys.argv[0])

    def on_stop():
        # a stop signal: from now on the process ends within STOP_LIMIT s, with the status it
        # would have, even if a thread holding the interpreter lock hangs (exit_watch); the
        # clean-up, once it began, has its own guard
        if not stop_guard and not _STOP['exiting']:
            stop_guard.append(exit_guard(
                failed(), name(), STOP_LIMIT,
                what='the node did not stop within {limit:g} s of its stop signal'))

    _STOP['on_stop'] = on_stop
    stop_on_sigint()   # before init: rclpy's handler calls the one it found there
    stacks_on_demand()
    use_team_profile()
    try:
        rclpy.init(args=args)
    except StopRequested:   # stopped before it began
        return 0
    try:
        made = factory()
        nodes = list(made) if isinstance(made, (list, tuple)) else [made]
        # before the executor: its timer thread inherits the scheduling (realtime runs only)
        fifo = FifoScheduling(_realtime_priority(nodes), nodes[0].get_name())
        latency = CpuLatencyRequest(_cpu_latency(nodes), nodes[0].get_name())
        ex = make_executor()
        for node in nodes:
            node._step_deadlines = []   # the steps this loop fires (step_timer)
            ex.add_node(node)
        stall = StallDump()
        while rclpy.ok() and not failed() and any(n.done is None for n in nodes):
            ex.spin_once(timeout_sec=fire_due_steps(nodes, 0.1))
            stall.arm()
        stall.cancel()
        fifo.leave()
        status = failed()
        if status:
            # stay reachable a moment: peers still discovering us get our latched
            # announcements (e.g. the protocol that made us refuse) before we vanish
            end = time.monotonic() + FAIL_LINGER
            while rclpy.ok() and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.1)
    except (ResilientMasError, ParameterException) as exc:
        print(f'[{name()}] error: {exc}', file=sys.stderr, flush=True)
        status = 2
    except (StopRequested, KeyboardInterrupt, ExternalShutdownException):
        # SIGINT/SIGTERM is the normal way to stop a node (ros2 launch, run_scenario.sh):
        # a clean shutdown, exit 0, unless the run had already failed
        status = failed()
        _STOP['requested'] = True
    except Exception:   # noqa: BLE001 - a signal during start-up shuts the context down
        if rclpy.ok():
            raise
        status = 0   # whatever the constructor was doing failed because we were stopped
    finally:
        _STOP['exiting'] = True   # from here on a stop signal is only noted (raise_stop)
        StallDump.cancel()
        # however the run ended (by itself, a signal rclpy handled, a failure), the clean-up up
        # to the teardown's own guard below ends the process within STOP_LIMIT s with its status
        for g in stop_guard:
            g.cancel()
        # (an unexpected exception on its way out is a failure: status 1, as its traceback gives)
        stop_guard[:] = [exit_guard(1 if sys.exc_info()[0] is not None else status, name(),
                                    STOP_LIMIT,
                                    what='the node did not finish its clean-up in {limit:g} s')]
        if fifo is not None:
            fifo.leave()
        if latency is not None:
            latency.release()
        # the run is over (or stopped): a signal now (ros2 launch stops every node once the
        # run ends) must not cut the orderly exit short; it takes at most a few seconds
        ignore_stop_signals()
        for node in nodes:
            fin = getattr(node, 'finish', None)
            if fin is not None:
                fin()
        # unhook the executor from every entity before the nodes go: an EventsExecutor keeps
        # the middleware's new-message callbacks registered (and the handles in use) until it
        # is shut down, so without this they were torn down only when it was garbage collected,
        # after the context was gone (a follower died of SIGSEGV on its way out once)
        if ex is not None:
            try:
                ex.shutdown(timeout_sec=1.0)
            except Exception:   # noqa: BLE001 - best effort on the way out
                pass
        # the work is done; the middleware's teardown must not keep the process (Fast DDS can
        # livelock when the last node goes, holding the interpreter lock: exit_watch)
        for g in stop_guard:
            g.cancel()
        guard = exit_guard(status, name(), LINGER_MAX + CLEANUP_LIMIT)
        until = time.monotonic() + LINGER_MAX
        for node in nodes:
            linger(node, deadline=until)
        guard.rearm(CLEANUP_LIMIT)   # every sample is acknowledged (or said not to be)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        ignore_stop_signals()   # try_shutdown puts back the handlers from before init
        guard.cancel()
    return status


_STOP = {'requested': False, 'exiting': False, 'on_stop': None}


class StopRequested(BaseException):
    """SIGINT (or SIGTERM, where a node handles it itself) asked the process to stop."""


def raise_stop(signum, frame):
    """
    Signal handler: raise :class:`StopRequested` in the main thread.

    Once the process is on its way out (:func:`run_node`'s clean-up), the request is only noted.
    CPython runs a Python handler at its next check after the signal, not at once: rclpy's own
    handler had already shut the context down on a SIGINT (so the spin loop ended by itself) and
    this one ran only inside the clean-up, in ``signal.signal`` of :func:`ignore_stop_signals`
    (a monitor exited 1 so, once in a soak), cutting the orderly exit short.
    """
    _STOP['requested'] = True
    if _STOP['on_stop'] is not None:
        _STOP['on_stop']()
    if _STOP['exiting']:
        return
    raise StopRequested(signal.Signals(signum).name)


def stop_on_sigint():
    """
    Make SIGINT raise :class:`StopRequested` instead of ``KeyboardInterrupt``.

    A KeyboardInterrupt raised while a C extension runs Python code through ``PyRun_String``
    (rclpy's pybind11 module does) marks it unhandled for good in CPython: even when the node
    catches it and exits 0, the interpreter ends itself with SIGINT at exit (status -2, no
    traceback). A node stopped with Ctrl-C in its first second "died of SIGINT" that way in 4 of
    12 tries. An inherited ignored SIGINT stays ignored.
    """
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, raise_stop)


def ignore_stop_signals():
    """SIGINT and SIGTERM are ignored from here on (the process is on its way out)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
