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
Turn a recording of a run back into time series, an index report and the paper's figures.

The run's own description comes from the file: the start signal on ``/mas/start`` (start
stamp, step, protocol, state names, index components), the scenario attachment and the run
metadata. Samples are aligned by step ``k = (stamp - start_ns) / dt_ns``; a truncated file
gives the steps it holds (``complete`` False), never an exception from deep inside. A run made
with a reduced ``telemetry_rate`` (the start signal says it) gives series on its telemetry
steps only (every ``telemetry_every``-th step and the last), so ``t`` holds those times.
"""
from dataclasses import dataclass, field
import json
from pathlib import Path
import sys

import numpy as np
import yaml

from .cdr import cdr_diagnostic_array, cdr_joint_state, cdr_string
from .integrity import taint_reasons
from .mcap_io import DESIGN_ATTACHMENT, RecordingError, RecordingReader, SCENARIO_ATTACHMENT
from .. import topics
from ..core.metrics import index_statistics, last_third, performance_index, tracking_statistics
from ..core.protocols import registered_class, true_signal
from ..core.scenario import parse_scenario
from ..core.status_events import StatusEvents, summarize as summarize_status


@dataclass
class RunSeries:
    """
    Series of one recorded run, shaped like a SimResult: N followers, T steps, n states.

    ``x`` (N, T, n) ground truth, ``x0`` (T, n), ``xbar`` measurements, ``shared`` the shared
    vectors (xhat for Theorems 2-4), ``delta_s`` (N, T, n) and ``delta_a`` (N, T, m) applied
    faults, ``estimates`` label -> (N, T, n); NaN where a sample is missing. ``index`` (T,)
    on the steps where all agents are present. ``t`` holds the times of the steps kept: the
    telemetry steps (every step at the full telemetry rate), unless the run was longer than
    MAX_SERIES_VALUES allows: then every ``stride``-th of them, and the last.
    """

    path: str
    protocol: str
    mode: str
    scenario_name: str
    start: dict
    t: np.ndarray
    x0: np.ndarray
    x: np.ndarray
    xbar: np.ndarray
    delta_s: np.ndarray
    delta_a: np.ndarray
    estimates: dict
    index: np.ndarray
    index_components: tuple
    state_names: tuple
    input_names: tuple
    complete: bool
    problem: str
    run_info: dict = field(default_factory=dict)
    scenario_text: str = ''
    design: dict = None
    fault_sets: dict = field(default_factory=dict)     # agent -> list of (log_time, set)
    events: list = field(default_factory=list)
    event_log_times: list = field(default_factory=list)   # log time of each of ``events``
    shared: np.ndarray = None
    stride: int = 1        # series hold every stride-th telemetry step (and the last): load_run
    status_events: list = field(default_factory=list)   # /diagnostics changes (status_events)
    _scenario: object = field(default=None, repr=False, compare=False)   # recorded_scenario()


def recorded_scenario(run):
    """
    Return the scenario ``run`` recorded, parsed once per run (None when it recorded none).

    ``run``: a :class:`RunSeries` or any object with ``scenario_text``. Raises ValueError (as
    ``parse_scenario``) when the recorded text does not parse.
    """
    if not run.scenario_text:
        return None
    sc = getattr(run, '_scenario', None)
    if sc is None:
        sc = run._scenario = parse_scenario(yaml.safe_load(run.scenario_text))
    return sc


# At most this many values per recorded series (steps x followers x states) are kept: a longer
# run is read at every s-th step (``RunSeries.stride``, the report says so), so the report's
# memory stays bounded however long the run was. 2**21 values = 16 MiB per series; a 4-follower
# run of the paper's plant keeps every step up to 131,072 steps (21 min at 100 Hz).
MAX_SERIES_VALUES = 2 ** 21
PROGRESS_EVERY = 200_000   # messages between progress reports on long recordings


def _first_start(reader):
    """Return the run's start signal: the first message on /mas/start (latched, recorded first)."""
    for m in reader.messages({topics.START}):
        return json.loads(cdr_string(m.data))
    return None


