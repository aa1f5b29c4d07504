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
Resilience of the distributed layer, free of ROS: liveness of the inputs and recovery.

A follower in a realtime run steps on its own clock with the latest sample of each input (its
in-neighbors' shared vectors, the leader's state when pinned). The pieces here decide what it
does when an input falls silent, and how an agent that was killed resumes:

* :class:`LivenessTracker`: the age of each input's latest sample (its stamp against the
  follower's own clock), ``stale`` / ``returned`` transitions as events;
* :class:`SampleTiming`: why an input was stale (its sender late, its delivery late, samples
  lost, or nothing sent), from the middleware's times of the samples that ended it;
* :class:`LeaderModel`: a pinned follower whose leader is silent propagates the leader with its
  model ``x0' = A x0`` (exact zero-order hold from the last sample) and resumes on the next one;
* :func:`advance_open_loop`: the plant of a follower whose controller was down, advanced over
  the outage with ``u = 0`` plus the actuator fault in force (the robot does not stop);
* :func:`leader_state_at`: the leader's ``x0[k]`` at any step from the latched start (its
  trajectory is a known function of time), identical to an uninterrupted leader;
* :func:`takeover_wait`: whether a restarted follower may take over its plant yet (never while
  the process it replaces still publishes);
* :class:`FaultEstimateCheck`: the ``large fault estimate`` verdict of a follower's status.

Stamps are integer nanoseconds ``start + k dt`` (the senders' clocks; hosts of a realtime run
need synchronized clocks anyway, since the start is an absolute time).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterable, List, Optional, TYPE_CHECKING

import numpy as np

from .plant import DiscretePlant, Plant

if TYPE_CHECKING:   # annotations only
    from .faults import FaultChannel
    from .scenario import Scenario

#: default ``stale_after`` of a realtime run, in steps (0.1 s at 100 Hz: about two heartbeats
#: of the network profile, the time a lost sample takes to be repaired on a lossy link)
STALE_AFTER_STEPS = 10
STALE = 'stale'
RETURNED = 'returned'
#: how long a restarted follower listens on its own shared topic before it may take over its
#: plant [s] (a process it replaces, still running, must have been discovered: about 1-3 s on
#: loopback; absence cannot be waited for as an event, so this is an observation window)
TAKEOVER_WATCH_S = 3.0
#: least silence [s] of the process a restarted follower replaces before it takes over: the
#: neighbor liveness rule (``stale_after`` steps, 0.1 s at 100 Hz) alone would let a merely
#: starved original (a scheduling gap of a loaded machine) be taken for gone
TAKEOVER_QUIET_S = 1.0
#: default ``fault_estimate_warn``: a fault estimate whose norm exceeds it is a WARN (units of
#: the plant's state; see docs/architecture.md for how it was chosen)
FAULT_ESTIMATE_WARN = 3.0
#: the WARN clears once every estimate's norm is below this fraction of the threshold
FAULT_ESTIMATE_CLEAR = 0.9
#: a large estimate is reported again once grown by this factor since its last report
FAULT_ESTIMATE_GROW = 1.5


@dataclass(frozen=True)
class LivenessEvent:
    """
    An input went stale or came back.

    Attributes
    ----------
    source : str
        Who: ``'leader'`` or ``'follower j'``.
    kind : str
        :data:`STALE` or :data:`RETURNED`.
    t_ns : int
        The follower's clock when it noticed [ns].
    age_ns : int
        Age of the source's latest sample then [ns] (``t_ns`` minus its stamp).
    last_stamp_ns : int or None
        Stamp of that sample; None when nothing was ever received.
    cause : str
        Of a return: why the input was stale, as its samples said (:meth:`SampleTiming.cause`);
        empty when not known.

    """

    source: str
    kind: str
    t_ns: int
    age_ns: int
    last_stamp_ns: Optional[int] = None
    cause: str = ''

    def describe(self, start_ns: int = 0) -> str:
        """One line, times in seconds from ``start_ns`` (the run start)."""
        t = (self.t_ns - start_ns) * 1e-9
        if self.kind == STALE:
            last = ('nothing received' if self.last_stamp_ns is None
                    else f'last sample {(self.last_stamp_ns - start_ns) * 1e-9:.3f} s')
            return f't={t:.3f} s: {self.source} stale ({last}, {self.age_ns * 1e-9:.3f} s old)'
        # a follower catching up judges a step by its own time: a newer sample is ahead of it
        age = f'sample {self.age_ns * 1e-9:.3f} s old' if self.age_ns >= 0 else \
            f'sample {-self.age_ns * 1e-9:.3f} s ahead of the step: this follower was behind'
        back = f't={t:.3f} s: {self.source} returned ({age})'
        return f'{back}: {self.cause}' if self.cause else back


