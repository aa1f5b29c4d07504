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

"""Integration tests of the distributed system: real processes talking over Fast DDS."""
import re
import signal
import time

import numpy as np
import pytest

from ros_procs import ROOT, start_team, wait_for_start, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]


def _sim(scenario, duration, protocol=None, dt=None, engine='batched'):
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(ROOT / scenario).with_overrides(duration=duration, protocol=protocol)
    return simulate(sc, design_for(sc), dt=dt, engine=engine)


def _assert_matches_in_process(f, i, ref, exact):
    """Follower i's trajectory file ``f``: <= 1e-9 from ``ref``, bit-identical to ``exact``."""
    for key, r in (('x', ref.x), ('xbar', ref.xbar), ('delta_s', ref.delta_s)):
        dev = np.abs(f[key] - r[i - 1]).max()
        assert dev <= 1e-9, f'follower {i} {key} deviates by {dev}'
    dev_u = np.abs(f['u'] - ref.u[i - 1, :-1]).max()
    assert dev_u <= 1e-9, f'follower {i} u deviates by {dev_u}'
    # the agent-by-agent engine does the very same float operations: bit-identical
    assert np.array_equal(f['x'], exact.x[i - 1]), f'follower {i} not bit-identical'


@pytest.mark.parametrize('scenario', ['config/paper_theorem3.yaml', 'config/paper_theorem1.yaml'])
def test_lockstep_equals_in_process_simulator(procs, tmp_path, scenario):
    """Leader + 4 followers + injector in lockstep reproduce the in-process run (<= 1e-9)."""
    duration = 1.0
    traj = {i: tmp_path / f'f{i}.npz' for i in range(1, 5)}
    start_team(procs, scenario, 'lockstep', duration,
               follower_extra={i: {'trajectory_file': str(traj[i])} for i in traj})
    codes = procs.wait(['leader'] + [f'follower_{i}' for i in traj], timeout=120)
    assert all(c == 0 for c in codes.values()), codes
    ref = _sim(scenario, duration)
    exact = _sim(scenario, duration, engine='agents')
    for i, path in traj.items():
        f = np.load(path)
        assert bool(f['completed'])
        assert f['x'].shape == ref.x[i - 1].shape
        _assert_matches_in_process(f, i, ref, exact)


def test_lockstep_16_followers_in_multi_node_processes_equals_in_process(procs, tmp_path):
    """
    16 follower nodes, four to a process, in lockstep reproduce the in-process run.

    scale_16 (a generated 4 x 4 grid, faults on a subset), <= 1e-9; bit-identical to the
    agents engine.
    """
    duration = 0.5
    start_team(procs, 'config/scale_16.yaml', 'lockstep', duration, per_process=4,
               trajectory_dir=tmp_path)
    groups = ['followers_1-4', 'followers_5-8', 'followers_9-12', 'followers_13-16']
    codes = procs.wait(['leader'] + groups, timeout=240)
    assert all(c == 0 for c in codes.values()), codes
    for g in groups:
        assert 'follower' in procs.log(g) and procs.log(g).count('finished 500 steps') == 4, \
            procs.log(g)[-2000:]
    ref = _sim('config/scale_16.yaml', duration)
    exact = _sim('config/scale_16.yaml', duration, engine='agents')
    assert np.any(ref.delta_s != 0) and np.any(ref.delta_s == 0)    # faults on a subset
    for i in range(1, 17):
        f = np.load(tmp_path / f'follower_{i}.npz')
        assert bool(f['completed']) and int(f['agent_id']) == i
        _assert_matches_in_process(f, i, ref, exact)


@pytest.mark.parametrize('mode,per_process', [('realtime', 1), ('lockstep', 1),
                                              ('lockstep', 2)],
                         ids=['realtime', 'lockstep', 'lockstep-2-per-process'])
