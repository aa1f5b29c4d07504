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
SIGINT and SIGTERM are the normal way to stop a node (ros2 launch, run_scenario.sh).

Every node shuts down cleanly and exits 0.
"""
import signal

import pytest
import rclpy
from rclpy.context import Context

from recording_helpers import recorder_cmd
from ros_procs import node_cmd, Procs, ROOT, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

SCENARIO = str(ROOT / 'config' / 'paper_theorem4.yaml')
NODES = {   # process name -> (node name, namespace, argv)
    'fault_injector': ('fault_injector', '/', node_cmd('fault_injector', {'scenario': SCENARIO})),
    'follower_1': ('follower', '/follower_1',
                   node_cmd('follower', {'scenario': SCENARIO, 'agent_id': 1},
                            ns='/follower_1')),
    'monitor': ('monitor', '/', node_cmd('monitor', {'scenario': SCENARIO})),
    'leader': ('leader', '/', node_cmd('leader', {'scenario': SCENARIO})),
}


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_every_node_exits_0_on_signal(ros_env, tmp_path, sig):
    nodes = dict(NODES, recorder=('recorder', '/', recorder_cmd(tmp_path / 'r.mcap')))
    procs = Procs(ros_env, tmp_path / 'logs')
    ctx = Context()
    rclpy.init(context=ctx)
    probe = rclpy.create_node('exit_probe', context=ctx)
    try:
        for name, (_, _, argv) in nodes.items():
            procs.start(name, argv)
        want = {(n, ns) for n, ns, _ in nodes.values()}

        def all_up():
            for name in nodes:
                assert procs.alive(name), f'{name} died before the signal:\n{procs.log(name)}'
            return want <= set(probe.get_node_names_and_namespaces())
        wait_until(all_up, 60, f'nodes {sorted(want)} on the ROS graph')
        # the probe leaves before the nodes do (ros_peer.Peer.close says why)
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)
        for name in nodes:
            procs.signal(name, sig)
        codes = procs.wait(list(nodes), timeout=30)
        for name, code in codes.items():
            log = procs.log(name)
            assert code == 0, f'{name} exited {code} on {sig.name}:\n{log[-2000:]}'
            assert 'Traceback' not in log, f'{name} printed a traceback:\n{log[-2000:]}'
    finally:
        if ctx.ok():   # not left yet
            probe.destroy_node()
            rclpy.try_shutdown(context=ctx)
        procs.stop_all()


def test_signal_as_the_run_ends_still_exits_0(ros_env, tmp_path):
    """
    What ros2 launch does when the monitor has scored the last step.

    SIGINT to every node, whatever it is doing then (finishing, waiting for acknowledgements,
    tearing down DDS). Every node still exits 0.
    """
    from ros_procs import start_team
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        start_team(procs, 'config/paper_theorem4.yaml', 'lockstep', 0.3, monitor=True)
        assert procs.wait(['monitor'], timeout=90) == {'monitor': 0}, procs.log('monitor')
        rest = [n for n in procs.p if n != 'monitor']
        for name in rest:
            procs.signal(name, signal.SIGINT)
        codes = procs.wait(rest, timeout=30)
        for name, code in codes.items():
            assert code == 0, f'{name} exited {code}:\n{procs.log(name)[-2000:]}'
    finally:
        procs.stop_all()


HUNG = r"""
import ctypes, sys, time
from resilient_mas_ros.nodes import exit_watch
if sys.argv[2] == 'python-timer':
    exit_watch._libc = lambda: None     # as where libc has no POSIX timers
exit_watch.exit_guard(3, 'hung', 0.3)
if sys.argv[1] == 'held':
    ctypes.PyDLL(None).sleep(20)        # a C call that holds the interpreter lock
else:
    time.sleep(20)
"""


def test_a_monitor_that_scored_nothing_exits_3(ros_env, tmp_path):
    """
    A realtime monitor given the leader's start, then no agent's data: no result, exit 3.

    Its run ends (1 s at 20 Hz, its grace after the end) with none of its steps scored, which is
    no result whatever the cause: it says so and exits 3, never 0.
    """
    import json
    import time

    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from ros_peer import Peer

    procs = Procs(ros_env, tmp_path / 'logs')
    peer = Peer('leader')   # the start signal's one accepted writer is /leader
    try:
        procs.start('monitor', node_cmd('monitor', {
            'scenario': SCENARIO, 'mode': 'realtime', 'duration': 1.0, 'realtime_rate': 20.0,
            'telemetry_rate': 0.0}))
        pub = peer.node.create_publisher(String, '/mas/start', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        peer.spin_until(lambda: pub.get_subscription_count() > 0, 60,
                        "the monitor's reader of the start signal", procs, ['monitor'])
        pub.publish(String(data=json.dumps({
            'start_ns': time.time_ns() + 10**9, 'dt_ns': 50_000_000, 'steps': 20,
            'mode': 'realtime', 'protocol': 'theorem4', 'num_followers': 4,
            'telemetry_every': 1})))
        deadline = time.monotonic() + 60
        while procs.alive('monitor') and time.monotonic() < deadline:
            peer.spin_some()
        code = procs.wait(['monitor'], 5)['monitor']
        log = procs.log('monitor')
        assert code == 3, (code, log[-3000:])
        assert 'scored none of the 20 steps of the run' in log, log[-3000:]
    finally:
        procs.stop_all()
        peer.close()


@pytest.mark.parametrize('how,timers', [('held', 'libc'), ('sleeping', 'libc'),
                                        ('sleeping', 'python-timer')])
def test_exit_guard_ends_a_hung_clean_up_with_the_status(how, timers):
    """
    A hanging middleware teardown does not keep the process from exiting.

    If the middleware's teardown hangs after a run, the process still exits, with the run's status,
    says why and prints where it was held; also when the hung call holds the interpreter lock, as
    Fast DDS's livelock does (exit_watch).
    """
    import subprocess
    import sys
    res = subprocess.run([sys.executable, '-c', HUNG, how, timers], capture_output=True,
                         text=True, timeout=30)
    assert res.returncode == 3, res
    out = res.stdout + res.stderr
    assert "[hung] warning: the middleware's teardown did not finish in 0.3 s" in out, res
    assert 'exiting with status 3 anyway' in out, res
    if timers == 'libc':
        assert 'Timeout (0:00:00.400000)!' in res.stderr, res.stderr
        assert f'line {8 if how == "held" else 10} in <module>' in res.stderr, res.stderr


def test_a_cancelled_exit_guard_leaves_the_process_alone():
    import subprocess
    import sys
    code = ('import time\nfrom resilient_mas_ros.nodes.exit_watch import exit_guard\n'
            'g = exit_guard(3, "hung", 0.2)\ng.rearm(0.3)\ng.cancel()\ntime.sleep(1.0)\n'
            'print("still here", flush=True)\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=30)
    assert (res.returncode, res.stdout, res.stderr) == (0, 'still here\n', ''), res