class LivenessTracker:
    """
    Age of the latest sample of each input against the owner's clock.

    Parameters
    ----------
    sources : iterable of str
        The inputs, e.g. ``['follower 1', 'leader']``.
    stale_after_ns : int
        A source whose latest sample is older than this is stale (> 0).
    since_ns : int
        Reference for a source never heard from (the run start): it is stale once
        ``now - since_ns > stale_after_ns``.

    """

    def __init__(self, sources: Iterable[str], stale_after_ns: int, since_ns: int) -> None:
        stale_after_ns = int(stale_after_ns)
        if stale_after_ns <= 0:
            raise ValueError(f'stale_after must be > 0 ns, got {stale_after_ns}')
        self.stale_after_ns = stale_after_ns
        self.since_ns = int(since_ns)
        self.latest: dict = dict.fromkeys(sources)
        self._stale: set = set()

    def heard(self, source: str, stamp_ns: int) -> None:
        """Record a sample of ``source`` stamped ``stamp_ns``; an older one changes nothing."""
        if source not in self.latest:
            raise KeyError(f'unknown source {source!r}; known: {sorted(self.latest)}')
        last = self.latest[source]
        if last is None or stamp_ns > last:
            self.latest[source] = int(stamp_ns)

    def age_ns(self, source: str, now_ns: int) -> int:
        """Age of ``source``'s latest sample at ``now_ns`` (since ``since_ns`` if none)."""
        last = self.latest[source]
        return int(now_ns) - (self.since_ns if last is None else last)

    def is_stale(self, source: str) -> bool:
        """Stale as of the last :meth:`update`."""
        return source in self._stale

    @property
    def stale(self) -> List[str]:
        """Return the sources stale as of the last :meth:`update`, sorted."""
        return sorted(self._stale)

    def update(self, now_ns: int) -> List[LivenessEvent]:
        """Re-evaluate every source at ``now_ns``; returns the transitions, in source order."""
        events = []
        for s in self.latest:
            age = self.age_ns(s, now_ns)
            old = age > self.stale_after_ns
            if old and s not in self._stale:
                self._stale.add(s)
                events.append(LivenessEvent(s, STALE, int(now_ns), age, self.latest[s]))
            elif not old and s in self._stale:
                self._stale.discard(s)
                events.append(LivenessEvent(s, RETURNED, int(now_ns), age, self.latest[s]))
        return events


