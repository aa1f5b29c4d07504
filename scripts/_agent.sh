# shellcheck shell=bash
# Shared by the per-agent scripts (source me; not executable on its own).
# Each per-agent script starts exactly one process, in the foreground, so it can run on its own
# host of the ROS domain: all hosts need the same scenario file and --domain.
# The common options, their checks and --help are resilient_mas_ros/cli/agent.py's (the run
# options from the one table, resilient_mas_ros/run_options.py); SCRIPT --help lists them.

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
_AG_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

agent_fail() { echo "$(basename "$0"): $*" >&2; exit 2; }
agent_help() {
  # the calling script's leading comment, then the common options (cli/agent.py)
  # shellcheck source=scripts/env.sh
  source "$_AG_DIR/env.sh" || exit 1
  exec python3 -m resilient_mas_ros.cli.agent help "$0"
}
# --help anywhere before "--" (this file is sourced with the script's own arguments)
for _a in "$@"; do
  [[ "$_a" == "--" ]] && break
  [[ "$_a" == "-h" || "$_a" == "--help" ]] && agent_help
done

agent_run() {
  # agent_run MODULE NAMESPACE_OR_EMPTY SCENARIO [options...]: the node's module runs in the
  # interpreter that cli/agent.py checks the options in (AGENT_PRE: the module's own arguments
  # before --ros-args, followers.sh: --ids)
  local module="$1" ns="$2" scenario="$3"; shift 3
  local -a pre=(${AGENT_PRE[@]+"${AGENT_PRE[@]}"})
  # shellcheck source=scripts/env.sh
  source "$_AG_DIR/env.sh" || exit 1
  exec python3 -m resilient_mas_ros.cli.agent run "$0" "$module" "$ns" "$scenario" \
    "${#pre[@]}" ${pre[@]+"${pre[@]}"} "$@"
}