def print_progress(path, file=None):
    """Return a ``progress`` callback for :func:`load_run` that prints one line per call."""
    def show(done, total):
        of = f' of {total:,} ({100 * done / total:.0f} %)' if total else ''
        print(f'reading {path}: {done:,} messages{of}', file=file or sys.stderr, flush=True)
    return show


def load_run(path, progress=None, max_values=MAX_SERIES_VALUES):
    """
    Read one recording into a :class:`RunSeries` (raises RecordingError/FileNotFoundError).

    Reads the file once, message by message, into arrays allocated up front (their size is
    known from the start signal), so memory does not depend on how many messages there are.
    The rows are the telemetry steps of the run (see core.telemetry); a run with more than
    ``max_values`` values per series is read at every ``stride``-th of them and the last one.
    ``progress(done, total)`` is called every PROGRESS_EVERY messages (``total`` from the
    file's index, None for a file without one).
    """
    reader = RecordingReader(path)
    summ = reader.summary()
    start = _first_start(reader)
    if start is None:
        raise RecordingError(f'{path}: no start signal ({topics.START}) recorded: not a run of '
                             'this system, or the recorder stopped before the run started')
    N = int(start['num_followers'])
    names = tuple(start['state_names'])
    n = len(names)
    start_ns, dt_ns, steps = int(start['start_ns']), int(start['dt_ns']), int(start['steps'])
    # the telemetry steps (every telemetry_every-th and the last: core.telemetry), of which a
    # long run keeps every stride-th
    every = int(start.get('telemetry_every', 1))
    recorded = steps // every + 1 + (steps % every > 0)     # len(telemetry_steps(...))
    stride = max(1, -(-recorded * N * n // max_values))
    step_stride = every * stride
    kept = np.arange(0, steps + 1, step_stride)
    if kept[-1] != steps:
        kept = np.append(kept, steps)
    T = len(kept)

    def row(stamp_ns):
        """Row of a sample stamped ``stamp_ns`` (None: not a kept step of this run)."""
        d = stamp_ns - start_ns
        if d % dt_ns:
            return None
        k = d // dt_ns
        if 0 <= k <= steps and k % step_stride == 0:
            return k // step_stride
        return T - 1 if k == steps else None

    x0 = np.full((T, n), np.nan)
    series = {'x': np.full((N, T, n), np.nan), 'xbar': np.full((N, T, n), np.nan),
              'shared': np.full((N, T, n), np.nan)}
    want = {topics.LEADER_STATE: ('x0', 0)}
    for i in range(1, N + 1):
        want[topics.follower_topic(i, topics.EVAL_GROUND_TRUTH)] = ('x', i)
        want[topics.follower_topic(i, topics.MEASURED_STATE)] = ('xbar', i)
        want[topics.follower_topic(i, topics.SHARED)] = ('shared', i)
        want[topics.follower_topic(i, topics.EVAL_FAULT)] = ('fault', i)
        want[topics.follower_topic(i, topics.EVAL_ESTIMATES)] = ('est', i)
    fault_topics = {topics.follower_topic(i, topics.FAULTS): i for i in range(1, N + 1)}
    fault = est = None                   # (N, T, width) arrays, made at their first sample
    fault_names = est_names = None
    fault_sets, events, event_log_times = {}, [], []
    status = StatusEvents()
    read = set(want) | set(fault_topics) | {topics.INJECTOR_EVENTS, topics.DIAGNOSTICS}
    total = sum(info.count for t, info in summ.topics.items() if t in read) or None
    for count, m in enumerate(reader.messages(read), 1):
        if progress is not None and count % PROGRESS_EVERY == 0:
            progress(count, total)
        if m.topic in fault_topics:
            fault_sets.setdefault(fault_topics[m.topic], []).append(
                (m.log_time, json.loads(cdr_string(m.data))))
            continue
        if m.topic == topics.INJECTOR_EVENTS:
            events.append(json.loads(cdr_string(m.data)))
            event_log_times.append(m.log_time)
            continue
        if m.topic == topics.DIAGNOSTICS:
            for st in cdr_diagnostic_array(m.data):
                status.feed(round((st.stamp_ns - start_ns) * 1e-9, 3)
                            if st.stamp_ns >= start_ns else None, st.name, st.level, st.message)
            continue
        msg = cdr_joint_state(m.data)
        k = row(msg.stamp_ns)
        if k is None:
            continue
        kind, i = want[m.topic]
        v = msg.position
        if kind == 'x0':
            x0[k] = v
        elif kind == 'fault':
            if fault is None:
                fault_names = list(msg.name)
                fault = np.full((N, T, len(v)), np.nan)
            fault[i - 1, k, :len(v)] = v[:fault.shape[2]]
        elif kind == 'est':
            if est is None:
                est_names = list(msg.name)
                est = np.full((N, T, len(v)), np.nan)
            est[i - 1, k, :len(v)] = v[:est.shape[2]]
        else:
            series[kind][i - 1, k] = v
    x = series['x']
    inames = tuple(s.split('/', 1)[1] for s in (fault_names or []) if s.startswith('actuator/'))
    m_in = len(inames)
    if fault is None:
        ds, da = np.full((N, T, n), np.nan), np.full((N, T, 0), np.nan)
    else:
        ds, da = fault[:, :, :n], fault[:, :, n:n + m_in]
    estimates = {}
    if est_names:
        labels = list(dict.fromkeys(s.split('/', 1)[0] for s in est_names))
        for li, lb in enumerate(labels):
            estimates[lb] = est[:, :, li * n:(li + 1) * n]
    comps = list(start['index_components'])
    index = performance_index(x, x0, comps)   # NaN where a sample is missing
    scen = summ.attachments.get(SCENARIO_ATTACHMENT, b'').decode('utf-8', 'replace')
    design = summ.attachments.get(DESIGN_ATTACHMENT)
    return RunSeries(
        path=str(path), protocol=start.get('protocol', ''), mode=start.get('mode', ''),
        scenario_name=start.get('scenario', ''), start=start, t=kept * dt_ns * 1e-9,
        x0=x0, x=x, xbar=series['xbar'], delta_s=ds, delta_a=da, estimates=estimates,
        index=index, index_components=tuple(comps), state_names=names, input_names=inames,
        complete=bool(reader.complete) and not reader.problem, problem=reader.problem,
        run_info=summ.run_info, scenario_text=scen,
        design=json.loads(design) if design else None, fault_sets=fault_sets, events=events,
        event_log_times=event_log_times, shared=series['shared'], stride=stride,
        status_events=status.events)


def _valid(series):
    return np.isfinite(series.index)


def _rms(a):
    a = a[np.all(np.isfinite(a), axis=-1)] if a.ndim > 1 else a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a ** 2))) if a.size else None


