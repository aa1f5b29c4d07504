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
Silent inputs in realtime: real processes, a neighbor or the leader killed mid-run.

Nothing here asserts a wall-clock time: the liveness verdicts are judged at the steps' own
times (start + k dt), so the checks are on stamps, steps and the recorded states and inputs.
"""
import json
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from ros_procs import ROOT, start_team, wait_for_start, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.realtime, pytest.mark.timeout(300)]
SCENARIO = 'config/paper_theorem4.yaml'
# The realtime teams step at 50 Hz, not the scenario's 100 Hz: what is checked here (liveness,
# restarts, outages) is counted in steps, and half the steps are half the CPU of a suite whose
# wall time is the CPU it needs; the scenario's Theorem 4 loop is as stable at 50 Hz (index over
# the last third 3.4296 in-process, against 3.4298 at 100 Hz; at 20 Hz it diverges)
RATE = 50                  # Hz
DT = 1_000_000_000 // RATE  # the realtime step, ns
DT_S = DT * 1e-9
STALE_AFTER = 10           # steps (the default)


def steps(t_s):
    """Return the number of realtime steps in ``t_s`` seconds."""
    return round(t_s * RATE)


def _protocol(agent_id):
    from resilient_mas_ros.core.agents import FollowerAgent
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario

    sc = load_scenario(ROOT / SCENARIO)
    return sc, FollowerAgent(sc, design_for(sc), agent_id, dt=DT_S).protocol


def leader_trajectory(sc, K):
    """x0[0..K] (K+1, n) of an uninterrupted leader at the realtime step."""
    from resilient_mas_ros.core.agents import LeaderAgent

    leader = LeaderAgent(sc, dt=DT_S)
    xs = [leader.x.copy()]
    for _ in range(K):
        leader.advance()
        xs.append(leader.x.copy())
    return np.array(xs)


def _events(f, source):
    t = f['liveness_t_ns']
    return [(int(t[i]), str(f['liveness_kind'][i]), int(f['liveness_age_ns'][i]),
             int(f['liveness_last_ns'][i]))
            for i in range(len(t)) if str(f['liveness_source'][i]) == source]


def _run_and_kill(procs, tmp_path, victim, watched, duration=8.0, kill_after=3.0,
                  monitor=False):
    """Start a realtime team and SIGKILL ``victim`` ``kill_after`` s into the run."""
    traj = {i: tmp_path / f'f{i}.npz' for i in watched}
    start_team(procs, SCENARIO, 'realtime', duration, monitor=monitor, rate=RATE,
               follower_extra={i: {'trajectory_file': str(p)} for i, p in traj.items()})
    start_ns = wait_for_start(procs, 60)
    # the run's clock is the wall clock from start_ns (the leader's start_delay comes first)
    time.sleep(max(0.0, (start_ns - time.time_ns()) * 1e-9 + kill_after))
    procs.signal(victim, signal.SIGKILL)
    codes = procs.wait([f'follower_{i}' for i in watched], timeout=duration + 60)
    assert all(c == 0 for c in codes.values()), (codes, {i: procs.log(f'follower_{i}')[-1500:]
                                                         for i in watched})
    return {i: np.load(p) for i, p in traj.items()}


def test_stale_neighbor_term_is_dropped_until_the_end(procs, tmp_path):
    """
    Follower 2 killed: its out-neighbor finishes the run without its term.

    Follower 2 killed: its out-neighbor follower 3 finishes the run, declares it stale at the first
    step its last sample is more than stale_after steps old, and from that step on steps exactly as
    the protocol does with follower 2's term dropped.
    """
    f = _run_and_kill(procs, tmp_path, 'follower_2', [3])[3]
    start, K = int(f['start_ns']), steps(8.0)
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
    assert steps(1.0) < k_stale < K, k_stale     # killed mid-run, not before the start
    # every step k from t = 0.5 s on (follower 2 heard by then): u[k] is the protocol's output with
    # follower 2's term out (nu = 0) exactly at the steps inside a stale period, and differs
    # from it at every other step (the term was in)
    dropped = set()
    for (ta, ka, _, _), nxt in zip(ev[::2], ev[1::2] + [(start + K * DT, 'end', 0, 0)]):
        dropped |= set(range((ta - start) // DT, (nxt[0] - start) // DT))
    assert set(range(k_stale, K)) <= dropped
    sc, proto = _protocol(3)
    assert proto.neighbor_ids == (2,) and not proto.needs_leader
    for k in range(steps(0.5), K):
        proto.z = f['z'][k].copy()
        u = proto.step(f['xbar'][k], {2: proto.shared(f['xbar'][k])})
        if k in dropped:
            np.testing.assert_array_equal(u, f['u'][k], err_msg=f'step {k}: term not dropped')
        else:
            assert not np.array_equal(u, f['u'][k]), f'step {k}: term dropped while fresh'


def test_leader_loss_pinned_follower_on_model_tracking_bounded(procs, tmp_path):
    """
    The leader killed at t ~ 3 s of an 8 s run (an outage of about 5 s to the end).

    Every follower finishes; the pinned follower 1 declares the leader stale after stale_after
    steps and steps with the model's x0, which is the leader's own trajectory to the bit; the
    team's tracking over the outage stays near the undisturbed run's.
    """
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.resilience import leader_state_at
    from resilient_mas_ros.core.simulator import simulate

    fs = _run_and_kill(procs, tmp_path, 'leader', [1, 2, 3, 4], monitor=True)
    # the monitor scores the run up to the loss and closes the rest as an outage to the end
    # (it does not wait for a leader that never returns, nor fail)
    assert procs.wait(['monitor'], timeout=60) == {'monitor': 0}, procs.log('monitor')[-2000:]
    line = [ln for ln in procs.log('monitor').splitlines() if ln.startswith('MONITOR_SUMMARY')]
    outages = json.loads(line[-1].split(' ', 1)[1])['outages']
    assert outages and outages[-1]['missing'] == ['leader'] and outages[-1]['to_the_end'], \
        outages
    f1 = fs[1]
    start, K = int(f1['start_ns']), steps(8.0)
    ev = _events(f1, 'leader')
    assert ev and ev[-1][1] == 'stale', ev
    t_stale, _, age, last = ev[-1]
    assert STALE_AFTER * DT < age <= (STALE_AFTER + 1) * DT, ev[-1]
    k_stale = (t_stale - start) // DT
    assert steps(1.0) < k_stale < K - steps(2.0), (k_stale, procs.log('leader')[-3000:])
    assert int(f1['leader_model_steps']) >= K - k_stale
    sc, _ = _protocol(1)
    for k in range(k_stale, K, 37):
        assert np.array_equal(f1['leader'][k], leader_state_at(sc, DT_S, k)), k
    # the outage's tracking: index over [k_stale, K] against the in-process run's
    ref = simulate(sc.with_overrides(duration=8.0), design_for(sc), dt=DT_S)
    comps = list(sc.index_components)
    leader = ref.x0        # the leader's exact trajectory (the same ZOH steps)
    got = sum(np.abs(fs[i]['x'][k_stale:K + 1][:, comps] - leader[k_stale:K + 1][:, comps])
              .sum(axis=1) for i in fs).mean()
    want = sum(np.abs(ref.x[i - 1][k_stale:K + 1][:, comps] - leader[k_stale:K + 1][:, comps])
               .sum(axis=1) for i in fs).mean()
    print(f'index over the outage {got:.3f}, undisturbed in-process {want:.3f}')
    assert got <= 1.5 * want, f'index over the outage {got:.3f} vs {want:.3f} undisturbed'


def test_follower_sigkill_and_restart_resumes_its_plant(procs, tmp_path):
    """
    Follower 3 SIGKILLed and restarted: it resumes its plant and protocol.

    Follower 3 SIGKILLed at t = 10 s of a 45 s realtime run and back at t = 15 s (its new process
    is started beforehand with resume_at:=15, so the machine's process start-up time, many seconds
    under load, does not lengthen the outage; nobody else restarts): the run completes; its plant
    continues from the last state it published, advanced open-loop over the outage (exactly), not
    from the initial state, and its protocol from its last published estimates. The index over the
    last third: the policy costs at most 10 % against the undisturbed run (both in-process, for the
    very outage the distributed run had: exact, free of the realtime noise of a loaded machine,
    which moves two undisturbed realtime runs by 15 % and more); the distributed run's own index
    is only required finite (3.27 to 4.28 seen under different loads, against 3.430 in-process,
    and worse beside CPU burners: a load figure, not a test). A third process of follower 3,
    started while the new one runs, refuses to take over (exit 3, saying why) and the run goes
    on.
    """
    from ros_procs import node_cmd
    from resilient_mas_ros.core.agents import FollowerAgent
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.resilience import advance_open_loop

    # 45 s: after the takeover at 15 s, a third process must still start, see the new one publish
    # and give up (takeover_timeout) before the run ends; beside two CPU burners its start-up
    # alone took over 10 s, so a 30 s run ended first
    duration = 45.0
    K = steps(duration)
    sc, _ = _protocol(3)
    comps, lo = list(sc.index_components), steps(30.0)
    x0 = leader_trajectory(sc, K)[lo:][:, comps]

    def index_last_third(fs):
        return sum(np.abs(f['x'][lo - int(f['k_first']):][:, comps] - x0).sum(axis=1)
                   for f in fs.values()).mean()

    traj = {i: tmp_path / f'f{i}.npz' for i in range(1, 5)}
    store = tmp_path / 'plant_3.json'
    extra = {i: {'trajectory_file': str(p)} for i, p in traj.items()}
    extra[3]['plant_state_file'] = str(store)
    start_team(procs, SCENARIO, 'realtime', duration, follower_extra=extra, monitor=True,
               rate=RATE)
    wait_for_start(procs, 60)
    params = {'scenario': str(ROOT / SCENARIO), 'mode': 'realtime', 'duration': duration,
              'realtime_rate': float(RATE), 'agent_id': 3, 'use_injector': True,
              'trajectory_file': str(traj[3]),
              'plant_state_file': str(store), 'resume_at': 15.0}
    procs.start('follower_3b', node_cmd('follower', params, ns='/follower_3'))

    def step_saved():
        try:
            return json.loads(store.read_text())['k']
        except (OSError, ValueError, KeyError):
            return -1
    wait_until(lambda: step_saved() >= steps(10.0), 60, 'follower 3 to reach t = 10 s')
    procs.signal('follower_3', signal.SIGKILL)
    procs.wait(['follower_3'], timeout=10)
    saved = json.loads(store.read_text())      # what it last published, as it died
    # a third process of follower 3, started (by mistake) while the new one runs: it must not
    # take over the plant while another process publishes follower 3's shared vector
    wait_until(lambda: 'restarted into the running run' in procs.log('follower_3b'), 60,
               'the new process of follower 3 to take over')
    third = {k: v for k, v in params.items() if k != 'trajectory_file'}
    third.update(resume_at=1.0, takeover_timeout=4.0)
    third_started_ns = time.time_ns()      # realtime: the run's clock is this clock
    procs.start('follower_3c', node_cmd('follower', third, ns='/follower_3'))
    refused = 'did not take over its plant within 4 s of its comeback: another process still ' \
        'publishes its shared vector'
    try:
        wait_until(lambda: refused in procs.log('follower_3c'), 60,
                   'the third process of follower 3 to refuse the takeover')
    except AssertionError as exc:   # say what it did instead
        raise AssertionError(f"{exc}; its log ends:\n{procs.log('follower_3c')[-2500:]}\n"
                             f"the new process's:\n{procs.log('follower_3b')[-1500:]}") from None
    assert procs.alive('follower_3b') and json.loads(store.read_text())['k'] < K
    names = ['follower_1', 'follower_2', 'follower_4', 'follower_3b', 'leader', 'monitor']
    codes = procs.wait(names, timeout=duration + 60)
    assert all(c == 0 for c in codes.values()), (codes, procs.log('follower_3b')[-2000:])
    assert procs.wait(['follower_3c'], timeout=60) == {'follower_3c': 3}
    assert 'not taking over its plant yet: another process still publishes' in \
        procs.log('follower_3c')
    fs = {i: np.load(p) for i, p in traj.items()}
    f3 = fs[3]
    k0, k_saved = int(f3['k_first']), saved['k']
    assert int(f3['start_ns']) == saved['start_ns']
    # back at t = 15 s (resume_at), or later when the machine starves the new process at that
    # moment (soak beside two CPU burners: step 1592 once, in a repetition 30 % slower than the
    # others); never earlier, and everything below is checked from the step it came back at
    assert k0 >= steps(15.0) and steps(10.0) <= k_saved <= steps(11.0), (k_saved, k0)
    assert f3['x'].shape[0] == K + 1 - k0 and bool(f3['completed'])
    agent = FollowerAgent(sc, design_for(sc), 3, dt=DT_S)
    want = advance_open_loop(sc.plant, DT_S, np.array(saved['x']), k_saved, k0,
                             agent.actuator)
    np.testing.assert_array_equal(f3['x'][0], want)
    np.testing.assert_array_equal(f3['z'][0], saved['z'])   # protocol from its last estimates
    # the monitor scored the run around the outage and names it with its times
    line = [ln for ln in procs.log('monitor').splitlines() if ln.startswith('MONITOR_SUMMARY')]
    summary = json.loads(line[-1].split(' ', 1)[1])
    # the store is written just after the step's samples are published: the outage starts at
    # the step after the saved one, or (killed between the publish and the save) one later
    got = [(o['missing'], round(o['from_s'] / DT_S), round(o['to_s'] / DT_S))
           for o in summary['outages']]
    # (seen once, in a soak repetition beside more load than the soak's: 43 more gaps of
    # follower 3 of 0.01-0.1 s from t = 28.45 s on; the message says when the third process
    # started and what the monitor and the processes of follower 3 logged, to find the cause)
    assert len(got) == 1 and got[0][0] == ['follower 3'] and got[0][2] == k0 and \
        got[0][1] in (k_saved + 1, k_saved + 2), (
            summary['outages'][:12], len(got), k_saved, k0,
            f'third process started at t = {(third_started_ns - saved["start_ns"]) * 1e-9:.2f} s',
            [ln for ln in procs.log('monitor').splitlines() if 'no data from' in ln][:12],
            procs.log('follower_3c')[-2000:], procs.log('follower_3b')[-2000:])
    assert summary['steps_scored'] == K + 1 - (k0 - got[0][1])
    init = np.asarray(sc.followers_x0[2])
    assert np.abs(f3['x'][0] - init).max() > 0.1, 'the plant went back to its initial state'
    got = index_last_third(fs)
    undisturbed = _in_process_outage(sc, K, None, None)
    policy = _in_process_outage(sc, K, k_saved, k0, victim=3)
    print(f'outage {(k0 - k_saved) * DT_S:.2f} s from step {k_saved}: index over the last '
          f'third {got:.3f} distributed; in-process {policy:.3f} with this outage, '
          f'{undisturbed:.3f} undisturbed')
    assert abs(policy - undisturbed) <= 0.10 * undisturbed, (policy, undisturbed)
    # (the distributed run's own index depends on how loaded the machine is: a realtime team
    # that misses periods tracks worse; it is a benchmark figure, not a test)
    assert np.isfinite(got), got


def _in_process_outage(sc, K, k_kill, k_back, victim=None):
    """
    Return the in-process index of the outage run of follower ``victim``.

    Index over the last third of the team stepped in-process at the realtime step, with the victim
    down over [k_kill, k_back) and resumed as the node does (plant advanced open-loop, protocol
    state of step k_kill); its out-neighbors drop its term meanwhile.
    """
    from resilient_mas_ros.core.agents import FollowerAgent, LeaderAgent
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.resilience import advance_open_loop

    d, dt = design_for(sc), DT_S
    leader = LeaderAgent(sc, dt=dt)
    fs = {i: FollowerAgent(sc, d, i, dt=dt) for i in range(1, 5)}
    comps, idx, saved = list(sc.index_components), [], None
    for k in range(K + 1):
        for f in fs.values():
            f.measure(k)
        if k == k_back:
            new = FollowerAgent(sc, d, victim, dt=dt)
            new.plant.x = advance_open_loop(sc.plant, dt, saved[0], k_kill, k_back,
                                            new.actuator)
            new.protocol.z = saved[1]
            new.measure(k)
            fs[victim] = new
        idx.append(sum(np.abs(f.plant.x[comps] - leader.x[comps]).sum() for f in fs.values()))
        if k == K:
            break
        if k == k_kill:
            saved = (fs[victim].plant.x.copy(), fs[victim].protocol.z.copy())
        down = k_kill is not None and k_kill <= k < k_back
        s = {i: f.shared() for i, f in fs.items()}
        for i, f in fs.items():
            if down and i == victim:
                continue
            p = f.protocol
            f.advance(k, {j: s[i] if down and j == victim else s[j] for j in p.neighbor_ids},
                      leader.x if p.needs_leader else None)
        leader.advance()
    return float(np.mean(idx[2 * K // 3:]))


def test_leader_sigkill_and_restart_resumes_x0(procs, tmp_path):
    """
    The leader SIGKILLed at t ~ 4 s of a 20 s realtime run and started again at once.

    It resumes the run (from a follower's announcement of the start; its own latched start died
    with it) at the current step; every x0 the pinned follower 1 stepped with is exactly the
    uninterrupted leader's state of some step, and those steps never go back more than the
    stale_after window (x0 is continuous across the restart; no restart from step 0).
    """
    from ros_procs import node_cmd

    duration = 20.0   # long enough for the new process's start-up under load
    K = steps(duration)
    traj = tmp_path / 'f1.npz'
    start_team(procs, SCENARIO, 'realtime', duration, rate=RATE,
               follower_extra={1: {'trajectory_file': str(traj)}})
    wait_for_start(procs, 60)
    time.sleep(1.0 + 4.0)
    procs.signal('leader', signal.SIGKILL)
    procs.wait(['leader'], timeout=10)
    procs.start('leader_b', node_cmd('leader', {'scenario': str(ROOT / SCENARIO),
                                                'mode': 'realtime', 'duration': duration,
                                                'realtime_rate': float(RATE)}))
    codes = procs.wait(['leader_b'] + [f'follower_{i}' for i in range(1, 5)],
                       timeout=duration + 60)
    assert all(c == 0 for c in codes.values()), (codes, procs.log('leader_b')[-1500:])
    m = re.search(r'restarted into the running run at step (\d+)', procs.log('leader_b'))
    assert m and steps(4.0) < int(m.group(1)) < K, procs.log('leader_b')[-1500:]
    f = np.load(traj)
    sc, _ = _protocol(1)
    table = {tuple(x): k for k, x in enumerate(leader_trajectory(sc, K))}
    used = [table.get(tuple(x)) for x in f['leader'][steps(0.5):]]
    assert None not in used, 'follower 1 stepped with an x0 that is no leader state'
    back = max(a - b for a, b in zip(used, used[1:]))
    assert back <= STALE_AFTER + 1, f'x0 went back {back} steps'
    assert int(f['leader_model_steps']) > 0   # the outage was bridged by the model
    # and follower 1 named why the leader had been stale when it came back: a new writer
    back = [str(c) for s, kind, c in zip(f['liveness_source'], f['liveness_kind'],
                                         f['liveness_cause']) if s == 'leader' and
            kind == 'returned']
    assert any('then a new writer (the sender restarted)' in c for c in back), back


def test_a_lockstep_follower_restarted_mid_run_refuses_to_join(procs):
    """
    A lockstep run cannot be joined once it runs: a new process of follower 3 says so and exits.

    (Its latched start is older than the process; the others wait for the follower that died,
    which is the one they name, not an innocent neighbor.)
    """
    from ros_procs import node_cmd

    start_team(procs, SCENARIO, 'lockstep', 30.0, extra={'step_timeout': 120.0})
    start_ns = wait_for_start(procs, 120)
    # the new process must come up past the clock tolerance of a start (2 s): an event of the
    # clock, which is what the follower judges by
    from resilient_mas_ros.core.coordination import MAX_START_BEHIND_NS
    wait_until(lambda: time.time_ns() > start_ns + MAX_START_BEHIND_NS, 30,
               'the run to be older than the tolerance of a start')
    procs.signal('follower_3', signal.SIGKILL)
    procs.p['follower_3'][0].wait(timeout=30)
    procs.start('follower_3', node_cmd('follower', {
        'scenario': str(ROOT / SCENARIO), 'mode': 'lockstep', 'duration': 30.0, 'agent_id': 3,
        'use_injector': True}, ns='/follower_3'))
    codes = procs.wait(['follower_3'], timeout=120)
    log = procs.log('follower_3')
    assert codes['follower_3'] == 3, log[-2000:]
    assert 'follower 3: cannot join the run in progress' in log and \
        'a lockstep run cannot be joined once it runs' in log, log[-2000:]


def test_outage_policy_costs_little_for_the_scheduled_outage():
    """
    The outage policy costs little for the scheduled outage.

    Follower 2 down from t = 10 s to 15 s (``--outage follower_2@10:5``), resumed as the node
    does: the index over the last third is within 10 % of the undisturbed run's (in-process).
    """
    sc, _ = _protocol(2)
    undisturbed = _in_process_outage(sc, steps(30.0), None, None)
    policy = _in_process_outage(sc, steps(30.0), steps(10.0), steps(15.0), victim=2)
    assert abs(policy - undisturbed) <= 0.10 * undisturbed, (policy, undisturbed)


def test_run_scenario_outage_kills_restarts_and_reports(ros_env, tmp_path):
    """
    ``run_scenario.sh --outage follower_2@10:5 --followers-per-process 2`` in realtime.

    Follower 2 keeps a process of its own (the others share two: followers 1 and 3, follower 4);
    the script SIGKILLs it at t = 10 s on the run's clock and its new process (started by the
    script) rejoins at t = 15 s or later, once the old one is silent: the run completes (exit 0),
    the console says so, the monitor names the outage and the report from the recording lists
    follower 2's gap -- and no other. The recorded ground truth continues across the gap from the
    last state follower 2 published, advanced open-loop (exactly, not the initial state). Every
    follower's 'fault estimate' status turns WARN when the Theorem 4
    ramp's estimate grows past fault_estimate_warn.
    """
    from resilient_mas_ros.core.agents import FollowerAgent
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.resilience import advance_open_loop, FAULT_ESTIMATE_WARN
    from resilient_mas_ros.recording.analysis import load_run

    out = tmp_path / 'run'
    res = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'), SCENARIO,
                          '--mode', 'realtime', '--rate', str(RATE), '--duration', '30',
                          '--outage', 'follower_2@10:5',
                          '--followers-per-process', '2', '--out', str(out), '--json'],
                         cwd=ROOT, env=ros_env, capture_output=True, text=True, timeout=280)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    logs = sorted(p.name for p in (out / 'logs').glob('follower*.log'))
    assert logs == ['follower_2.log', 'follower_2.restarted.log', 'followers_1,3.log',
                    'followers_4.log'], logs
    m = re.search(r'outage: follower 2 killed \(SIGKILL\) at t = (\d+\.\d+) s \(run clock',
                  res.stderr)
    assert m and float(m.group(1)) >= 10.0, res.stderr[-2000:]
    # a console that is a pipe gets no progress lines (a terminal's: test_watch.py)
    assert 'theorem4: step ' not in res.stderr, res.stderr[-2000:]
    obj = json.loads(res.stdout.strip().splitlines()[-1])
    outages = obj['runs'][0]['outages']
    assert [o['missing'] for o in outages] == [['follower 2']], outages
    rep = json.loads((out / 'report.json').read_text())['runs'][0]
    gaps = rep['gaps']
    assert [g['agent'] for g in gaps] == [2], gaps
    assert gaps[0]['from_s'] < gaps[0]['to_s'] and 15.0 <= gaps[0]['to_s'] < 30.0, gaps
    assert 'gap: follower 2 has no samples from t = ' in (out / 'report.txt').read_text()
    # the new process resumed from the last state the old one published, at its comeback
    restarted = (out / 'logs' / 'follower_2.restarted.log').read_text(errors='replace')
    m = re.search(r'restarted into the running run at step (\d+): plant resumed from its state at '
                  r'step (\d+).*; saved plant state (\[[^]]*\])', restarted)
    assert m, restarted[-2000:]
    k_back, k_saved, x_saved = int(m.group(1)), int(m.group(2)), json.loads(m.group(3))
    assert k_back >= steps(15.0) and k_saved < k_back, (k_back, k_saved)
    assert round(gaps[0]['to_s'] / DT_S) == k_back, (gaps, k_back)
    # the recorded ground truth of follower 2 (every step): continuous across the gap
    sc, _ = _protocol(2)
    run = load_run(out / 'paper_theorem4_theorem4.mcap')
    x2 = run.x[1]
    # (its last published step is the saved one, or, killed between the publish and the save,
    # the one after it; a sample published just before the SIGKILL may never have left the
    # process, so the recording can end some steps earlier: the saved state is the one the
    # new process logged, and where the recording has it, it is the recorded one)
    assert np.isfinite(x2[k_back]).all()
    assert np.isnan(x2[k_saved + 2:k_back]).all(), (k_saved, k_back)
    if np.isfinite(x2[k_saved]).all():
        np.testing.assert_array_equal(x2[k_saved], x_saved)
    agent = FollowerAgent(sc, design_for(sc), 2, dt=DT_S)
    np.testing.assert_array_equal(x2[k_back], advance_open_loop(
        sc.plant, DT_S, np.array(x_saved), k_saved, k_back, agent.actuator))
    init = np.asarray(sc.followers_x0[1])
    assert np.abs(x2[k_back] - init).max() > 0.1, 'the plant went back to its initial state'
    undisturbed = _in_process_outage(sc, steps(30.0), None, None)
    policy = _in_process_outage(sc, steps(30.0), k_saved, k_back, victim=2)
    got = obj['index_mean_last_third']
    print(f'outage {(k_back - k_saved) * DT_S:.2f} s from step {k_saved}: index over the '
          f'last third {got:.3f} distributed; in-process {policy:.3f} with this outage, '
          f'{undisturbed:.3f} undisturbed')
    # (what this outage costs depends on when the loaded machine let it begin and end: a team
    # that misses periods is behind the run clock at the kill, and a restart that starts slowly
    # comes back late -- 7.2 s to 16.8 s once, +57 % in-process. The policy's cost for the
    # scheduled outage is test_outage_policy_costs_little_for_the_scheduled_outage; the
    # distributed run's own index is a benchmark figure, not a test)
    assert np.isfinite(policy) and np.isfinite(got), (policy, got)
    # follower 3 reads follower 2: its liveness status on /diagnostics is WARN during the gap,
    # with the run time, and it recovers after; both are in the monitor's summary (live) and in
    # the report (from the recording). (Under load a late neighbor is also stale for a moment at
    # other times, and such a WARN can begin before the gap and last through it. A status is
    # stamped when it is published: a process behind the run clock publishes the gap's WARN
    # late, stepping the gap's steps to catch up. So what is asserted is the status in force
    # when follower 2 came back, not when the WARN began.)
    g = gaps[0]
    lines = [ln for ln in (out / 'logs' / 'followers_1,3.log').read_text(
        errors='replace').splitlines() if 'follower_3' in ln and 'liveness' in ln]
    for events in (obj['runs'][0]['status_events'], rep['status_events']):
        mine = [e for e in events if e['name'] == '/follower_3/follower: liveness']
        in_force = [e for e in mine if e['t_s'] is not None and e['t_s'] < g['to_s']]
        assert in_force and in_force[-1]['level'] == 'WARN' and \
            'stale: follower 2 (term dropped)' in in_force[-1]['message'], (g, mine, lines)
        assert any(e['level'] == 'OK' and e['t_s'] >= g['to_s'] for e in mine), (g, mine)
        # the new process listens on follower 2's own shared topic before it takes over: that is
        # for follower 2's readers to judge (they report two publishers meanwhile), not for it
        assert not [e for e in events if e['name'] == '/follower_2/follower: intruders'], events
        # the ramp's estimate: every follower warns once it is large (the estimates, recorded,
        # say when it crossed)
        for i in range(1, 5):
            large = [e for e in events if e['name'] == f'/follower_{i}/follower: fault estimate'
                     and e['level'] == 'WARN' and 'large fault estimate' in e['message']]
            assert large, (i, events)
    assert 'status WARN at t = ' in (out / 'report.txt').read_text()
    # the WARN came at the first step whose recorded estimate is above the threshold
    first = [e for e in rep['status_events']
             if e['name'] == '/follower_1/follower: fault estimate' and e['level'] == 'WARN'][0]
    m = re.search(r'^large fault estimate: \|(\w+)\| = ([0-9.]+) at t = ([0-9.]+) s',
                  first['message'])
    assert m, first
    k_big = round(float(m.group(3)) / DT_S)
    norm = np.linalg.norm(run.estimates[m.group(1)][0], axis=1)
    assert norm[k_big] > FAULT_ESTIMATE_WARN and m.group(2) == f'{norm[k_big]:.3f}', \
        (first, norm[k_big])
    before = norm[:k_big][np.isfinite(norm[:k_big])]
    assert before.size > k_big // 2 and (before <= FAULT_ESTIMATE_WARN).all(), first
