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

"""``resilient-mas repair``: make a killed recorder's file complete, so every reader opens it."""


def _repair(args):
    import sys

    from ..recording.mcap_io import RecordingError
    from ..recording.repair import repair_recording
    try:
        before, after = repair_recording(args.file, args.out)
    except (FileNotFoundError, RecordingError) as exc:
        print(f'resilient-mas repair: error: {exc}', file=sys.stderr)
        return 2
    state = 'was complete' if before.complete else f'was incomplete ({before.problem})'
    print(f'{args.file} {state}; wrote {args.out or args.file}: {after.message_count} '
          f'messages on {len(after.topics)} topics, complete')
    return 0


def register(subparsers):
    """Add the ``repair`` subcommand to the ``resilient-mas`` parser."""
    p = subparsers.add_parser(
        'repair', help="make a killed recorder's file complete, so every reader opens it",
        description='Rewrite a recording whose recorder was killed (no summary, no footer) as '
                    'a complete MCAP file: every message up to the last complete chunk, the '
                    'schemas, channels, metadata and attachments, plus indexes, summary and '
                    'the rosbag2 metadata record, so that rosbags and rosbag2 open it. '
                    'In place (through a temporary file) unless --out is given.')
    p.add_argument('file', metavar='FILE.mcap', help='the recording to repair')
    p.add_argument('--out', metavar='NEW.mcap', help='write the repaired file here instead')
    p.set_defaults(func=_repair)
