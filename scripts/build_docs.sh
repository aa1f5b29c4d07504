#!/usr/bin/env bash
# Build the documentation site (docs/, Sphinx with MyST markdown) into out/docs/html, or DIR.
# Warnings are errors, as in the test suite (test/test_docs.py). Usage: scripts/build_docs.sh [DIR]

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
out="${1:-$ROOT/out/docs/html}"
"$ROOT/scripts/bootstrap.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
sphinx-build -W --keep-going -q -b html "$ROOT/docs" "$out"
echo "build_docs: $out/index.html"
