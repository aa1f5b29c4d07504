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
Liveness, the leader model, open-loop advance, restarts (core.resilience).

Liveness tracking, the leader model, open-loop advance over an outage, the restarted leader
(core.resilience; no ROS).
"""

import numpy as np
from paths import CONFIG
import pytest
from resilient_mas_ros.core.agents import FollowerAgent, LeaderAgent
from resilient_mas_ros.core.design_files import design_for
from resilient_mas_ros.core.faults import FaultChannel, make_fault
from resilient_mas_ros.core.plant import two_mass_spring
from resilient_mas_ros.core.resilience import (advance_open_loop, FAULT_ESTIMATE_WARN,
                                               FaultEstimateCheck, leader_state_at, LeaderModel,
                                               LivenessEvent, LivenessTracker, RETURNED,
                                               SampleTiming, STALE, takeover_wait)
from resilient_mas_ros.core.scenario import load_scenario
from scipy.linalg import expm

MS = 10**6


def test_liveness_transitions_are_events_once_each():
    tr = LivenessTracker(['follower 1', 'leader'], stale_after_ns=50 * MS, since_ns=1000 * MS)
    assert tr.update(1040 * MS) == [] and tr.stale == []
    tr.heard('follower 1', 1040 * MS)
    # the leader was never heard from: stale 50 ms after the start, once
    ev = tr.update(1051 * MS)
    assert [(e.source, e.kind, e.age_ns, e.last_stamp_ns) for e in ev] == \
        [('leader', STALE, 51 * MS, None)]
    assert tr.update(1060 * MS) == [] and tr.is_stale('leader')
    # follower 1: exactly stale_after old is still fresh, one ns more is stale
    assert tr.update(1090 * MS) == []
    ev = tr.update(1090 * MS + 1)
    assert [(e.source, e.kind) for e in ev] == [('follower 1', STALE)]
    assert ev[0].age_ns == 50 * MS + 1 and ev[0].last_stamp_ns == 1040 * MS
    # an older sample changes nothing; a fresh one makes it return at the next update
    tr.heard('follower 1', 1000 * MS)
    assert tr.update(1100 * MS) == []
    tr.heard('follower 1', 1095 * MS)
    tr.heard('leader', 1099 * MS)
    ev = tr.update(1100 * MS)
    assert [(e.source, e.kind, e.age_ns) for e in ev] == \
        [('follower 1', RETURNED, 5 * MS), ('leader', RETURNED, 1 * MS)]
    assert tr.stale == []
    # a sample that arrives already older than stale_after does not make it return
    ev = tr.update(1200 * MS)
    assert [(e.source, e.kind) for e in ev] == [('follower 1', STALE), ('leader', STALE)]
    assert ev[0].describe(start_ns=1000 * MS) == \
        't=0.200 s: follower 1 stale (last sample 0.095 s, 0.105 s old)'
    tr.heard('leader', 1140 * MS)
    assert tr.update(1200 * MS) == [] and tr.is_stale('leader')
    assert tr.age_ns('leader', 1200 * MS) == 60 * MS
    tr.heard('leader', 1290 * MS)
    ev = tr.update(1300 * MS)
    assert ev[0].describe(start_ns=1000 * MS) == 't=0.300 s: leader returned (sample 0.010 s old)'
    ahead = LivenessEvent('leader', RETURNED, 1300 * MS, -60 * MS, 1360 * MS)
    assert ahead.describe(start_ns=1000 * MS) == 't=0.300 s: leader returned (sample 0.060 s ' \
        'ahead of the step: this follower was behind)'


def test_sample_timing_names_the_cause_of_a_stale_stretch():
    """
    Each cause of a stale input, told from the samples that ended the stretch.

    Sent late (the source time far after the step), delivered late (the reception far after the
    source time), lost (a gap in the writer's sequence), or nothing sent (on time, no gap, the
    stamps just jump; a new writer says the sender restarted). Each ``cause()`` covers the
    stretch since ``mark()`` only.
    """
    late = 100 * MS
    t = SampleTiming(late)
    w = b'writer-1'
    for k in range(1, 11):   # on time: 2 ms to write, 0.1 ms to arrive
        t.observe(k * 10 * MS, k * 10 * MS + 2 * MS, k * 10 * MS + 2 * MS + MS // 10, k, w)
    t.mark()
    # the sender held: step 11 written 0.3 s late, with the steps it missed
    t.observe(110 * MS, 410 * MS, 411 * MS, 11, w)
    assert t.cause() == 'the sender was late (a sample went out 0.300 s after its step)'
    t.mark()
    t.observe(420 * MS, 421 * MS, 721 * MS, 12, w)   # written on time, held 0.3 s on the way
    assert t.cause() == 'delivery was late (a sample arrived 0.300 s after it was sent)'
    t.mark()
    t.observe(900 * MS, 901 * MS, 902 * MS, 20, w)   # 13..19 missing
    assert t.cause() == "7 sample(s) lost (a gap in the writer's sequence)"
    t.mark()
    t.observe(1500 * MS, 1501 * MS, 1502 * MS, 21, w)   # on time, no gap: nothing was sent
    assert t.cause() == 'the sender sent nothing for 0.600 s of steps'
    t.mark()
    t.observe(2000 * MS, 2001 * MS, 2002 * MS, 1, b'writer-2')   # a new process
    assert t.cause() == 'the sender sent nothing for 0.500 s of steps; then a new writer ' \
        '(the sender restarted)'
    # at the threshold itself nothing is late; without the middleware's times only the stamps
    t.mark()
    t.observe(2100 * MS, 2100 * MS + late, 2100 * MS + 2 * late, 2, b'writer-2')
    t.observe(2200 * MS)
    assert t.cause() == 'the sender sent nothing for 0.200 s of steps'
    fresh = SampleTiming(late)   # never heard before it went stale
    fresh.mark()
    fresh.observe(300 * MS, 301 * MS, 302 * MS, 1, w)
    assert fresh.cause() == 'the sender sent nothing'


def test_liveness_return_names_its_cause(monkeypatch):
    """A follower's log line and trajectory arrays carry the cause of each return."""
    from types import SimpleNamespace

    from resilient_mas_ros.nodes import liveness, peers

    clock = [50.0]
    monkeypatch.setattr(peers.time, 'monotonic', lambda: clock[0])

    lines = []
    log = SimpleNamespace(info=lambda m: lines.append(m), warning=lambda m: lines.append(m))
    live = liveness.InputLiveness(SimpleNamespace(get_logger=lambda: log), [2], False, None,
                                  10 * MS, stale_after=10)
    live.start(0)
    own = np.zeros(2)

    def info(source_ns, received_ns, seq):
        return {'source_timestamp': source_ns, 'received_timestamp': received_ns,
                'publication_sequence_number': seq, 'reception_sequence_number': None,
                'publisher_gid': {'implementation_identifier': 'rmw', 'data': b'g1'}}
    for k in range(5):
        live.heard_neighbor(2, k * 10 * MS, info(k * 10 * MS + MS, k * 10 * MS + 2 * MS, k + 1))
        live.inputs(k, {2: own}, None, own)
    for k in range(5, 30):   # samples of steps 5..25 held on the way, all delivered at step 30
        live.inputs(k, {2: own}, None, own)
    for k in range(5, 31):
        live.heard_neighbor(2, k * 10 * MS, info(k * 10 * MS + MS, 300 * MS, k + 1))
    clock[0] += liveness.LOG_EVERY   # past the log throttle: the return gets its own line
    live.inputs(30, {2: own}, None, own)
    assert [e.kind for e in live.events] == ['stale', 'returned']
    assert lines[-1] == 'liveness: t=0.300 s: follower 2 returned (sample 0.000 s old): ' \
        'delivery was late (a sample arrived 0.249 s after it was sent)', lines
    arrays = live.as_arrays()
    assert list(arrays['liveness_cause']) == ['', live.events[1].cause]


