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
The report of recorded runs as text: what ``resilient-mas report`` prints and report.txt holds.

Reads the JSON-ready reports of :func:`.analysis.report`; a status that changed more often than
``STATUS_LINES`` is one line of summary (every change stays in report.json).
"""
import sys

from ..core.metrics import ratio_to_standard

STATUS_LINES = 3   # a status with more changes is one summary line (each event: report.json)


def _print_status(r, f):
    events = r.get('status_events', [])
    summary = {s['name']: s for s in r['status_summary']}
    for name, s in summary.items():
        if s['changes'] > STATUS_LINES:
            longest = '' if s['longest_from_s'] is None else \
                f', longest {s["longest_s"]:.2f} s from t = {s["longest_from_s"]:.2f} s'
            last = s['last']
            print(f'   status {name}: {s["changes"]} changes, {s["not_ok"]} of them to '
                  f'WARN/ERROR, {s["not_ok_s"]:.2f} s not OK in all{longest}; last '
                  f'{last["level"]}: {last["message"]} (each change in report.json)', file=f)
            continue
        for e in (e for e in events if e['name'] == name):
            when = 'before the start' if e['t_s'] is None else f'at t = {e["t_s"]:.2f} s'
            print(f'   status {e["level"]} {when}: {e["name"]}: {e["message"]}', file=f)


def print_report(reps, file=None):
    """Human-readable report of one or more runs."""
    f = file or sys.stdout
    for r in reps:
        print(f'== {r["file"]}: {r["scenario"]}, protocol {r["protocol"]}, mode {r["mode"]}, '
              f'seed {r["seed"]}, package {r["package_version"]}', file=f)
        if not r['complete']:
            print(f'   warning: {r["problem"] or "incomplete recording"}', file=f)
        if r.get('tainted'):
            print(f'   TAINTED: this run cannot be trusted ({len(r["taint_reasons"])} reasons):',
                  file=f)
            for why in r['taint_reasons'][:10]:
                print(f'     - {why}', file=f)
        print(f'   steps recorded {r["steps_recorded"]} of {r["steps_expected"]} (telemetry at '
              f'{r["telemetry_rate"]:g} Hz: every {r["telemetry_every"]} step(s) and the '
              'last)', file=f)
        if r.get('every_kth_step', 1) > 1:
            print(f'   (a long run: read at every {r["every_kth_step"]}th recorded step and the '
                  'last, so that memory stays bounded; the statistics are over those steps)',
                  file=f)
        if 'index_mean_last_third' in r:
            print(f'   index: mean over last third {r["index_mean_last_third"]:.4f}, final '
                  f'{r["index_final"]:.4f}, max {r["index_max"]:.4f}', file=f)
            for tr in r['tracking']:
                print(f'   follower {tr["agent"]}: |error| rms over last third '
                      + ', '.join(f'{v:.4f}' for v in tr['rms_last_third']), file=f)
        _print_status(r, f)
        for g in r.get('gaps', []):
            print(f'   gap: follower {g["agent"]} has no samples from t = {g["from_s"]:.2f} s '
                  f'to {g["to_s"]:.2f} s ({g["steps"]} steps: an outage, or lost samples)',
                  file=f)
        for fo in r['fault_onsets']:
            dur = 'forever' if fo['duration'] is None else f'{fo["duration"]:g} s'
            gone = '' if fo['in_force_at_end'] else ' (cleared or replaced before the end)' \
                if fo.get('removed_at_s') is None else \
                f' (cleared or replaced at t = {fo["removed_at_s"]:.2f} s)'
            print(f'   fault: follower {fo["agent"]} {fo["channel"]} {fo["profile"]} on '
                  f'{fo["components"]} from t = {fo["onset"]:g} s, {dur}{gone}', file=f)
        for e in r['estimates']:
            rms = e['rms_error_last_third']
            print(f'   estimate follower {e["agent"]}: {e["estimate"]} vs {e["truth"]}: rms '
                  f'error {rms if rms is None else round(rms, 4)} (truth rms '
                  f'{e["rms_truth_last_third"] and round(e["rms_truth_last_third"], 4)})',
                  file=f)
        h = r.get('hinf_empirical')
        if h and 'ratio' in h:
            print(f'   H-infinity, this run\'s own faults: ||w|| / ||d|| = {h["ratio"]:.4f} '
                  f'(certified gamma {h["gamma"]:.4f}); ||w|| = {h["measured_w"]:.4f} <= bound '
                  f'{h["bound_w"]:.4f} = sqrt(gamma^2 ||d||^2 + x_T(0)\' P x_T(0)), the run '
                  'starting from a nonzero error', file=f)
            print(f'   (what gamma bounds: {h["statement"]})', file=f)
        elif h:
            print(f'   H-infinity check unavailable: {h["unavailable"]}', file=f)
    if len(reps) > 1:
        base = [r for r in reps if r['protocol'] == 'standard']
        for r in reps:
            if base and r['protocol'] != 'standard' and 'index_mean_last_third' in r:
                print(f'ratio {r["protocol"]} / standard (mean over last third): '
                      f'{ratio_to_standard(r, base[0]):.3f}',
                      file=f)