class SampleTiming:
    """
    How one input's samples came while it was stale: the cause of the gap, named on its return.

    A stale input has one of four causes, told apart by what each sample carries besides its
    stamp ``start + k dt`` (the step it is of): the DDS source time (when the sender wrote it,
    on the sender's clock), the reception time (when this reader's middleware got it, on this
    host's clock) and the writer's sequence number. :meth:`observe` takes every sample of the
    input; :meth:`cause` describes the samples since the last call (the stale stretch and the
    sample that ended it) and starts over:

    * *the sender was late*: a sample went out more than a stale period after its step (the
      sender's own loop was held, then caught up);
    * *delivery was late*: a sample reached this reader more than a stale period after it was
      written (the middleware or this host held it: a reliable stream waiting for a repair, a
      starved receive thread);
    * *samples were lost*: the writer's sequence numbers have a gap;
    * *the sender sent nothing*: none of the above, the stamps just jump (the sender stopped, or
      a new process took its place: a new writer).

    Times come from two clocks when sender and reader are on different hosts: the source-to-
    reception delay then includes their offset (hosts of a realtime run need synchronized
    clocks anyway). A sample without the middleware's times (0) counts only for its stamp.

    :param late_ns: the delay above which a send or a delivery is late (the stale period).
    """

    def __init__(self, late_ns: int) -> None:
        self.late_ns = int(late_ns)
        self._seq: dict = {}            # writer -> its last sequence number
        self._begin(None)

    def _begin(self, stamp_ns: Optional[int]) -> None:
        self.first_stamp_ns = stamp_ns  # newest stamp before the stretch (None: none yet)
        self.send_ns = 0                # longest step-to-write delay of the stretch
        self.transit_ns = 0             # longest write-to-reception delay of the stretch
        self.lost = 0                   # samples missing from the writer's sequence
        self.restarted = False          # a new writer, or a writer's sequence started over
        self.last_stamp_ns = stamp_ns

    def observe(self, stamp_ns: int, source_ns: int = 0, received_ns: int = 0,
                seq: Optional[int] = None, writer: object = None) -> None:
        """
        Take one sample of the input.

        ``stamp_ns``: the step it is of; ``source_ns``, ``received_ns``: when it was written and
        received (0: not known); ``seq``: the writer's sequence number; ``writer``: who wrote it
        (any hashable id: the publisher's GID).
        """
        if self.last_stamp_ns is None or stamp_ns > self.last_stamp_ns:
            self.last_stamp_ns = int(stamp_ns)
        if source_ns > 0:
            self.send_ns = max(self.send_ns, int(source_ns) - int(stamp_ns))
            if received_ns > 0:
                self.transit_ns = max(self.transit_ns, int(received_ns) - int(source_ns))
        if seq is not None and seq > 0:
            last = self._seq.get(writer)
            if last is None and self._seq:
                self.restarted = True
            elif last is not None and seq > last + 1:
                self.lost += seq - last - 1
            elif last is not None and seq <= last:
                self.restarted = True
            self._seq[writer] = int(seq)

    def mark(self) -> None:
        """Start a new stretch here (the input just went stale)."""
        self._begin(self.last_stamp_ns)

    def cause(self) -> str:
        """Describe the stretch since :meth:`mark` (what the samples said) and start a new one."""
        causes = []
        if self.send_ns > self.late_ns:
            causes.append(f'the sender was late (a sample went out {self.send_ns * 1e-9:.3f} s '
                          'after its step)')
        if self.transit_ns > self.late_ns:
            causes.append(f'delivery was late (a sample arrived {self.transit_ns * 1e-9:.3f} s '
                          'after it was sent)')
        if self.lost:
            causes.append(f"{self.lost} sample(s) lost (a gap in the writer's sequence)")
        if not causes:
            gap = '' if self.first_stamp_ns is None or self.last_stamp_ns is None else \
                f' for {(self.last_stamp_ns - self.first_stamp_ns) * 1e-9:.3f} s of steps'
            causes.append('the sender sent nothing' + gap)
        if self.restarted:
            causes.append('then a new writer (the sender restarted)')
        self._begin(self.last_stamp_ns)
        return '; '.join(causes)


class LeaderModel:
    """
    The leader as a pinned follower knows it: the last sample, propagated by the model.

    The leader is the unforced ``x0' = A x0``; from a sample ``x0[k_s]`` its state at step
    ``k >= k_s`` is ``Phi^(k - k_s) x0[k_s]`` with ``Phi = e^(A dt)``, computed by the same
    exact zero-order-hold step the leader itself takes, so a follower that propagates from an
    exact sample holds the leader's own numbers.

    Parameters
    ----------
    plant : Plant
    dt : float
        Step [s].

    """

    def __init__(self, plant: Plant, dt: float) -> None:
        self._plant = DiscretePlant(plant, dt, np.zeros(plant.n))
        self._zero = np.zeros(plant.m)
        self.k: Optional[int] = None          # step of the state held in self._plant.x
        self.sample_k: Optional[int] = None   # step of the last real sample

    def observe(self, k: int, x0: np.ndarray) -> None:
        """Take a real sample ``x0[k]`` (shape (n,)); one older than the last is ignored."""
        if self.sample_k is not None and k < self.sample_k:
            return
        self._plant.x = np.array(x0, dtype=float)
        self.k = self.sample_k = int(k)

    def at(self, k: int) -> np.ndarray:
        """``x0[k]`` (n,): the last sample propagated to step ``k`` (>= the sample's step)."""
        if self.k is None:
            raise ValueError('no leader sample yet')
        if k < self.k:
            raise ValueError(f'step {k} is before the model state at step {self.k}')
        while self.k < k:
            self._plant.step(self._zero)
            self.k += 1
        return self._plant.x.copy()

    def steps_on_model(self, k: int) -> int:
        """How many steps past the last real sample step ``k`` is (0: on a sample)."""
        return 0 if self.sample_k is None else max(0, int(k) - self.sample_k)


