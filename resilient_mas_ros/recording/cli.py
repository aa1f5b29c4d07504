"""``resilient-mas`` subcommands that play recordings: ``replay``.

Kept light: the options are defined in :mod:`.playback`; the ROS side is imported when a command
runs. (``plot``
and ``report``, which only read recordings, are registered by ``cli_analysis``.)
"""
from .playback import add_replay_arguments


def _replay(args):
    from ..nodes.replay import run
    return run(args, prog='resilient-mas replay')


def register(subparsers):
    """Add this module's subcommands to the ``resilient-mas`` parser."""
    p = subparsers.add_parser(
        'replay', help='republish a recording with its original timing',
        description='Republish the topics of an MCAP recording with the original timing '
                    '(log-time deltas). A truncated file (killed recorder) plays up to its '
                    'last complete chunk, with a warning.')
    add_replay_arguments(p)
    p.set_defaults(func=_replay)

    # -- further subcommands on recordings: add their parsers here ----------------------------
