#!/usr/bin/env bash
# Run the whole test suite: bootstraps .venv first if needed (idempotent), then pytest on
# parallel workers (pytest-xdist; RESILIENT_MAS_TEST_WORKERS, default 4, since the process tests
# mostly wait on discovery and clocks; one per core for a -m "not ros ..." tier, which is
# CPU-bound), handed out one at a time, longest first (test/durations.json, test/conftest.py),
# with the 25 slowest tests listed at the end.
# Extra arguments go to pytest (e.g. scripts/run_tests.sh -k design -x; the fast tier without
# ROS processes, a Dask cluster or the tests marked slow:
# scripts/run_tests.sh -m "not ros and not cluster and not slow").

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
"$ROOT/scripts/bootstrap.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
cd "$ROOT"
# A SIGKILLed process (the tests kill some on purpose) leaves its Fast DDS shared-memory files in
# /dev/shm; remove those no live process holds, with Fast DDS's own `fastdds shm clean` code.
python3 - "$(python3 -c 'import sys; print(sys.prefix)')/tools/fastdds" <<'PY' || true
import contextlib, io, sys
sys.path.insert(0, sys.argv[1])
try:
    from shm.clean import Clean
except ImportError as e:
    sys.exit(f'run_tests: Fast DDS shm clean not found ({e}); stale /dev/shm files stay')
with contextlib.redirect_stdout(io.StringIO()) as out:
    Clean().run(False)
print('run_tests: Fast DDS shm clean: ' + ', '.join(out.getvalue().split('\n')[1:5]))
PY
# compile the batched simulator's loop once here (numba caches it beside its source), not in
# every test worker at once
python3 -c 'from resilient_mas_ros.core import kernels; kernels.warm_up()'
set +e
workers=4
prev=''
for arg in "$@"; do
  if [[ "$prev" == -m && "$arg" == "not ros"* ]]; then workers="$(nproc)"; fi
  prev="$arg"
done
# pytest keeps the test modules it rewrites (for its assertion messages) as bytecode in
# __pycache__; where PYTHONDONTWRITEBYTECODE is set, every run and every worker rewrites every
# module again (about 3 s of CPU per worker)
unset PYTHONDONTWRITEBYTECODE
# a test process its native watchdog ended (test/conftest.py) leaves its stacks here; a worker
# that dies ends the run (--max-worker-restart=0): a replacement would run the dead worker's
# test again, a retry that could hide the failure's cause
RESILIENT_MAS_WATCHDOG_DIR="$(mktemp -d)"
export RESILIENT_MAS_WATCHDOG_DIR
python3 -m pytest -ra --timeout=600 --durations=25 -n "${RESILIENT_MAS_TEST_WORKERS:-$workers}" \
  --max-worker-restart=0 \
  --dist loadgroup --no-loadscope-reorder "$@"
rc=$?
set -e
for f in "$RESILIENT_MAS_WATCHDOG_DIR"/*.txt; do
  if [[ -s "$f" ]]; then
    echo "run_tests: a test process ended by its native watchdog ($f):" >&2
    cat "$f" >&2
    [[ $rc -ne 0 ]] || rc=1
  fi
done
rm -rf "$RESILIENT_MAS_WATCHDOG_DIR"
if [[ $rc -eq 5 ]]; then
  echo "run_tests: pytest collected no tests" >&2
  exit 1
fi
exit $rc
