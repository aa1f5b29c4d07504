#!/usr/bin/env bash
# Regenerate the figures of docs/results.md, "Where the proposed protocols lose":
# five modest sweeps (30 s runs at 1 ms, the ramp 120 s at 10 ms; seeds 1-4) into docs/studies/<study>/.
#   scripts/run_studies.sh [--jobs N] [--seeds S] [--out DIR] [--resume]   (defaults: 2, 1-4,
#   docs/studies; each study starts afresh unless --resume continues its run store)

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
JOBS=2
SEEDS=1-4
OUT="$ROOT/docs/studies"
AGAIN=--fresh
while [[ $# -gt 0 ]]; do
  case "$1" in
    --jobs) JOBS="$2"; shift 2 ;;
    --seeds) SEEDS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --resume) AGAIN=--resume; shift ;;
    -h|--help) sed -n 2,5p "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "run_studies.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
[[ -x "$ROOT/.venv/bin/python" ]] || "$ROOT/scripts/bootstrap.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
sweep() { resilient-mas sweep "$@" --seeds "$SEEDS" --jobs "$JOBS" "$AGAIN"; }
sweep config/studies/actuator_loe.yaml --set faults.0.effectiveness=1.0,0.5,0.2,0.05 \
  --protocols theorem3,theorem4,standard --title 'actuator loss of effectiveness' \
  --out "$OUT/actuator_loe"
sweep config/studies/sensor_noise.yaml --set faults.0.std=0.01,0.05,0.2 \
  --protocols theorem1,theorem2,theorem3,standard --title 'sensor noise (std)' \
  --out "$OUT/sensor_noise"
sweep config/paper_theorem2.yaml --set faults.0.slope=0.05,0.2 --duration 120 --dt 0.01 \
  --protocols theorem1,theorem3,theorem2,standard \
  --title 'unbounded sensor ramp, 120 s: Theorems 1/3 outside their assumptions' \
  --out "$OUT/ramp_adaptive"
sweep config/studies/sensor_bias.yaml --set faults.0.value=0.1,0.5,1.0 \
  --protocols theorem3,theorem2,standard --title 'constant sensor bias' \
  --out "$OUT/sensor_bias"
sweep config/paper_theorem3.yaml --set c=1,2,5,15 --set allow_low_coupling=true \
  --protocols theorem3,theorem4,standard --title 'coupling gain c (paper Theorem 3 faults)' \
  --out "$OUT/coupling"