def advance_open_loop(plant: Plant, dt: float, x: np.ndarray, k_from: int, k_to: int,
                      actuator: FaultChannel) -> np.ndarray:
    """
    Return the plant over a controller outage: ``u = 0``, plus the actuator fault in force.

    Parameters
    ----------
    plant : Plant
        The follower's plant.
    dt : float
        Step [s] (scenario time of step k is ``k dt``, as :class:`FollowerAgent` computes it).
    x : array (n,)
        State at step ``k_from`` (the last one the follower published).
    k_from, k_to : int
        Steps, ``k_from <= k_to``.
    actuator : FaultChannel
        The actuator faults of this follower; ``ubar[k] = 0 + delta_a(k dt, 0)``.

    Returns
    -------
    ndarray (n,)
        The state at step ``k_to``.

    """
    if k_to < k_from:
        raise ValueError(f'cannot advance backwards from step {k_from} to {k_to}')
    p = DiscretePlant(plant, dt, x)
    zero = np.zeros(plant.m)
    for k in range(int(k_from), int(k_to)):
        ubar, _ = actuator.apply(k * p.dt, zero)
        p.step(ubar)
    return p.x.copy()


def leader_state_at(scenario: Scenario, dt: float, k: int) -> np.ndarray:
    """
    Return the leader's ``x0[k]`` (n,) from the scenario's ``x0[0]``.

    Exactly the state an uninterrupted leader holds at step ``k`` (the same steps in the same
    order).
    """
    from .agents import LeaderAgent

    if k < 0:
        raise ValueError(f'step must be >= 0, got {k}')
    agent = LeaderAgent(scenario, dt=dt)
    for _ in range(int(k)):
        agent.advance()
    return agent.x.copy()


def takeover_wait(now_ns: int, watching_since_ns: int, last_heard_ns: Optional[int],
                  others: int, matched: int, quiet_ns: int,
                  watch_ns: int = int(TAKEOVER_WATCH_S * 1e9)) -> Optional[str]:
    """
    Return why a restarted follower must not take over its plant yet, or None (it may).

    A restarted follower resumes its plant from the last state its earlier process published;
    while that process still publishes, its plant file still moves and two controllers would
    drive one robot. The new process therefore listens on its own shared topic (publishing
    nothing there itself) and takes over only when it has listened for ``watch_ns`` (discovery),
    has matched every other publisher of the topic that the graph shows (``others``, of which
    its listener matched ``matched``), and has heard none of them for more than ``quiet_ns``
    (``stale_after`` steps, the liveness rule of a neighbor, but at least
    :data:`TAKEOVER_QUIET_S`: a starved original is not gone). A process killed with SIGKILL stays
    in the graph for the DDS lease (about 20 s with Fast DDS's defaults), so a silent publisher
    in the graph does not block; a live, publishing one does.

    Parameters
    ----------
    now_ns : int
        The follower's clock.
    watching_since_ns : int
        When it started listening.
    last_heard_ns : int or None
        When (the follower's clock) it last received a shared vector from another process
        (None: never). A receipt time, not the sample's stamp: a starved original publishes
        late steps with old stamps and is still running.
    others, matched : int
        Other publishers of the topic in the graph; those the listener matched.
    quiet_ns : int
        Silence that makes the other process gone (> 0; the caller applies the floor
        :data:`TAKEOVER_QUIET_S`).
    watch_ns : int
        The observation window.

    """
    listened = int(now_ns) - int(watching_since_ns)
    if listened < watch_ns:
        return (f'listening on its shared topic for {watch_ns * 1e-9:g} s first '
                f'({listened * 1e-9:.1f} s so far)')
    if matched < others:
        return (f'{others} other publisher(s) of its shared topic, {matched} matched so far '
                '(discovery)')
    if last_heard_ns is not None and int(now_ns) - int(last_heard_ns) <= quiet_ns:
        return (f'another process still publishes its shared vector (last sample '
                f'{(int(now_ns) - int(last_heard_ns)) * 1e-9:.2f} s old): the process it '
                'replaces is still running')
    return None


