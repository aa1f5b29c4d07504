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
``resilient-mas`` command line: one entry point, subcommands registered by modules.

Each module in ``SUBCOMMAND_MODULES`` provides ``register(subparsers)``, which adds its
subcommands and sets ``func(args) -> int`` on them. Errors the user can fix (bad scenario, bad
file) are printed as one line and exit with status 2; no tracebacks.
"""
import argparse
import importlib
import sys

from ..core.errors import ResilientMasError

SUBCOMMAND_MODULES = (      # one module per verb, in the order ``--help`` lists them
    'resilient_mas_ros.cli.design',
    'resilient_mas_ros.cli.simulate',
    'resilient_mas_ros.cli.certify',    # measured L2 ratio against the H-infinity certificate
    'resilient_mas_ros.cli.sweep',      # parameter studies (resilient_mas_ros.study)
    'resilient_mas_ros.cli.inject',
    'resilient_mas_ros.cli.watch',      # a terminal dashboard of a running team
    'resilient_mas_ros.cli.report',     # from recordings
    'resilient_mas_ros.cli.plot',       # from recordings
    'resilient_mas_ros.cli.replay',     # republishes a recording (starts a node)
    'resilient_mas_ros.cli.repair',     # completes a killed recorder's file
)


def build_parser():
    """Return the argparse parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog='resilient-mas',
        description='Resilient adaptive and H-infinity leader-follower control '
                    '(Chen et al. 2019).')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and name.startswith(exc.name):
                continue   # that part of the package is not built yet
            raise
        mod.register(sub)
    return parser


def main(argv=None):
    """Entry point of the ``resilient-mas`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ResilientMasError, OSError) as exc:
        msg = ' '.join(str(exc).split())   # one line, always (solver messages span several)
        print(f'resilient-mas {args.command}: error: {msg}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
