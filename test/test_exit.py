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
        for name in nodes:
            procs.signal(name, sig)
        codes = procs.wait(list(nodes), timeout=30)
        for name, code in codes.items():
            log = procs.log(name)
            assert code == 0, f'{name} exited {code} on {sig.name}:\n{log[-2000:]}'
            assert 'Traceback' not in log, f'{name} printed a traceback:\n{log[-2000:]}'
    finally:
        procs.stop_all()
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)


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


def test_exit_guard_ends_a_hung_clean_up_with_the_status():
    """
    A hanging middleware teardown does not keep the process from exiting.

    If the middleware's teardown hangs after a run, the process still exits, with the run's status,
    and says why.
    """
    import subprocess
    import sys
    code = ('import time\nfrom resilient_mas_ros.nodes.node_support import exit_guard\n'
            'exit_guard(3, "hung", 0.2)\ntime.sleep(60)\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=30)
    assert res.returncode == 3, res.stderr
    assert '[hung] warning: shutting down the middleware took over 0.2 s' in res.stderr