class FaultEstimateCheck:
    """
    The ``large fault estimate`` verdict of a follower that estimates faults.

    WARN once the Euclidean norm of any of its fault estimates (``delta_s_hat``, ``d_a_hat``,
    ...: each an n-vector) exceeds ``threshold``, and again each time the largest norm has grown
    by ``grow`` times the one last reported (so that the status shows an estimate that keeps
    growing -- a sensor ramp's -- at most a few times: 3, 4.5, 6.75, ...); OK again once every
    norm is below ``clear * threshold`` (hysteresis: an estimate hovering at the threshold does
    not turn into a stream of events).

    Parameters
    ----------
    threshold : float
        ``fault_estimate_warn`` (> 0, finite).
    clear : float
        Fraction of ``threshold`` below which the WARN clears (0 < clear <= 1).
    grow : float
        Factor (> 1) by which the largest norm must grow past the one last reported to be
        reported again while it is large.

    """

    def __init__(self, threshold: float = FAULT_ESTIMATE_WARN,
                 clear: float = FAULT_ESTIMATE_CLEAR,
                 grow: float = FAULT_ESTIMATE_GROW) -> None:
        threshold = float(threshold)
        if not (np.isfinite(threshold) and threshold > 0):
            raise ValueError(f'fault_estimate_warn must be a finite number > 0, got {threshold}')
        if not 0 < clear <= 1:
            raise ValueError(f'clear must be in (0, 1], got {clear}')
        if not grow > 1:
            raise ValueError(f'grow must be > 1, got {grow}')
        self.threshold = threshold
        self.clear = float(clear) * threshold
        self.grow = float(grow)
        self.large = False
        self.reported = 0.0    # the largest norm last reported (while large)
        self.current: Optional[tuple] = None   # (label, norm): the largest estimate judged last

    def update(self, estimates: dict) -> Optional[tuple]:
        """
        Judge ``{label: estimate (n,)}``; return ``(large, label, norm)`` to report, else None.

        To report: a change (large, or small again), or a large norm ``grow`` times the one last
        reported. ``label`` and ``norm`` are those of the largest estimate. A non-finite
        estimate (NaN, inf) counts as infinitely large: it is the largest whatever the order,
        it warns (once), and it never clears the WARN.
        """
        if not estimates:
            return None

        def norm(v):
            x = float(np.linalg.norm(v))
            return x if np.isfinite(x) else float('inf')
        top, label = max((norm(v), lb) for lb, v in estimates.items())
        self.current = (label, top)
        if not self.large and top > self.threshold or \
                self.large and math.isfinite(self.reported) and top >= self.grow * self.reported:
            self.large, self.reported = True, top
            return True, label, top
        if self.large and top < self.clear:
            self.large = False
            return False, label, top
        return None


__all__ = ['LivenessTracker', 'LivenessEvent', 'LeaderModel', 'advance_open_loop',
           'leader_state_at', 'takeover_wait', 'FaultEstimateCheck', 'STALE_AFTER_STEPS',
           'STALE', 'RETURNED', 'TAKEOVER_WATCH_S', 'TAKEOVER_QUIET_S', 'FAULT_ESTIMATE_WARN',
           'FAULT_ESTIMATE_CLEAR', 'FAULT_ESTIMATE_GROW']
