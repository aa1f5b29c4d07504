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
QoS people can read: a late ``ros2 topic echo`` reader gets live samples.

QoS people can read: a subscriber with the QoS `ros2 topic echo` picks (it adopts the publishers'
reliability and durability, depth 10), created in the middle of a realtime run, gets a live sample
first (one published after it subscribed, judged by step stamps against a reader that was there all
along) and no message-lost event, on every state stream of follower 1, the leader's and the index;
the latched /fault_injector/last_event gives a late reader the newest answer. The first sample's
age in wall time is measured by benchmarks/bench_echo.py (no wall-clock assertion here).
"""
import json
import subprocess
import sys

from echo_probe import echo_qos, EchoProbe
import pytest
from rclpy.qos import DurabilityPolicy
from resilient_mas_ros import topics
from resilient_mas_ros.nodes import qos
from ros_peer import Peer
from ros_procs import Procs, ROOT, start_team, wait_until
from std_msgs.msg import String

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]
RATE = 20.0       # Hz of the run's steps (the scenario's 100 costs five times the CPU)
INTO_RUN = 30     # steps the run is under way when the echo subscribes (1.5 s at 20 Hz)


@pytest.mark.realtime
def test_echo_gets_live_samples_and_loses_none(ros_env, tmp_path):
    procs = Procs(ros_env, tmp_path / 'logs')
    peer = Peer('echo_probe')
    node, spin = peer.node, peer.spin_some
    try:
        start = {}
        node.create_subscription(String, topics.START, lambda m: start.update(json.loads(m.data)),
                                 qos.LATCHED_QOS)
        # 20 s: the echo subscribes 1.5 s in, matching takes seconds under load and 50 samples of
        # the 10 Hz telemetry streams take 5 s more; a 10 s run ended first beside CPU burners
        start_team(procs, 'config/paper_theorem4.yaml', 'realtime', 20.0, monitor=True,
                   rate=RATE)
        wait_until(lambda: start, 90, 'the start signal', spin)
        streams = topics.run_streams([1]) + [topics.MONITOR_INDEX]
        probe = EchoProbe(node, streams, start['start_ns'], start['dt_ns'])
        wait_until(lambda: all(probe.latest.get(t, -1) >= INTO_RUN for t in streams), 60,
                   f'the reference reader to get step {INTO_RUN} on every one of {streams}',
                   spin)
        probe.attach()
        wait_until(lambda: all(len(probe.steps.get(t, ())) >= 50 for t in streams), 60,
                   f'50 echoed samples on each of {streams}', spin)
        assert set(probe.durability.values()) == {DurabilityPolicy.VOLATILE}, probe.durability
        assert probe.lost == {}, f'message-lost events: {probe.lost}'
        # with a transient-local history the first would be step 0 (or 1000 back)
        assert probe.stale_first() == {}, \
            f'first echoed step vs newest step before the echo subscribed: {probe.stale_first()}'
        for t, s in probe.steps.items():
            assert all(a < b for a, b in zip(s, s[1:])), f'{t}: steps out of order {s[:20]}'
        print('first sample age (ms, informative):',
              {t: round(a / 1e6, 1) for t, a in probe.first_age_ns.items()})

        # the answer to a command, for a reader that comes after it
        cmd = [sys.executable, '-m', 'resilient_mas_ros.cli', 'inject', 'set', '--agent', '2',
               '--channel', 'sensor', '--profile', 'bias', '--param', 'value=0.25']
        res = subprocess.run(cmd, env=ros_env, cwd=ROOT, capture_output=True, text=True,
                             timeout=60)
        assert res.returncode == 0, res.stdout + res.stderr
        answer = json.loads(res.stdout.strip().splitlines()[-1])
        got = []
        q = echo_qos(node, topics.INJECTOR_LAST_EVENT)
        assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL
        node.create_subscription(String, topics.INJECTOR_LAST_EVENT,
                                 lambda m: got.append(json.loads(m.data)), q)
        wait_until(lambda: got, 20, f'the latched {topics.INJECTOR_LAST_EVENT}', spin)
        assert got[0] == answer and got[0]['event'] == 'accepted'
        peer.close()   # before the team ends: ros_peer.Peer.close
        codes = procs.wait(['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)], 60)
        assert all(c == 0 for c in codes.values()), codes
    finally:
        peer.close()
        procs.stop_all()
