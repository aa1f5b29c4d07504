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
``sched_priority``: a realtime run's executor threads on SCHED_FIFO, the middleware's not.

Real processes: the scheduling policy of each thread is read from the kernel while they run.
"""
import os
import time

import pytest

from ros_procs import Procs, start_team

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


def test_a_refused_priority_is_a_clear_error(monkeypatch):
    from resilient_mas_ros.nodes import node_support

    def refuse(*_):
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(node_support.os, 'sched_setscheduler', refuse)
    with pytest.raises(node_support.RunError, match=r'follower_2: sched_priority 50 \(SCHED_FIFO'
                                                    r'\) refused: .*ulimit -r 50'):
        node_support.FifoScheduling(50, 'follower_2')
    assert node_support.FifoScheduling(0, 'follower_2').priority == 0   # 0: nothing asked


def test_a_priority_out_of_range_is_refused_at_start(ros_env, tmp_path):
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        start_team(procs, 'config/paper_theorem4.yaml', 'realtime', followers=[1],
                   injector=False, leader=False, extra={'sched_priority': 100})
        codes = procs.wait(['follower_1'], timeout=60)
    finally:
        procs.stop_all()
    assert codes['follower_1'] == 2, codes
    assert 'parameter "sched_priority" must be 0 (the normal scheduler) or a SCHED_FIFO ' \
        'priority 1-99, got 100' in procs.log('follower_1'), procs.log('follower_1')
