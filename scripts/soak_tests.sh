#!/usr/bin/env bash
# Run the tests that start processes (-m 'ros or cluster') N times in a row with two CPU burners
# beside them, then print the failures per test: a test that fails once in N under load is a
# flake to fix.
# Usage: scripts/soak_tests.sh N [pytest arguments, e.g. -k fault_channel]
# Each repetition's JUnit XML and output stay in out/soak/ (or $SOAK_DIR).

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

set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ $# -lt 1 || ! "$1" =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: scripts/soak_tests.sh N [pytest arguments]   (N: repetitions, 1 or more)" >&2
  exit 2
fi
n="$1"
shift
out="${SOAK_DIR:-$ROOT/out/soak}"
mkdir -p "$out"
rm -f "$out"/run_*.xml "$out"/run_*.log
"$ROOT/scripts/bootstrap.sh"
burners=()
stop_burners() {
  if [[ ${#burners[@]} -gt 0 ]]; then kill "${burners[@]}" 2>/dev/null || true; fi
}
trap stop_burners EXIT
for _ in 1 2; do
  python3 -c 'while True: pass' &
  burners+=("$!")
done
echo "soak_tests: $n repetitions of the process tests beside 2 CPU burners; output in $out"
for ((r = 1; r <= n; r++)); do
  start=$SECONDS
  set +e
  bash "$ROOT/scripts/run_tests.sh" -m "ros or cluster" -q -p no:cacheprovider \
    --junitxml="$out/run_$r.xml" "$@" > "$out/run_$r.log" 2>&1
  rc=$?
  set -e
  echo "soak_tests: repetition $r of $n: exit $rc in $((SECONDS - start)) s"
done
stop_burners
burners=()
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
python3 - "$out" "$n" <<'PY'
import collections, pathlib, sys
import xml.etree.ElementTree as ET
out, n = pathlib.Path(sys.argv[1]), int(sys.argv[2])
fails, ran = collections.Counter(), collections.Counter()
for xml in sorted(out.glob('run_*.xml')):
    for case in ET.parse(xml).getroot().iter('testcase'):
        name = f"{case.get('classname')}::{case.get('name')}"
        if case.find('skipped') is not None:
            continue
        ran[name] += 1
        if case.find('failure') is not None or case.find('error') is not None:
            fails[name] += 1
missing = n - len(list(out.glob('run_*.xml')))
print(f'soak_tests: {len(ran)} tests, {sum(ran.values())} runs, {sum(fails.values())} failures'
      + (f'; {missing} repetitions wrote no report' if missing else ''))
for name, k in fails.most_common():
    print(f'  {k} of {ran[name]} failed: {name}')
sys.exit(1 if fails or missing else 0)
PY