def estimate_truths(run):
    """
    ``{label: (truth, signal (N, T, n))}``: the true fault each recorded estimate tracks.

    Which truth is the protocol class's (``truths``: delta_s_hat vs delta_s for Theorems 2-4,
    d_s_hat vs F_o delta_s for Theorem 1, d_a_hat vs B delta_a for Theorem 3). Design gains
    come from the recorded design only (a reader never designs: without it such an estimate
    is not scored); B from the recorded scenario. A protocol not registered here: none.
    """
    cls = registered_class(run.protocol)
    if cls is None or not run.estimates:
        return {}
    wanted = [(lb, expr) for lb, expr in cls.truths.items() if lb in run.estimates]
    names = {expr.split()[0] for _, expr in wanted if len(expr.split()) == 2}
    matrices = {}
    for name in names:
        if name == 'B' and run.scenario_text:
            try:
                matrices['B'] = recorded_scenario(run).plant.B
            except ValueError:
                pass
        elif name != 'B' and run.design is not None and run.design.get(name) is not None:
            matrices[name] = np.array(run.design[name], dtype=float)
    out = {}
    for lb, expr in wanted:
        signal = true_signal(expr, run.delta_s, run.delta_a, matrices)
        if signal is not None:
            out[lb] = (expr, signal)
    return out


