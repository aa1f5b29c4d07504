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
The fault injector's durable record of the live commands it accepted (no ROS here).

One JSON object per line, ``{"t": <scenario time it was accepted at, s>, "command": <the
normalized command, as the events report it>}``, appended and flushed as each set or clear is
accepted, so that a SIGKILL loses nothing the injector had answered. A restarted injector
replays the file onto the scenario's schedule (:func:`restore`) and is then in the state the
one it replaces was in: every fault in force, and every one scheduled, by the scenario or live.
Commands are stored normalized and without their signature: the file is the injector's own
(mode 0600, in the run directory), written after the command was verified.
"""
import json
import os
from pathlib import Path
from typing import List, Optional, Tuple, Union

from .fault_book import FaultBook
from .fault_commands import ClearCommand, CommandError, parse_command, SetCommand
from .plant import Plant


class JournalError(CommandError):
    """The journal cannot be read or written, or holds a line that is not a command."""


class CommandJournal:
    """Append-only record of accepted set and clear commands; see the module doc."""

    def __init__(self, path: Union[str, 'os.PathLike[str]']) -> None:
        self.path = Path(path)

    def entries(self) -> List[Tuple[float, dict]]:
        """Return ``[(t, command dict)]`` in the order accepted ([] when there is no file)."""
        try:
            text = self.path.read_text(encoding='utf-8')
        except FileNotFoundError:
            return []
        except OSError as exc:
            raise JournalError(f'cannot read the command journal {self.path}: {exc}') from None
        out = []
        lines = text.split('\n')
        for n, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                d = json.loads(line)
                out.append((float(d['t']), dict(d['command'])))
            except (ValueError, KeyError, TypeError) as exc:
                if n == len(lines):   # the last line cut short by a kill mid-write: not taken
                    break
                raise JournalError(f'{self.path} line {n} is not a journal entry: {exc}') \
                    from None
        return out

    def append(self, t: float, cmd: Union[SetCommand, ClearCommand]) -> None:
        """Record one accepted command (flushed to the kernel before it returns)."""
        line = json.dumps({'t': float(t), 'command': cmd.to_dict()}, allow_nan=False)
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
            with os.fdopen(fd, 'a', encoding='utf-8') as fh:
                fh.write(line + '\n')
        except OSError as exc:
            raise JournalError(f'cannot write the command journal {self.path}: {exc}') from None


def restore(journal: CommandJournal, book: FaultBook, plant: Plant, num_followers: int,
            value_limit: Optional[float] = None) -> List[str]:
    """
    Apply the journal's commands to ``book``, at the times they were accepted.

    Returns one summary line per command restored.

    :raises JournalError: a line that is not a valid command of this scenario.
    """
    done = []
    for t, d in journal.entries():
        try:
            cmd = parse_command(json.dumps(d), plant, num_followers, t, None, value_limit)
        except CommandError as exc:
            raise JournalError(f'{journal.path}: a recorded command is not valid here: '
                               f'{exc}') from None
        book.apply(cmd, t)
        done.append(f'{cmd.summary()} (accepted at t = {t:.3f} s)')
    return done


__all__ = ['CommandJournal', 'JournalError', 'restore']
