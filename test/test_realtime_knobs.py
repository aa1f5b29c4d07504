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
The realtime knobs of a run node, read back from the kernel while real processes run.

``sched_priority``: a realtime run's executor threads on SCHED_FIFO, the middleware's not (the
scheduling policy of each thread). ``cpu_dma_latency``: the node holds the kernel's CPU
wake-up latency request (``/dev/cpu_dma_latency``, the value the kernel applies) while it
runs, and the request ends with the process.
"""
import os
import struct
import time

import pytest

from ros_procs import Procs, start_team, wait_until

LATENCY = '/dev/cpu_dma_latency'

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def _policies(pid):
    """Return {thread name: set of policies} of a process's threads."""
    out = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/comm') as f:
                name = f.read().strip()
            out.setdefault(name, set()).add(os.sched_getscheduler(int(tid)))
        except (FileNotFoundError, ProcessLookupError):
            pass   # a thread that ended meanwhile
    return out


def _can_fifo():
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except (PermissionError, AttributeError, OSError):
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


@pytest.mark.skipif(not _can_fifo(), reason='SCHED_FIFO needs root, CAP_SYS_NICE or ulimit -r')
@pytest.mark.realtime
def test_realtime_run_executor_threads_on_fifo_middleware_threads_not(ros_env, tmp_path):
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        start_team(procs, 'config/paper_theorem4.yaml', 'realtime', 4.0,
                   extra={'sched_priority': 10})
        seen = {}
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and procs.alive('leader'):
            if ': start' in procs.log('leader'):
                for name in ('leader', 'follower_1'):
                    pid = procs.p[name][0].pid
                    if os.sched_getscheduler(pid) == os.SCHED_FIFO:
                        seen[name] = _policies(pid)
                if len(seen) == 2:
                    break
            time.sleep(0.2)
        assert len(seen) == 2, \
            f'within 90 s, only {sorted(seen)} had their main thread on SCHED_FIFO:\n' + \
            procs.log('leader')[-2000:]
        for name, pol in seen.items():
            dds = {t: p for t, p in pol.items() if t.startswith('dds.')}
            assert dds and all(p == {os.SCHED_OTHER} for p in dds.values()), (name, pol)
            assert os.sched_getparam(procs.p[name][0].pid).sched_priority == 10
        codes = procs.wait(['leader'] + [f'follower_{i}' for i in range(1, 5)], timeout=90)
        assert set(codes.values()) == {0}, codes
    finally:
        procs.stop_all()


@pytest.mark.parametrize('call,make,message', [
    ('sched_setscheduler', lambda ns: ns.FifoScheduling(50, 'follower_2'),
     r'follower_2: sched_priority 50 \(SCHED_FIFO\) refused: .*ulimit -r 50'),
    ('open', lambda ns: ns.CpuLatencyRequest(0, 'leader'),
     r'leader: cpu_dma_latency 0 refused: .*root-only.*-1 leaves'),
])
def test_a_refused_knob_is_a_clear_error(monkeypatch, call, make, message):
    from resilient_mas_ros.nodes import realtime_knobs, run_params

    def refuse(*_):
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(realtime_knobs.os, call, refuse)
    with pytest.raises(run_params.RunError, match=message):
        make(realtime_knobs)
    # nothing asked: nothing done
    assert realtime_knobs.FifoScheduling(0, 'follower_2').priority == 0
    assert realtime_knobs.CpuLatencyRequest(-1, 'leader')._fd is None


@pytest.mark.parametrize('param,value,message', [
    ('sched_priority', 100, 'must be within [0, 99]: Invalid parameter value (100)'),
    ('cpu_dma_latency', -5, 'must be within [-1, 2147483647]: Invalid parameter value (-5)'),
])
def test_a_knob_out_of_range_is_refused_at_start(ros_env, tmp_path, param, value, message):
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        start_team(procs, 'config/paper_theorem4.yaml', 'realtime', followers=[1],
                   injector=False, leader=False, extra={param: value})
        codes = procs.wait(['follower_1'], timeout=60)
    finally:
        procs.stop_all()
    assert codes['follower_1'] == 2, codes
    log = procs.log('follower_1')
    assert f'error: parameter "{param}" (' in log and message in log, log


def _latency_limit():
    """Return the kernel's CPU wake-up latency limit now (us); reading it adds no constraint."""
    with open(LATENCY, 'rb') as f:
        return struct.unpack('i', f.read(4))[0]


def _holds(pid, path):
    """Tell whether process ``pid`` has ``path`` open."""
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            if os.readlink(f'/proc/{pid}/fd/{fd}') == path:
                return True
        except FileNotFoundError:
            pass   # closed meanwhile
    return False


@pytest.mark.skipif(not os.access(LATENCY, os.W_OK),
                    reason=f'{LATENCY} is root-only (the request needs root)')
@pytest.mark.realtime
def test_cpu_dma_latency_is_held_while_the_node_runs_and_ends_with_it(ros_env, tmp_path):
    before = _latency_limit()
    assert before > 0, f'another process already holds {LATENCY} at {before} us'
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        # a follower alone waits for its start: it runs, holding the request, until stopped
        start_team(procs, 'config/paper_theorem4.yaml', 'realtime', followers=[1],
                   injector=False, leader=False, extra={'cpu_dma_latency': 0})
        pid = procs.p['follower_1'][0].pid
        wait_until(lambda: not procs.alive('follower_1') or _holds(pid, LATENCY), 60,
                   f'follower_1 to open {LATENCY}')
        assert procs.alive('follower_1'), procs.log('follower_1')
        assert _latency_limit() == 0
    finally:
        procs.stop_all()
    wait_until(lambda: _latency_limit() == before, 10,
               f'the latency limit to go back to {before} us after follower_1 ended')
