"""``resilient-mas plot`` and ``resilient-mas report``: figures and index reports from MCAP."""
import json
import sys

from .core.metrics import ratio_to_standard


def register(sub):
    """Add the ``plot`` and ``report`` subcommands."""
    p = sub.add_parser('report', help='index statistics, faults and estimates of recordings')
    p.add_argument('files', nargs='+', metavar='FILE.mcap',
                   help='one or more recordings (e.g. the proposed and the standard run)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_report)
    p = sub.add_parser('plot', help='paper-style figures (Figs. 2-7) from recordings')
    p.add_argument('files', nargs='+', metavar='FILE.mcap')
    p.add_argument('--out', required=True, metavar='DIR', help='where the PNG files go')
    p.set_defaults(func=cmd_plot)


def _load(files):
    from .recording.analysis import load_run
    from .recording.mcap_io import RecordingError

    runs = []
    for f in files:
        try:
            r = load_run(f)
        except (RecordingError, FileNotFoundError) as exc:
            raise FileNotFoundError(str(exc)) from None
        if not r.complete:
            print(f'warning: {r.problem or f"{f} is incomplete"}; using what it holds',
                  file=sys.stderr)
        runs.append(r)
    return runs


def cmd_report(args):
    """Print the report (or one JSON object with a ``runs`` list)."""
    from .recording.analysis import print_report, report

    reps = [report(r) for r in _load(args.files)]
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


def cmd_plot(args):
    """Write the figures; print their paths."""
    from .recording.analysis import plot

    for p in plot(_load(args.files), args.out):
        print(p)
    return 0