def test_liveness_rejects_bad_input():
    with pytest.raises(ValueError, match='stale_after'):
        LivenessTracker(['leader'], 0, 0)
    with pytest.raises(KeyError, match='unknown source'):
        LivenessTracker(['leader'], 1, 0).heard('follower 9', 5)


def test_leader_model_is_the_exact_zoh_and_matches_the_leader_bit_for_bit():
    sc = load_scenario(CONFIG / 'paper_theorem4.yaml')
    dt = 0.01
    leader = LeaderAgent(sc, dt=dt)
    xs = [leader.x.copy()]
    for _ in range(600):
        leader.advance()
        xs.append(leader.x.copy())
    model = LeaderModel(sc.plant, dt)
    with pytest.raises(ValueError, match='no leader sample'):
        model.at(0)
    model.observe(100, xs[100])
    # silent from step 100 on: the model holds the leader's own numbers (same ZOH steps)
    for k in (100, 101, 250, 400):
        assert np.array_equal(model.at(k), xs[k]), k
    assert model.steps_on_model(400) == 300
    # and that is the continuous solution x0(t) = e^(A (t - t_s)) x0(t_s)
    np.testing.assert_allclose(model.at(400), expm(sc.plant.A * 300 * dt) @ xs[100],
                               rtol=0, atol=1e-11)
    # resume on the next sample; an older sample is ignored
    model.observe(450, xs[450] + 1.0)
    model.observe(420, xs[420])
    assert model.steps_on_model(450) == 0
    np.testing.assert_array_equal(model.at(450), xs[450] + 1.0)
    with pytest.raises(ValueError, match='before the model state'):
        model.at(449)