@pytest.mark.realtime
def test_follower_subscribes_only_to_its_neighbors(procs, ros_env, mode, per_process):
    """
    Inspect the live ROS graph: each follower's subscriptions are exactly the allowed ones.

    Also when follower nodes share a process: each is still its own node.
    """
    import rclpy
    from rclpy.context import Context

    from resilient_mas_ros import topics
    from resilient_mas_ros.core.scenario import load_scenario

    # long enough that every node is still up while the graph is read (realtime at 20 Hz, not
    # the scenario's 100: the graph is the same, for a fifth of the CPU)
    duration = 20.0 if mode == 'realtime' else 60.0
    sc = start_team(procs, 'config/paper_theorem4.yaml', mode, duration, monitor=True,
                    per_process=per_process, rate=20.0 if mode == 'realtime' else None)
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('graph_inspector', context=ctx)
    try:
        def subs(i):
            try:
                return {name for name, _ in node.get_subscriber_names_and_types_by_node(
                    'follower', f'/follower_{i}')}
            except Exception:   # node not discovered yet
                return set()

        g = load_scenario(ROOT / 'config/paper_theorem4.yaml').graph
        for i in sc.graph.agent_ids:
            allowed = {topics.follower_topic(i, topics.FAULTS), topics.START,
                       topics.LOCKSTEP_WINDOW}
            for j in g.in_neighbors(i):
                allowed |= {topics.follower_topic(j, topics.SHARED),
                            topics.follower_topic(j, topics.READY)}
            if g.pin(i) > 0:
                allowed.add(topics.LEADER_STATE)
            if mode == 'realtime':
                allowed.discard(topics.LOCKSTEP_WINDOW)   # only lockstep has a window
            wait_until(lambda: subs(i) == allowed, 20,
                       f'follower {i} subscriptions to equal {sorted(allowed)} '
                       f'(last seen {sorted(subs(i))})')
            got = subs(i)
            assert not any('/eval/' in t for t in got), f'follower {i} reads ground truth: {got}'
            others = {topics.follower_topic(j, topics.SHARED) for j in g.agent_ids
                      if j not in g.in_neighbors(i)}
            assert not got & others, f'follower {i} listens to non-neighbors {got & others}'
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def test_protocol_mismatch_is_refused(procs):
    """A follower started with a different protocol than its neighbors stops with an error."""
    start_team(procs, 'config/paper_theorem4.yaml', 'lockstep', 1.0, leader=False,
               follower_extra={2: {'protocol': 'standard'}})
    codes = procs.wait(['follower_2', 'follower_3'], timeout=60)
    assert codes['follower_2'] != 0 and codes['follower_3'] != 0, codes
    log2, log3 = procs.log('follower_2'), procs.log('follower_3')
    assert 'follower 2 runs protocol standard but its in-neighbor follower 1 runs theorem4' \
        in log2, log2[-1500:]
    assert 'in-neighbor follower 2 runs standard' in log3, log3[-1500:]


def test_missing_follower_gives_clear_timeout(procs):
    """The leader names the follower that never showed up instead of hanging."""
    start_team(procs, 'config/paper_theorem4.yaml', 'lockstep', 1.0, followers=[1, 2, 3],
               extra={'start_timeout': 6.0})
    codes = procs.wait(['leader'], timeout=40)
    assert codes['leader'] != 0
    assert 'followers 4 did not announce themselves within 6 s' in procs.log('leader')


def test_dead_follower_mid_run_gives_clear_timeout(procs):
    """Killing a follower mid-lockstep makes its out-neighbor fail, naming it."""
    start_team(procs, 'config/paper_theorem4.yaml', 'lockstep', 30.0,
               extra={'step_timeout': 4.0})
    wait_for_start(procs, 40)
    time.sleep(1.0)
    procs.signal('follower_3', signal.SIGKILL)
    codes = procs.wait(['follower_4', 'leader'], timeout=40)
    assert codes['follower_4'] != 0 and codes['leader'] != 0
    log4 = procs.log('follower_4')
    assert 'data from follower 3; is it still running?' in log4, log4[-1500:]
    # the dead follower is named; its out-neighbor may be held at the same step with it
    assert re.search(r'no progress for 4 s: (follower \d, )*follower 3(, follower \d)* stuck '
                     r'after step', procs.log('leader')), procs.log('leader')[-1500:]


@pytest.mark.realtime
def test_realtime_on_sim_time_follows_clock(procs, tmp_path, ros_env):
    """use_sim_time: the run starts once /clock runs and steps on it (here 2x wall speed)."""
    import sys
    procs.start('clock', [sys.executable, str(ROOT / 'test' / 'helpers' / 'clock_pub.py'),
                          '2.0', '120'])
    traj = tmp_path / 'f2.npz'
    start_team(procs, 'config/paper_theorem4.yaml', 'realtime', 6.0, injector=False,
               extra={'use_sim_time': True, 'start_delay': 3.0},
               follower_extra={2: {'trajectory_file': str(traj)}})
    codes = procs.wait(['leader'] + [f'follower_{i}' for i in range(1, 5)], timeout=90)
    assert all(c == 0 for c in codes.values()), codes
    d = np.load(traj)
    assert bool(d['completed']) and d['x'].shape[0] == 601
    assert int(d['start_ns']) > 1000 * 10**9, 'the start did not come from /clock'
    # Everything below is exact (counts, stamps, orderings), never a wall-clock duration:
    # the clock readings of the ticks are /clock values (whole ms from 1000 s; a wall-clock
    # reading is not), the start was taken on that clock, and every tick did exactly the steps
    # that were due at its reading, so the run is paced by /clock and nothing else.
    tick_ns, steps = d['tick_ns'].astype(np.int64), d['tick_steps'].astype(np.int64)
    start, dt, K = int(d['start_ns']), int(d['dt_ns']), 600
    assert dt == 10_000_000
    assert start % 10**6 == 0, f'start {start} ns is not a /clock value'
    assert len(tick_ns) > 0 and np.all(tick_ns % 10**6 == 0), 'ticks read a clock not /clock'
    assert np.all(np.diff(tick_ns) > 0), 'tick clock readings do not increase'
    assert np.all(steps >= 1) and int(steps.sum()) == K, (int(steps.sum()), K)
    due = np.minimum((tick_ns - start) // dt + 1, K)
    assert np.array_equal(np.cumsum(steps), due), 'a tick did other steps than were due'
    assert tick_ns[-1] >= start + (K - 1) * dt
