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
Child processes that die with the process that started them, even when it is SIGKILLed.

``subprocess.Popen(..., preexec_fn=dies_with_this_process())``: in the child, before it runs,
the kernel is asked to send it SIGTERM when its parent dies (Linux ``PR_SET_PDEATHSIG``, kept
across ``exec`` -- a per-agent script that execs its node passes it on); a parent that died
before that is noticed at once. An orchestrator killed by an OOM kill, ``timeout -s KILL`` or a
cancelled CI job then leaves no node running, and a recorder finalizes its file as on any
SIGTERM. Elsewhere than Linux: no-op (None).
"""
import ctypes
import functools
import os
import signal
import sys

PR_SET_PDEATHSIG = 1   # linux/prctl.h
# loaded in the parent: the child, between fork and exec, must not import or load anything
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform == 'linux' else None


def die_with_parent(parent=None):
    """
    In the child, before it runs: SIGTERM it when the process that started it dies.

    ``parent``: the pid of the starting process; one that died before this call is noticed.
    """
    _LIBC.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if parent is not None and os.getppid() != parent:
        os.kill(os.getpid(), signal.SIGTERM)


def dies_with_this_process():
    """Return the ``preexec_fn`` that makes a child die with this process (None: not Linux)."""
    if _LIBC is None:
        return None
    return functools.partial(die_with_parent, os.getpid())


__all__ = ['die_with_parent', 'dies_with_this_process']
