#!/usr/bin/env bash
# Rewrite requirements.txt, the lock the bootstrap installs (exact versions and sha256 hashes of
# every package), from the direct dependencies and their ranges in requirements.in, with
# pip-tools' pip-compile (in the lock itself). Run it after editing requirements.in, or with
# --upgrade to move every package to the newest release its range allows; then run the tests and
# commit both files. Extra arguments go to pip-compile (e.g. --upgrade-package numpy).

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
VENV="${RESILIENT_MAS_VENV:-$ROOT/.venv}"
cd "$ROOT"
"$VENV/bin/pip-compile" --quiet --generate-hashes --allow-unsafe --strip-extras \
  --no-emit-index-url --no-emit-find-links -o requirements.txt "$@" requirements.in
echo "lock_requirements: wrote requirements.txt ($(grep -c '^[a-z]' requirements.txt) packages)"
