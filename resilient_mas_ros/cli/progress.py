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

"""The progress of a long design search (``gamma_min``) on the console."""
import sys
import time


class DesignProgress:
    """
    A ``progress(k, gamma)`` callback for the design (``core.design_files.design_for``).

    Only the iterative H-infinity search calls it (``design.hinf.method: gamma_min``), once per
    iteration. On a terminal one line is rewritten in place every 50 iterations; elsewhere (a
    log, CI) a line is printed at the first iteration and then at most every ``every_s``
    seconds, so that a search of minutes is never silent. Use it as a context manager: the
    terminal line is ended on exit.

    :param what: the line's prefix (the command).
    :param budget: the search's time budget [s] (``design.hinf.time_budget``), shown.
    """

    def __init__(self, what, budget=None, file=None, every_s=5.0, clock=time.monotonic):
        self.what, self.budget, self.every_s, self.clock = what, budget, every_s, clock
        self.file = file if file is not None else sys.stderr
        self.tty = self.file.isatty()
        self.t0 = self.last = None
        self.open_line = False

    def __call__(self, k, gamma):
        now = self.clock()
        if self.t0 is None:
            self.t0 = now
        if self.tty:
            if k % 50 == 0:
                print(f'\r{self.what}: gamma minimization: iteration {k}, gamma = {gamma:.4f}',
                      end='', file=self.file, flush=True)
                self.open_line = True
        elif self.last is None or now - self.last >= self.every_s:
            self.last = now
            budget = '' if self.budget is None else f' of a time budget of {self.budget:g} s'
            print(f'{self.what}: gamma minimization: iteration {k}, gamma = {gamma:.4f} '
                  f'({now - self.t0:.0f} s{budget})', file=self.file, flush=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.open_line:
            print(file=self.file, flush=True)
            self.open_line = False
