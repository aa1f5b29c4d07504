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
The realtime knobs of a run process: SCHED_FIFO and the CPU wake-up latency.

Asked by the run nodes' ``sched_priority`` and ``cpu_dma_latency`` parameters;
held by :func:`.lifecycle.run_node` while the process runs.
"""
import os
import struct

from .run_params import RunError


class FifoScheduling:
    """
    The calling thread, and the threads it starts from now on, on ``SCHED_FIFO`` ``priority``.

    For a realtime run's executor: its timer thread and the thread that runs the callbacks then
    preempt everything of normal priority, as a control loop on a robot does (ros2_control runs
    its loop so). Fast DDS's threads, started before, keep the normal scheduler, so that nothing
    that may spin (the middleware; see exit_watch) runs above them. ``leave()`` puts the
    calling thread back on the normal scheduler (before the teardown).
    """

    def __init__(self, priority, name):
        self.priority = int(priority)
        if not self.priority:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except (PermissionError, AttributeError, OSError) as exc:
            raise RunError(f'{name}: sched_priority {self.priority} (SCHED_FIFO) refused: {exc}; '
                           'it needs root, CAP_SYS_NICE or an rtprio limit (ulimit -r '
                           f'{self.priority}); 0 runs on the normal scheduler') from None

    def leave(self):
        if self.priority:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            self.priority = 0


class CpuLatencyRequest:
    """
    Hold the kernel's CPU wake-up latency limit at ``us`` while the node runs (``us`` < 0: not).

    The PM QoS request of realtime Linux (``/dev/cpu_dma_latency``, held open as cyclictest
    does): no CPU enters an idle state that takes longer than ``us`` to leave; 0 keeps an idle
    CPU polling instead of halting. It holds for the whole machine while the file is open, and
    the kernel drops it when the process ends, however it ends. On a virtual machine a halted
    CPU comes back cold: measured here, a small piece of work right after a 10 ms sleep cost
    34-49 us against 6 us back to back, and 8-16 us with this request (docs/benchmarks.md).
    The cost: idle CPUs spin.
    """

    PATH = '/dev/cpu_dma_latency'

    def __init__(self, us, name):
        self.us = int(us)
        self._fd = None
        if self.us < 0:
            return
        try:
            self._fd = os.open(self.PATH, os.O_WRONLY)
            os.write(self._fd, struct.pack('i', self.us))
        except OSError as exc:
            self.release()
            raise RunError(f'{name}: cpu_dma_latency {self.us} refused: {exc} ({self.PATH} '
                           'is root-only); -1 leaves the idle states to the kernel') from None

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _run_params(nodes, mode=None):
    """Return the run parameters (``declare_run_parameters``) of the run nodes in ``nodes``."""
    return [n.p for n in nodes if isinstance(getattr(n, 'p', None), dict)
            and (mode is None or getattr(n, 'mode', None) == mode)]


def _cpu_latency(nodes):
    """Return the strictest ``cpu_dma_latency`` asked by the run nodes in ``nodes`` (-1: none)."""
    return min((p['cpu_dma_latency'] for p in _run_params(nodes)
                if p.get('cpu_dma_latency', -1) >= 0), default=-1)


def _realtime_priority(nodes):
    """Return the highest ``sched_priority`` of the realtime run nodes in ``nodes`` (0: none)."""
    return max((p.get('sched_priority', 0) for p in _run_params(nodes, 'realtime')), default=0)
