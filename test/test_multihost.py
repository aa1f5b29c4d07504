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
The team on three hosts: network namespaces on a bridge, the per-agent scripts with --network.

Needs root (skipped with the reason otherwise). Host 1 runs the fault injector, the monitor and
the leader, host 2 followers 1 and 2, host 3 followers 3 and 4. Discovery and data go over the
namespaces' links only (UDPv4, the shipped config/fastdds_network.xml). Figures over loss and
delay: benchmarks/bench_network.py.
"""
import json

import netns
import numpy as np
import pytest
from ros_procs import Procs, ROOT

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


@pytest.fixture
def hosts(tmp_path, ros_env):
    why = netns.unavailable()
    if why:
        pytest.skip(why)
    made = []

    def make(**kw):
        tb = netns.Testbed(3, logdir=tmp_path, **kw).__enter__()
        made.append(tb)
        return tb

    procs = Procs(ros_env, tmp_path / 'logs')
    yield make, procs
    procs.stop_all()
    for tb in made:
        tb.close()
    assert not [ln for ln in netns.list_namespaces() if ln.startswith(netns.PREFIX)
                and any(tb.prefix in ln for tb in made)], 'namespaces left behind'


def _sim(scenario, duration, dt=None):
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(ROOT / scenario).with_overrides(duration=duration)
    return simulate(sc, design_for(sc), dt=dt)


def _wait_all(procs, timeout):
    names = ['leader'] + [f'follower_{i}' for i in range(1, 5)]
    codes = procs.wait(names + ['monitor'], timeout=timeout)
    assert all(c == 0 for c in codes.values()), (codes, {n: procs.log(n)[-1500:]
                                                         for n, c in codes.items() if c})
    return codes


def test_lockstep_across_three_hosts_equals_in_process(hosts, ros_env, tmp_path):
    make, procs = hosts
    tb = make()
    scenario, duration = 'config/paper_theorem3.yaml', 1.0
    netns.start_team_on_hosts(tb, procs, ROOT / scenario, 'lockstep', duration,
                              ros_env['ROS_DOMAIN_ID'], tmp_path, trajectories=True)
    _wait_all(procs, 240)
    ref = _sim(scenario, duration)
    for i in range(1, 5):
        f = np.load(tmp_path / f'f{i}.npz')
        assert bool(f['completed']) and f['x'].shape == ref.x[i - 1].shape
        dev = np.abs(f['x'] - ref.x[i - 1]).max()
        assert dev <= 1e-9, f'follower {i} deviates by {dev} from the in-process run'
    # the data really crossed the hosts' links: follower 3 (host 3) reads follower 2 (host 2)
    assert 'in-neighbors [2]' in procs.log('follower_3'), procs.log('follower_3')[-800:]


@pytest.mark.realtime
def test_realtime_with_a_lossy_delayed_host_completes_with_bounded_tracking(
        hosts, ros_env, tmp_path):
    """Host 3's link drops 5 % of the frames each way and delays the rest by 20 ms."""
    make, procs = hosts
    tb = make(lossy={3: (0.05, 0.020)}, seed=8)
    scenario, duration = 'config/paper_theorem4.yaml', 12.0
    summary = netns.start_team_on_hosts(tb, procs, ROOT / scenario, 'realtime', duration,
                                        ros_env['ROS_DOMAIN_ID'], tmp_path)
    _wait_all(procs, 300)
    procs.stop_all()
    tb.close()
    stats = tb.link_stats(3)
    assert stats and stats['dropped'] > 0 and stats['forwarded'] > 1000, stats
    s = json.loads(summary.read_text())
    assert s['steps_scored'] == s['steps_expected'] == 1201, s
    ref = _sim(scenario, duration, dt=0.01).statistics()['index_mean_last_third']
    got = s['index_mean_last_third']
    assert np.isfinite(got) and got <= 1.5 * ref, \
        f'index over the last third {got:.3f} vs {ref:.3f} in-process: tracking not bounded'
