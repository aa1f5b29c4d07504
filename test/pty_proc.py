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

"""A process whose stdout and stderr are a pseudo-terminal, read by a thread as it writes."""
import os
import pty
import re
import subprocess
import threading

ANSI = re.compile(r'\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][A-Za-z0-9]|\r')


class PtyProc:
    """Start ``argv`` on a new pseudo-terminal (a terminal to it: rich draws live, etc.)."""

    def __init__(self, argv, **popen):
        master, slave = pty.openpty()
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave,
                                     **popen)
        os.close(slave)
        self._master, self._chunks = master, []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while True:
            try:
                data = os.read(self._master, 65536)
            except OSError:     # EIO: every writer closed its end
                break
            if not data:
                break
            self._chunks.append(data)

    @property
    def raw(self):
        """Return everything written so far, as the terminal got it."""
        return b''.join(self._chunks).decode('utf-8', errors='replace')

    @property
    def text(self):
        """Return what was written so far, without the terminal's control sequences."""
        return ANSI.sub('', self.raw)

    def wait(self, timeout):
        """Wait for the process (killed after ``timeout`` s); returns its exit status."""
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self._reader.join(timeout=10)
        os.close(self._master)
        return rc

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
