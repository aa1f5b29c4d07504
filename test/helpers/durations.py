#!/usr/bin/env python3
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
Write test/durations.json, the order the suite starts its tests in, from measured runs.

Usage: ``RESILIENT_MAS_TEST_CPU=/tmp/cpu.jsonl scripts/run_tests.sh`` (test/conftest.py appends
one JSON line per test), then ``python3 test/helpers/durations.py /tmp/cpu.jsonl [more files]``.
Keeps the tests that took at least MIN_S of wall time (the mean over the files), rounded to
0.1 s; the others count as short. Only the order of the tests depends on this file.
"""
import json
from pathlib import Path
import sys

MIN_S = 0.1   # the short ones add up too: a module's shared-fixture unit is their sum
OUT = Path(__file__).resolve().parents[1] / 'durations.json'


def main(paths):
    """Average each test's wall seconds over the files and write OUT."""
    if not paths:
        sys.exit('usage: durations.py CPU_JSONL [CPU_JSONL ...]  (see the docstring)')
    walls = {}
    for path in paths:
        for line in Path(path).read_text().splitlines():
            row = json.loads(line)
            walls.setdefault(row['test'], []).append(float(row['wall_s']))
    keep = {test: round(sum(w) / len(w), 1) for test, w in sorted(walls.items())
            if sum(w) / len(w) >= MIN_S}
    OUT.write_text(json.dumps(keep, indent=0, sort_keys=True) + '\n')
    print(f'{OUT}: {len(keep)} of {len(walls)} tests (at least {MIN_S} s)')


if __name__ == '__main__':
    main(sys.argv[1:])