def estimate_errors(run):
    """
    Score the fault estimates against the true faults (:func:`estimate_truths`).

    One row per agent and estimate: the RMS error and the truth's RMS over the last third.
    """
    out = []
    last = last_third(run.t)
    for est_name, (true_name, true) in estimate_truths(run).items():
        est = run.estimates[est_name]
        for i in range(est.shape[0]):
            e = est[i, last] - true[i, last]
            out.append({'agent': i + 1, 'estimate': est_name, 'truth': true_name,
                        'rms_error_last_third': _rms(e),
                        'rms_truth_last_third': _rms(true[i, last])})
    return out


def hinf_empirical(run):
    """
    For a Theorem 2/4 run: the L2 ratio of the run's own fault signals (see core.l2gain).

    ``ratio`` = sqrt(int |w|^2 / int |d|^2) over the run, with w from the recorded errors
    e = xbar - xhat - delta_hat, delta_tilde = delta_s - delta_hat and d from the applied
    faults; beside it gamma and the certified bound on sqrt(int |w|^2), which adds the
    initial-error term x_T(0)^T P x_T(0) (the run does not start from zero error). None for
    other protocols, or when the recording lacks what is needed (the reason is given).
    """
    from ..core import l2gain

    cls = registered_class(run.protocol)
    if cls is None or not cls.hinf_channels:
        return None
    out = {'statement': l2gain.STATEMENT}
    d = run.design or {}
    if d.get('F1') is None or not run.scenario_text or 'delta_s_hat' not in run.estimates:
        out['unavailable'] = 'the recording lacks the design, the scenario or delta_s_hat'
        return out
    try:
        sc = recorded_scenario(run)
    except ValueError as exc:
        out['unavailable'] = f'recorded scenario unreadable: {exc}'
        return out
    F1, F2 = np.array(d['F1']), np.array(d['F2'])
    st, B = sc.design, sc.plant.B
    if run.delta_a.shape[-1] != B.shape[1]:
        out['unavailable'] = 'applied actuator faults not recorded'
        return out
    cert = d.get('hinf_certificate') or {}
    gamma = cert.get('gamma')
    Qt = l2gain.performance_weight(F1, F2, st.Qbar, st.Rbar)
    P = None
    if gamma:
        from ..core.certificate import closed_loop_f1
        P = l2gain.storage_matrix(closed_loop_f1(sc.plant.A, F1, F2), Qt, gamma)
    r = l2gain.empirical_ratio(run.t, run.xbar, run.shared, run.estimates['delta_s_hat'],
                               run.delta_s, run.delta_a, B, Qt, gamma, P)
    out.update(r, gamma=gamma)
    return out


def fault_onsets(run):
    """
    Return every fault any follower was given during the run.

    Every fault any follower was given during the run (scheduled or live), in order of first
    appearance; ``in_force_at_end`` False for faults cleared or replaced later.
    """
    out = []
    # a fault set changes with an accepted command, whose event says the scenario time: the
    # nearest in log time (within a second) dates a change
    accepted = [(lt, e['t']) for lt, e in zip(run.event_log_times, run.events)
                if e.get('event') == 'accepted' and isinstance(e.get('t'), (int, float))]

    def scenario_time(log_time):
        near = min(accepted, key=lambda a: abs(a[0] - log_time), default=None)
        return None if near is None or abs(near[0] - log_time) > 10**9 else float(near[1])

    for agent, sets in sorted(run.fault_sets.items()):
        seen, gone = {}, {}
        for log_time, fs in sets:
            now = {(ch, json.dumps(f, sort_keys=True)): f for ch in ('sensor', 'actuator')
                   for f in fs.get('faults', {}).get(ch, [])}
            for key, f in now.items():
                seen.setdefault(key, f)
                gone.pop(key, None)
            for key in seen:
                if key not in now:
                    gone.setdefault(key, log_time)   # the first set without it
        for (ch, key), f in seen.items():
            until = gone.get((ch, key))
            out.append({'agent': agent, 'channel': ch, 'profile': f.get('profile'),
                        'components': f.get('components'), 'onset': f.get('onset'),
                        'duration': f.get('duration'), 'in_force_at_end': until is None,
                        'removed_at_s': None if until is None else scenario_time(until),
                        'spec': f})
    return out


