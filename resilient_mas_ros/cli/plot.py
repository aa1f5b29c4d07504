"""``resilient-mas plot``: paper-style figures (Figs. 2-7) from recordings (MCAP)."""
from ..recording.analysis import plot
from .report import load_runs


def register(sub):
    """Add the ``plot`` subcommand."""
    p = sub.add_parser('plot', help='paper-style figures (Figs. 2-7) from recordings')
    p.add_argument('files', nargs='+', metavar='FILE.mcap')
    p.add_argument('--out', required=True, metavar='DIR', help='where the PNG files go')
    p.set_defaults(func=cmd_plot)


def cmd_plot(args):
    """Write the figures; print their paths."""
    for p in plot(load_runs(args.files), args.out):
        print(p)
    return 0
