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

"""``resilient-mas plot``: paper-style figures (Figs. 2-7) from recordings (MCAP)."""
from .report import load_runs
from ..recording.analysis import plot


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
