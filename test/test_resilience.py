"""Silent inputs in realtime (issue 8): real processes, a neighbor or the leader killed mid-run.

Nothing here asserts a wall-clock time: the liveness verdicts are judged at the steps' own
times (start + k dt), so the checks are on stamps, steps and the recorded states and inputs.
"""
import signal
import time

import numpy as np
import pytest

from ros_procs import Procs, ROOT, start_team, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]
SCENARIO = 'config/paper_theorem4.yaml'
DT = 10_000_000            # realtime step of the scenario (100 Hz), ns
STALE_AFTER = 10           # steps (the default)


@pytest.fixture
def procs(ros_env, tmp_path):
    p = Procs(ros_env, tmp_path / 'logs')
    yield p
    p.stop_all()


def _protocol(agent_id):
    from resilient_mas_ros.core.agents import FollowerAgent
    from resilient_mas_ros.core.design import design_for
    from resilient_mas_ros.core.scenario import load_scenario

    sc = load_scenario(ROOT / SCENARIO)
    return sc, FollowerAgent(sc, design_for(sc), agent_id, dt=DT * 1e-9).protocol


def _events(f, source):
    t = f['liveness_t_ns']
    return [(int(t[i]), str(f['liveness_kind'][i]), int(f['liveness_age_ns'][i]),
             int(f['liveness_last_ns'][i]))
            for i in range(len(t)) if str(f['liveness_source'][i]) == source]


def _run_and_kill(procs, tmp_path, victim, watched, duration=8.0, kill_after=3.0):
    traj = {i: tmp_path / f'f{i}.npz' for i in watched}
    start_team(procs, SCENARIO, 'realtime', duration,
               follower_extra={i: {'trajectory_file': str(p)} for i, p in traj.items()})
    wait_until(lambda: 'start' in procs.log('leader'), 60, 'the leader to start the run')
    time.sleep(1.0 + kill_after)   # start_delay 1 s, then into the run
    procs.signal(victim, signal.SIGKILL)
    codes = procs.wait([f'follower_{i}' for i in watched], timeout=duration + 60)
    assert all(c == 0 for c in codes.values()), (codes, {i: procs.log(f'follower_{i}')[-1500:]
                                                         for i in watched})
    return {i: np.load(p) for i, p in traj.items()}


def test_stale_neighbor_term_is_dropped_until_the_end(procs, tmp_path):
    """Follower 2 killed: its out-neighbor follower 3 finishes the run, declares it stale at
    the first step its last sample is more than stale_after steps old, and from that step on
    steps exactly as the protocol does with follower 2's term dropped."""
    f = _run_and_kill(procs, tmp_path, 'follower_2', [3])[3]
    start, K = int(f['start_ns']), 800
    assert bool(f['completed']) and f['x'].shape[0] == K + 1
    # on a loaded machine a neighbor may also fall behind for a moment before it is killed
    # (stale, then returned): the kill is the last transition, and it never returns
    ev = _events(f, 'follower 2')
    assert ev and ev[-1][1] == 'stale', ev
    assert [kind for _, kind, _, _ in ev] == ['stale', 'returned'] * (len(ev) // 2) + ['stale']
    t_stale, _, age, last = ev[-1]
    assert STALE_AFTER * DT < age <= (STALE_AFTER + 1) * DT, ev[-1]
    assert (t_stale - start) % DT == 0 and t_stale - last == age
    k_stale = (t_stale - start) // DT
    assert 100 < k_stale < K, k_stale     # killed mid-run, not before the start
    # every step k from 50 on (follower 2 heard by then): u[k] is the protocol's output with
    # follower 2's term out (nu = 0) exactly at the steps inside a stale period, and differs
    # from it at every other step (the term was in)
    dropped = set()
    for (ta, ka, _, _), nxt in zip(ev[::2], ev[1::2] + [(start + K * DT, 'end', 0, 0)]):
        dropped |= set(range((ta - start) // DT, (nxt[0] - start) // DT))
    assert set(range(k_stale, K)) <= dropped
    sc, proto = _protocol(3)
    assert proto.neighbor_ids == (2,) and not proto.needs_leader
    for k in range(50, K):
        proto.z = f['z'][k].copy()
        u = proto.step(f['xbar'][k], {2: proto.shared(f['xbar'][k])})
        if k in dropped:
            np.testing.assert_array_equal(u, f['u'][k], err_msg=f'step {k}: term not dropped')
        else:
            assert not np.array_equal(u, f['u'][k]), f'step {k}: term dropped while fresh'


def test_leader_loss_pinned_follower_on_model_tracking_bounded(procs, tmp_path):
    """The leader killed at t ~ 3 s of an 8 s run (an outage of about 5 s to the end): every
    follower finishes; the pinned follower 1 declares the leader stale after stale_after steps
    and steps with the model's x0, which is the leader's own trajectory to the bit; the team's
    tracking over the outage stays near the undisturbed run's."""
    from resilient_mas_ros.core.design import design_for
    from resilient_mas_ros.core.resilience import leader_state_at
    from resilient_mas_ros.core.simulator import simulate

    fs = _run_and_kill(procs, tmp_path, 'leader', [1, 2, 3, 4])
    f1 = fs[1]
    start, K = int(f1['start_ns']), 800
    ev = _events(f1, 'leader')
    assert ev and ev[-1][1] == 'stale', ev
    t_stale, _, age, last = ev[-1]
    assert STALE_AFTER * DT < age <= (STALE_AFTER + 1) * DT, ev[-1]
    k_stale = (t_stale - start) // DT
    assert 100 < k_stale < K - 200, k_stale
    assert int(f1['leader_model_steps']) >= K - k_stale
    sc, _ = _protocol(1)
    for k in range(k_stale, K, 37):
        assert np.array_equal(f1['leader'][k], leader_state_at(sc, DT * 1e-9, k)), k
    # the outage's tracking: index over [k_stale, K] against the in-process run's
    ref = simulate(sc.with_overrides(duration=8.0), design_for(sc), dt=DT * 1e-9)
    comps = list(sc.index_components)
    leader = ref.x0        # the leader's exact trajectory (the same ZOH steps)
    got = sum(np.abs(fs[i]['x'][k_stale:K + 1][:, comps] - leader[k_stale:K + 1][:, comps])
              .sum(axis=1) for i in fs).mean()
    want = sum(np.abs(ref.x[i - 1][k_stale:K + 1][:, comps] - leader[k_stale:K + 1][:, comps])
               .sum(axis=1) for i in fs).mean()
    print(f'index over the outage {got:.3f}, undisturbed in-process {want:.3f}')
    assert got <= 1.5 * want, f'index over the outage {got:.3f} vs {want:.3f} undisturbed'