def test_open_loop_advance_is_exact_with_the_actuator_fault_in_force():
    p = two_mass_spring()
    dt, N = 0.01, 500
    x = np.array([0.3, -0.2, 0.1, 0.4])
    # no fault: x(T) = e^(A T) x
    none = FaultChannel(p.m)
    np.testing.assert_allclose(advance_open_loop(p, dt, x, 1000, 1000 + N, none),
                               expm(p.A * N * dt) @ x, rtol=0, atol=1e-12)
    # a loss of effectiveness scales u = 0: nothing is applied either
    loe = FaultChannel(p.m, [make_fault({'profile': 'loss_of_effectiveness',
                                         'effectiveness': 0.3}, p.m)])
    np.testing.assert_array_equal(advance_open_loop(p, dt, x, 0, N, loe),
                                  advance_open_loop(p, dt, x, 0, N, none))
    # an additive bias b in force the whole time: x(T) = e^(AT) x + A^-1 (e^(AT) - I) B b
    b = 0.7
    bias = FaultChannel(p.m, [make_fault({'profile': 'bias', 'value': b}, p.m)])
    E = expm(p.A * N * dt)
    ref = E @ x + np.linalg.solve(p.A, (E - np.eye(4)) @ p.B[:, 0] * b)
    np.testing.assert_allclose(advance_open_loop(p, dt, x, 0, N, bias), ref, rtol=0, atol=1e-11)
    # the fault acts by scenario time k dt: a bias with onset 3 s inside the outage [2 s, 7 s]
    late = FaultChannel(p.m, [make_fault({'profile': 'bias', 'value': b, 'onset': 3.0}, p.m)])
    E1, E2 = expm(p.A * 1.0), expm(p.A * 4.0)
    ref = E2 @ (E1 @ x) + np.linalg.solve(p.A, (E2 - np.eye(4)) @ p.B[:, 0] * b)
    np.testing.assert_allclose(advance_open_loop(p, dt, x, 200, 700, late), ref, rtol=0,
                               atol=1e-10)
    assert np.array_equal(advance_open_loop(p, dt, x, 5, 5, bias), x)
    with pytest.raises(ValueError, match='backwards'):
        advance_open_loop(p, dt, x, 5, 4, none)


