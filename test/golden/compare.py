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
Compare every in-process golden run of this process's kernels with test/golden/golden.json.

Prints one JSON object: the platform, and per run its worst relative deviation and what
differs beyond the tolerance. Exit 0 when every run is within it, 1 otherwise. The
portability test runs this under each BLAS kernel and SIMD level (test_golden.py); so does
regenerate.py, to measure the spread it records.
"""
import argparse
import json
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parent))

import golden_runs as g  # noqa: E402


def main():
    """Run the comparison and print its JSON."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--rtol', type=float, default=g.RTOL, help='tolerance (default %(default)g)')
    ap.add_argument('--keys', nargs='*', help='only these runs (default: all)')
    args = ap.parse_args()
    gold = g.load()['in_process']
    out = {'platform': g.platform_record(), 'runs': {}}
    ok = True
    for key, sc, prot, engine, duration in g.in_process_keys():
        if args.keys and key not in args.keys:
            continue
        worst, bad = g.compare(g.in_process(sc, prot, engine, duration), gold[key], args.rtol)
        out['runs'][key] = {'worst': worst, 'bad': bad}
        ok = ok and not bad
    print(json.dumps(out, indent=1))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
