#!/usr/bin/env bash
# Run the ament linters (ament_flake8, ament_pep257, with their own configurations, as a ROS 2
# build farm would) over the package, tests, launch files and benchmarks; prints their findings
# and exits 1 if there are any, 3 if the linters cannot be installed (no network, no index).
#   scripts/ament_lint.sh [PATHS...]
# The linters go into .ament-lint/ (pip --target), not into .venv: their flake8 plugins would
# change what the suite's own flake8 test reports. test/test_lint.py runs this script.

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
LINT="$ROOT/.ament-lint"
STAMP="$LINT/.stamp"
want="$(sha256sum "$ROOT/requirements-ament-lint.txt" | cut -d' ' -f1)"
if [[ ! -f "$STAMP" || "$(cat "$STAMP")" != "$want" ]]; then
  echo "ament_lint: installing the ament linters into $LINT" >&2
  rm -rf "$LINT"
  if ! python3 -m pip install --quiet --no-deps --target "$LINT" \
      -r "$ROOT/requirements-ament-lint.txt"; then
    rm -rf "$LINT"
    echo "ament_lint: cannot install the linters of requirements-ament-lint.txt" >&2
    exit 3
  fi
  echo "$want" > "$STAMP"
fi
cd "$ROOT"
if [[ $# -eq 0 ]]; then
  set -- resilient_mas_ros test launch benchmarks setup.py
fi
# the two linters side by side (each reads the whole tree); their reports one after the other
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
PYTHONPATH="$LINT${PYTHONPATH:+:$PYTHONPATH}" python3 -m ament_flake8.main "$@" \
  > "$out/flake8" 2>&1 &
flake8_pid=$!
rc=0
PYTHONPATH="$LINT${PYTHONPATH:+:$PYTHONPATH}" python3 -m ament_pep257.main "$@" \
  > "$out/pep257" 2>&1 || rc=1
wait "$flake8_pid" || rc=1
cat "$out/flake8" "$out/pep257"
exit $rc