def test_open_loop_advance_equals_a_follower_whose_protocol_outputs_zero():
    """
    Return the plant steps the follower agent takes when u = 0.

    The same plant steps the follower agent takes, with its actuator faults (Theorem 4's sinusoid),
    when the controller contributes u = 0.
    """
    sc = load_scenario(CONFIG / 'paper_theorem4.yaml')
    dt = 0.01
    agent = FollowerAgent(sc, design_for(sc), 2, dt=dt)
    x = agent.plant.x.copy()
    zero = np.zeros(sc.plant.m)
    for k in range(300):
        ubar, _ = agent.actuator.apply(agent.time(k), zero)
        agent.plant.step(ubar)
    assert agent.actuator.faults, 'the scenario should give follower 2 an actuator fault'
    assert np.array_equal(advance_open_loop(sc.plant, dt, x, 0, 300, agent.actuator),
                          agent.plant.x)


def test_restarted_leader_state_is_the_uninterrupted_one():
    sc = load_scenario(CONFIG / 'paper_theorem4.yaml')
    dt = 0.01
    leader = LeaderAgent(sc, dt=dt)
    for _ in range(1234):
        leader.advance()
    assert np.array_equal(leader_state_at(sc, dt, 1234), leader.x)
    np.testing.assert_array_equal(leader_state_at(sc, dt, 0), sc.leader_x0)
    np.testing.assert_allclose(leader_state_at(sc, dt, 1234),
                               expm(sc.plant.A * 12.34) @ np.asarray(sc.leader_x0),
                               rtol=0, atol=1e-10)
    with pytest.raises(ValueError):
        leader_state_at(sc, dt, -1)


def test_takeover_waits_for_discovery_then_for_the_old_process_to_fall_silent():
    s, quiet, watch = 10**9, 100 * MS, 3000 * MS

    def wait(now, heard=None, others=0, matched=0):
        return takeover_wait(s + now, s, heard, others, matched, quiet, watch)

    assert 'listening on its shared topic for 3 s first' in wait(2999 * MS)
    assert wait(3000 * MS) is None                      # nobody else there: take over
    assert '1 other publisher(s) of its shared topic, 0 matched' in wait(5000 * MS, others=1)
    # the old process publishes: its last sample is at most quiet old
    why = wait(5000 * MS, heard=s + 4900 * MS, others=1, matched=1)
    assert 'still publishes its shared vector (last sample 0.10 s old)' in why
    # silent for longer than quiet: gone, even while the graph still lists its publisher (a
    # process killed with SIGKILL stays there for the DDS lease)
    assert wait(5000 * MS + 1, heard=s + 4900 * MS, others=1, matched=1) is None
    assert wait(5000 * MS, heard=s + 100 * MS, others=1, matched=1) is None


def test_fault_estimate_check_warns_above_the_threshold_again_as_it_grows_clears_below_90_pct():
    chk = FaultEstimateCheck(2.0)
    small, big = np.array([1.0, 1.0, 0.0, 0.0]), np.array([2.0, 0.1, 0.0, 0.0])
    assert chk.update({}) is None
    assert chk.update({'delta_s_hat': small, 'd_a_hat': small}) is None and not chk.large
    change = chk.update({'delta_s_hat': small, 'd_a_hat': big})
    assert change == (True, 'd_a_hat', pytest.approx(np.sqrt(4.01))) and chk.large
    assert chk.update({'d_a_hat': big}) is None            # no change, no event
    # a large estimate that keeps growing is reported again at 1.5 times its last report
    assert chk.update({'d_a_hat': np.array([2.9, 0, 0, 0])}) is None
    grown = chk.update({'d_a_hat': np.array([3.01, 0, 0, 0])})
    assert grown == (True, 'd_a_hat', pytest.approx(3.01))
    assert chk.update({'d_a_hat': np.array([4.5, 0, 0, 0])}) is None
    assert chk.update({'d_a_hat': np.array([1.9, 0, 0, 0])}) is None    # hysteresis: still large
    cleared = chk.update({'d_a_hat': np.array([1.79, 0, 0, 0])})
    assert cleared == (False, 'd_a_hat', pytest.approx(1.79))
    # a non-finite estimate (a diverged one) counts as infinitely large, whatever the order of
    # the estimates, and keeps the WARN
    nan = np.array([np.nan] * 4)
    assert not chk.large and chk.update({'x': nan}) == (True, 'x', float('inf'))
    assert chk.update({'x': nan, 'y': small}) is None and chk.large   # once: inf grows no more
    for est in ({'a': nan, 'b': big}, {'b': big, 'a': nan}, {'a': nan, 'b': small}):
        assert FaultEstimateCheck(2.0).update(est) == (True, 'a', float('inf')), est
    for bad in (0.0, -1.0, float('inf'), float('nan')):
        with pytest.raises(ValueError, match='fault_estimate_warn must be a finite number > 0'):
            FaultEstimateCheck(bad)
    with pytest.raises(ValueError, match='clear must be in'):
        FaultEstimateCheck(1.0, clear=1.5)
    with pytest.raises(ValueError, match='grow must be > 1'):
        FaultEstimateCheck(1.0, grow=1.0)


