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

"""``resilient-mas report``: index statistics, faults and estimates of recordings (MCAP)."""
import json
import sys

from ..core.metrics import ratio_to_standard
from ..recording.analysis import load_run, print_progress, report
from ..recording.mcap_io import RecordingError
from ..recording.report_text import print_report


def register(sub):
    """Add the ``report`` subcommand."""
    p = sub.add_parser('report', help='index statistics, faults and estimates of recordings')
    p.add_argument('files', nargs='+', metavar='FILE.mcap',
                   help='one or more recordings (e.g. the proposed and the standard run)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_report)


def load_runs(files):
    """
    Return the recordings as RunSeries.

    Warns about incomplete ones, one-line errors for bad files.
    """
    runs = []
    for f in files:
        try:
            r = load_run(f, progress=print_progress(f))
        except (RecordingError, FileNotFoundError) as exc:
            raise FileNotFoundError(str(exc)) from None
        if not r.complete:
            print(f'warning: {r.problem or f"{f} is incomplete"}; using what it holds',
                  file=sys.stderr)
        runs.append(r)
    return runs


def cmd_report(args):
    """Print the report (or one JSON object with a ``runs`` list)."""
    reps = [report(r) for r in load_runs(args.files)]
    if args.json:
        obj = {'runs': reps}
        std = [r for r in reps if r['protocol'] == 'standard']
        main = [r for r in reps if r['protocol'] != 'standard']
        if std and main and 'index_mean_last_third' in std[0] and \
                'index_mean_last_third' in main[0]:
            obj['ratio_to_standard'] = ratio_to_standard(main[0], std[0])
        print(json.dumps(obj))
    else:
        print_report(reps)
    return 0
