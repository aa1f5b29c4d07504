#!/usr/bin/env bash
# Run the whole test suite: bootstraps .venv first if needed (idempotent), then pytest.
# Extra arguments go to pytest (e.g. scripts/run_tests.sh -k design -x).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/bootstrap.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
cd "$ROOT"
set +e
python3 -m pytest -ra --timeout=600 "$@"
rc=$?
set -e
if [[ $rc -eq 5 ]]; then
  echo "run_tests: pytest collected no tests" >&2
  exit 1
fi
exit $rc