def test_default_fault_estimate_warn_is_above_fault_free_runs_and_below_the_ramp():
    """
    FAULT_ESTIMATE_WARN: never crossed without faults, crossed by Theorem 4's sensor ramp.

    In-process at the realtime step (10 ms), 30 s: no_faults with every estimating protocol and
    four initial-state seeds (the start-up transient is the largest estimate there); then the
    paper's Theorem 4 run, whose ramp (slope 0.2) is estimated and grows past it.
    """
    from resilient_mas_ros.core.simulator import simulate

    def largest(sc):
        r = simulate(sc, design_for(sc), dt=0.01)
        return max(float(np.linalg.norm(e, axis=-1).max()) for e in r.estimates.values())

    base = load_scenario(CONFIG / 'no_faults.yaml')
    free = max(largest(base.with_overrides(protocol=p, seed=seed))
               for p in ('theorem1', 'theorem2', 'theorem3', 'theorem4') for seed in range(1, 5))
    ramp = largest(load_scenario(CONFIG / 'paper_theorem4.yaml'))
    print(f'largest fault estimate: {free:.3f} fault-free, {ramp:.3f} under the ramp; '
          f'threshold {FAULT_ESTIMATE_WARN}')
    assert free < FAULT_ESTIMATE_WARN < ramp


def test_liveness_log_holds_flaps_of_one_input_and_counts_them(monkeypatch):
    """
    An input that flaps (an overloaded team) gets one log line per LOG_EVERY s, not one per flap.

    Every transition is still kept (``events``: the trajectory file); the line after a held
    stretch counts what was held, and ``log_held`` writes the rest at the end.
    """
    from types import SimpleNamespace

    from resilient_mas_ros.nodes import liveness, peers

    lines = []
    log = SimpleNamespace(info=lambda m: lines.append(('info', m)),
                          warning=lambda m: lines.append(('warning', m)))
    node = SimpleNamespace(get_logger=lambda: log)
    clock = [50.0]
    monkeypatch.setattr(peers.time, 'monotonic', lambda: clock[0])
    step = 10_000_000
    live = liveness.InputLiveness(node, [2], False, None, step, stale_after=1)
    live.start(0)
    own = np.zeros(2)

    def run(k):   # heard every third step: stale at the second step after, back at the third
        if k % 3 == 0:
            live.heard_neighbor(2, k * step)
        live.inputs(k, {2: own}, None, own)
    for k in range(3, 30):
        run(k)
    kinds = [e.kind for e in live.events]
    assert len(kinds) >= 10 and kinds[:2] == ['stale', 'returned'], kinds
    assert len(lines) == 1 and lines[0][0] == 'warning' and 'follower 2 stale' in lines[0][1]
    held = len(kinds) - 1
    clock[0] += liveness.LOG_EVERY
    run(30)   # back: logged, with what was held since the first line
    assert kinds[-1] == 'stale' and live.events[-1].kind == 'returned'
    assert len(lines) == 2 and lines[1][0] == 'info' and 'follower 2 returned' in lines[1][1]
    assert f'({held} earlier changes of follower 2 not logged)' in lines[1][1], lines[1]
    run(31)
    run(32)   # stale again, held
    live.log_held()
    assert lines[2] == ('info', 'liveness: 1 more changes of follower 2 not logged (see the '
                                'trajectory file); it ended stale'), lines[2:]
    live.log_held()
    assert len(lines) == 3, 'what was held is written once'