def gaps(run):
    """
    Return the steps a follower has no sample of, between samples (an outage, a lost stretch).

    A list of ``{'agent', 'from_s', 'to_s', 'steps'}`` (``to_s``: its first step back).
    """
    out = []
    for i in range(run.x.shape[0]):
        ok = np.all(np.isfinite(run.x[i]), axis=-1)
        have = np.flatnonzero(ok)
        if have.size < 2:
            continue
        missing = np.flatnonzero(~ok[have[0]:have[-1] + 1]) + have[0]
        if not missing.size:
            continue
        starts = missing[np.r_[True, np.diff(missing) > 1]]
        ends = missing[np.r_[np.diff(missing) > 1, True]] + 1
        for a, b in zip(starts, ends):
            out.append({'agent': i + 1, 'from_s': float(run.t[a]), 'to_s': float(run.t[b]),
                        'steps': int(b - a)})
    return out


def planned_outages(run):
    """Return the followers whose outage the run planned (``--outage``), from its record."""
    text = str(run.run_info.get('planned_outages') or '')
    return sorted(int(x) for x in text.split(',') if x.strip().isdigit())


def report(run):
    """JSON-ready report of one run."""
    ok = _valid(run)
    rep = {'file': run.path, 'protocol': run.protocol, 'mode': run.mode,
           'scenario': run.scenario_name, 'seed': run.start.get('seed'),
           'complete': run.complete, 'problem': run.problem,
           'steps_recorded': int(ok.sum()), 'steps_expected': len(run.t),
           'every_kth_step': run.stride,
           'telemetry_every': int(run.start.get('telemetry_every', 1)),
           'telemetry_rate': run.start.get('telemetry_rate',
                                           1e9 / int(run.start.get('dt_ns', 1))),
           'package_version': run.run_info.get('version'),
           'command_line': run.run_info.get('run_command') or run.run_info.get('command_line'),
           'recorder_command_line': run.run_info.get('command_line'),
           'design_fingerprint': (run.design or {}).get('fingerprint')}
    if ok.any():
        rep.update(index_statistics(run.t[ok], run.index[ok]))
        rep['tracking'] = tracking_statistics(run.t[ok], run.x[:, ok], run.x0[ok],
                                              run.index_components)
    rep['gaps'] = gaps(run)
    rep['status_events'] = run.status_events
    rep['planned_outages'] = planned_outages(run)
    rep['taint_reasons'] = taint_reasons(
        {'steps_scored': rep['steps_recorded'], 'steps_expected': rep['steps_expected'],
         'outages': [dict(g, missing=[f'follower {g["agent"]}']) for g in rep['gaps']],
         'status_events': run.status_events}, rep['planned_outages'])
    rep['tainted'] = bool(rep['taint_reasons'])
    rep['status_summary'] = summarize_status(run.status_events,
                                             float(run.t[-1]) if len(run.t) else None)
    rep['fault_onsets'] = fault_onsets(run)
    rep['live_commands'] = [e for e in run.events if e.get('event') == 'accepted']
    rep['estimates'] = estimate_errors(run)
    rep['hinf_empirical'] = hinf_empirical(run)
    return rep


def _rate(run):
    return run.start.get('telemetry_rate', 1e9 / int(run.start.get('dt_ns', 1)))


def plot(runs, out):
    """
    Draw the paper-style figure: a run against the standard one, faults.

    Paper-style figure of the first non-standard run against the standard one, plus the fault
    estimates against the true faults. Returns the PNG paths.
    """
    from ..plotting import plot_estimates, plot_run   # matplotlib: loaded only to plot

    out = Path(out)
    std = next((r for r in runs if r.protocol == 'standard'), None)
    main = next((r for r in runs if r.protocol != 'standard'), runs[0])
    paths = [plot_run(main, main.state_names, main.index_components,
                      out / f'{main.scenario_name}_{main.protocol}_{main.mode}.png',
                      standard=std if std is not main else None,
                      title=f'{main.scenario_name}: {main.protocol} ({main.mode}, recorded; '
                            f'telemetry {_rate(main):g} Hz)')]
    for r in runs:
        if r.estimates:
            paths.append(plot_estimates(r, out / f'{r.scenario_name}_{r.protocol}_estimates.png',
                                        estimate_truths(r)))
    return paths
