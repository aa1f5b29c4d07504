"""``resilient-mas`` subcommands that play recordings: ``replay``.

Kept light: argument definitions only; the ROS side is imported when a command runs. (``plot``
and ``report``, which only read recordings, are registered by ``cli_analysis``.)
"""


def add_replay_arguments(parser):
    """Options of ``replay`` (shared by ``resilient-mas replay`` and the ``replay`` script)."""
    parser.add_argument('file', metavar='FILE.mcap', help='recording to play')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor (2 = twice as fast; default 1)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='SECONDS',
                        help='start this many seconds after the first recorded message')
    parser.add_argument('--loop', action='store_true', help='play again and again')
    parser.add_argument('--topics', default='', metavar='REGEX',
                        help='play only topics that fully match (default: all)')
    parser.add_argument('--exclude', default='', metavar='REGEX',
                        help='do not play topics that fully match')
    parser.add_argument('--prefix', default='', metavar='NS',
                        help='publish /t as NS/t (e.g. /replay), next to a live system')
    parser.add_argument('--clock', type=float, nargs='?', const=40.0, default=0.0,
                        metavar='HZ', help='publish /clock (rosgraph_msgs/Clock) at HZ '
                        '(default 40 if given): scenario time if the recording holds the '
                        'run start (/mas/start), else recorded time')
    parser.add_argument('--delay', type=float, default=1.0, metavar='SECONDS',
                        help='wait after creating the publishers, for discovery (default 1)')
    parser.add_argument('--wait-subscribers', type=int, default=0, metavar='N',
                        help='before playing, wait until every publisher has N subscribers')
    parser.add_argument('--wait-timeout', type=float, default=20.0, metavar='SECONDS',
                        help='give up waiting for subscribers after this long (error)')
    parser.add_argument('--depth', type=int, default=10000,
                        help='publisher history depth (default 10000)')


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
