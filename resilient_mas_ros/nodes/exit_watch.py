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
A process whose work is done exits with its status even if the middleware's teardown hangs.

Why: Fast DDS 3.2 (the ``ros-fastdds`` wheel) can livelock when the last node of a process goes.
``rmw_fastrtps``'s ``destroy_participant`` calls ``DomainParticipant::set_listener(nullptr)``,
which waits, with the participant's mutex, until no discovery callback is running; its wait has
no end time (``steady_clock::max()``), which the wheel's C++ library turns into a time in the
past, so the wait does not sleep but spins on that mutex. A discovery thread inside a callback
(a peer removing its writers, as every peer does at the end of a run) needs the same mutex to
leave it, and on a busy machine it may not get it for minutes. The spinning call holds Python's
interpreter lock, so no Python thread can end the process (the native stacks seen are in the
docs/architecture.md, "A middleware teardown that hangs").

So the watchdog here needs no interpreter lock: libc's POSIX timers (``timer_create`` with
``SIGEV_THREAD``) call a C function in a thread of their own. On expiry they print a warning
(``puts``), the stacks of every Python thread (faulthandler, also lock-free), then end the
process with the run's status (``_exit``). Where libc has no such timers (not Linux), a Python
timer does the same but cannot act while the interpreter lock is held; faulthandler then ends
the process with status 1 five seconds later.
"""
import ctypes
import faulthandler
import sys
import threading

_SIGEV_THREAD = 2
_CLOCK_MONOTONIC = 1
STACKS_AFTER = 0.1   # s after the warning: the stacks of every thread
EXIT_AFTER = 0.5     # s after the warning: the process ends
_ARMED = set()       # guards not cancelled: their timers and message buffers stay alive


class _SigEvent(ctypes.Structure):
    """Linux's ``struct sigevent`` (64 bytes) for ``SIGEV_THREAD``."""

    _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                ('function', ctypes.c_void_p), ('attribute', ctypes.c_void_p),
                ('pad', ctypes.c_int * 8)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('interval', _TimeSpec), ('value', _TimeSpec)]


class CTimer:
    """
    A one-shot libc timer that calls ``function(arg)`` (a libc function) in a new C thread.

    ``arg`` is an int or a ctypes buffer (passed as its address, kept alive here).
    """

    def __init__(self, libc, function, arg):
        self._libc = libc
        self._arg = arg   # keeps a buffer alive as long as the timer may fire
        value = ctypes.addressof(arg) if isinstance(arg, ctypes.Array) else int(arg)
        sev = _SigEvent(value=value or None, notify=_SIGEV_THREAD,
                        function=ctypes.cast(function, ctypes.c_void_p).value)
        self._id = ctypes.c_void_p()
        if libc.timer_create(_CLOCK_MONOTONIC, ctypes.byref(sev), ctypes.byref(self._id)) != 0:
            raise OSError(ctypes.get_errno(), 'timer_create failed')

    def start(self, delay):
        """Fire once after ``delay`` s (0 disarms)."""
        sec = int(delay)
        spec = _ITimerSpec(value=_TimeSpec(sec, int(round((delay - sec) * 1e9))))
        if delay > 0 and spec.value.sec == 0 and spec.value.nsec == 0:
            spec.value.nsec = 1
        if self._libc.timer_settime(self._id, 0, ctypes.byref(spec), None) != 0:
            raise OSError(ctypes.get_errno(), 'timer_settime failed')

    def delete(self):
        if self._id is not None:
            self._libc.timer_delete(self._id)
            self._id = None


def _libc():
    """Return libc with the timer functions typed, or None where they are missing."""
    if not sys.platform.startswith('linux'):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.timer_create.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
        libc.timer_settime.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                                       ctypes.c_void_p]
        libc.timer_delete.argtypes = [ctypes.c_void_p]
        libc.setvbuf.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t]
        libc.puts, libc._exit   # noqa: B018 - both must exist
        return libc
    except (OSError, AttributeError):   # pragma: no cover - not glibc
        return None


class ExitGuard:
    """
    End the process with ``status`` if what follows takes more than ``limit`` s; see the module.

    ``rearm(limit)`` restarts the count (a new phase of the teardown); ``cancel()`` disarms.
    """

    def __init__(self, status, name, limit, what=None):
        self.status, self.name = int(status), name
        self.what = what or ("the middleware's teardown did not finish in {limit:g} s (the run's "
                             'work was done)')
        self._libc = _libc()
        self._timers = []
        self._py_timer = None
        if self._libc is not None:
            try:
                self._arm_native()
            except OSError:   # pragma: no cover - no timers for this process
                self.cancel()
                self._libc = None
        _ARMED.add(self)
        self.rearm(limit)

    def _message(self, limit):
        return (f'[{self.name}] warning: {self.what.format(limit=limit)}; exiting with status '
                f'{self.status} anyway; the stacks of every thread follow')

    def _arm_native(self):
        # C's stdout unbuffered, so that puts() reaches the log before _exit(); nothing of ours
        # writes through it (Python has its own buffers, ROS logs go to stderr)
        self._libc.setvbuf(ctypes.c_void_p.in_dll(self._libc, 'stdout'), None, 2, 0)
        self._buffer = ctypes.create_string_buffer(256)
        self._warn = CTimer(self._libc, self._libc.puts, self._buffer)
        self._exit = CTimer(self._libc, self._libc._exit, self.status & 0xff)
        self._timers = [self._warn, self._exit]

    def rearm(self, limit):
        """Start the count again: the process ends ``limit`` s from now unless cancelled."""
        sys.stdout.flush()
        sys.stderr.flush()
        if self._libc is not None:
            self._buffer.value = self._message(limit).encode()[:255]
            self._warn.start(limit)
            faulthandler.dump_traceback_later(limit + STACKS_AFTER)
            self._exit.start(limit + EXIT_AFTER)
            return
        if self._py_timer is not None:
            self._py_timer.cancel()

        def force():
            print(self._message(limit), file=sys.stderr, flush=True)
            sys.stdout.flush()
            import os
            os._exit(self.status)
        self._py_timer = threading.Timer(limit, force)
        self._py_timer.daemon = True
        self._py_timer.start()
        # a Python timer cannot run while a call holds the interpreter lock
        faulthandler.dump_traceback_later(limit + 5.0, exit=True)

    def cancel(self):
        for t in self._timers:
            t.start(0)
            t.delete()
        self._timers = []
        if self._py_timer is not None:
            self._py_timer.cancel()
        faulthandler.cancel_dump_traceback_later()
        _ARMED.discard(self)


def exit_guard(status, name, limit, what=None):
    """
    Return an :class:`ExitGuard`: the process ends with ``status`` in ``limit`` s.

    ``what``: what did not happen, for the warning (``{limit}`` is replaced); default: the
    middleware's teardown after the run.
    """
    return ExitGuard(status, name, limit, what)
