# shellcheck shell=bash
# Shared by the per-agent scripts (source me; not executable on its own).
# Each per-agent script starts exactly one process, in the foreground, so it can run on its own
# host of the ROS domain: all hosts need the same scenario file and --domain.
#
# Common options:
#   --mode lockstep|realtime   --protocol NAME   --seed S   --duration T
#   --rate HZ                  realtime step rate        --dt S     lockstep step
#   --domain ID                ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)
#   --network                  discover peers on the network (default: loopback only), with
#                              the Fast DDS profile config/fastdds_network.xml (UDPv4, 50 ms
#                              heartbeat: lossy links work) unless FASTDDS_DEFAULT_PROFILES_FILE
#                              is set
#   --design-file FILE         follower, recorder: the run's design (gains JSON, checked on
#                              load by a follower) instead of designing again (run_scenario.sh
#                              hands its one design over)
#   --fault-key FILE           shared key (mode 0600) of signed fault commands and fault sets
#                              (injector and followers; without it the channel is open)
#   --strict                   stop with an error when a stranger publishes on a topic read
#   --keystore DIR             SROS2: ROS_SECURITY_KEYSTORE=DIR, ROS_SECURITY_ENABLE=true,
#                              ROS_SECURITY_STRATEGY=Enforce (unless set); every ROS_SECURITY_*
#                              variable set by the caller passes through. With security on,
#                              each node runs in its own enclave /resilient_mas/<role>
#                              (leader, follower_<id>, fault_injector, monitor, recorder)
#                              unless ROS_SECURITY_ENCLAVE_OVERRIDE is set.
#   -p NAME:=VALUE             extra node parameter (repeatable)
#   -- ARGS                    everything after -- goes to the node's --ros-args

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
# agent_number OPTION VALUE [int]: VALUE as a positive decimal number (a non-negative integer
# with "int"), or a one-line error naming the option: "--rate abc" must not become 0 (which a
# node reads as "the scenario's").
agent_number() {
  local opt="$1" v="${2-}" kind="${3:-float}"
  if [[ "$kind" == int ]]; then
    [[ "$v" =~ ^[0-9]+$ ]] || agent_fail "$opt must be a non-negative integer, got '$v'"
  else
    [[ "$v" =~ ^[+]?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][-+]?[0-9]+)?$ ]] \
      || agent_fail "$opt must be a positive number, got '$v'"
    awk -v x="$v" 'BEGIN {exit !(x + 0 > 0)}' || agent_fail "$opt must be > 0, got '$v'"
  fi
  printf '%s' "$v"
}
agent_help() {
  # the calling script's leading comment, then the common options documented above (from
  # "Common options:" on: the lines before it are about this file, not the script)
  awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); gsub(/see _agent\.sh/, "the common options below"); print; next}
       NR > 1 {exit}' "$0"
  echo
  awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); if (/^Common options:/) on = 1; if (on) print; next}
       NR > 1 {exit}' "${BASH_SOURCE[0]}"
  exit 0
}
# --help anywhere before "--" (this file is sourced with the script's own arguments)
for _a in "$@"; do
  [[ "$_a" == "--" ]] && break
  [[ "$_a" == "-h" || "$_a" == "--help" ]] && agent_help
done

agent_run() {
  # agent_run MODULE NAMESPACE_OR_EMPTY SCENARIO [options...]
  local module="$1" ns="$2" scenario="$3"; shift 3
  local -a params=() extra=()
  while [[ $# -gt 0 ]]; do
    case "$1" in
      --mode) params+=(-p "mode:=$2"); shift 2 ;;
      --protocol) params+=(-p "protocol:=$2"); shift 2 ;;
      --seed) params+=(-p "seed:=$(agent_number --seed "${2-}" int)"); shift 2 ;;
      --rate) params+=(-p "realtime_rate:=$(agent_number --rate "${2-}" | awk '{printf "%.6f", $1}')"); shift 2 ;;
      --dt) params+=(-p "dt:=$(agent_number --dt "${2-}" | awk '{printf "%.9f", $1}')"); shift 2 ;;
      --duration) params+=(-p "duration:=$(agent_number --duration "${2-}" | awk '{printf "%.6f", $1}')"); shift 2 ;;
      --domain) ROS_DOMAIN_ID="$(agent_number --domain "${2-}" int)"; export ROS_DOMAIN_ID; shift 2 ;;
      --network)
        export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
        export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-$_AG_DIR/../config/fastdds_network.xml}"
        shift ;;
      --design-file)
        [[ -f "${2-}" ]] || agent_fail "--design-file ${2-} not found"
        params+=(-p "design_file:=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"); shift 2 ;;
      --fault-key)
        [[ -f "$2" ]] || agent_fail "fault key file $2 not found"
        params+=(-p "fault_key:=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"); shift 2 ;;
      --strict) params+=(-p "strict:=true"); shift ;;
      --keystore)
        [[ -d "$2" ]] || agent_fail "keystore $2 is not a directory"
        ROS_SECURITY_KEYSTORE="$(cd "$2" && pwd)" || agent_fail "keystore $2 is not readable"
        export ROS_SECURITY_KEYSTORE ROS_SECURITY_ENABLE=true
        export ROS_SECURITY_STRATEGY="${ROS_SECURITY_STRATEGY:-Enforce}"; shift 2 ;;
      -p) params+=(-p "$2"); shift 2 ;;
      --) shift; extra=("$@"); break ;;
      -h|--help) agent_help ;;
      *) agent_fail "unknown option $1 (see --help)" ;;
    esac
  done
  # SCENARIO "-": the node takes no scenario parameter (the recorder)
  [[ -n "$scenario" ]] || agent_fail "missing SCENARIO (a YAML file or a name in config/)"
  if [[ "$scenario" == *.yaml || "$scenario" == *.yml ]] && [[ ! -f "$scenario" ]]; then
    agent_fail "scenario file $scenario not found"
  fi
  [[ -f "$scenario" ]] && scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"
  # shellcheck source=scripts/env.sh
  source "$_AG_DIR/env.sh" || exit 1
  local dom="${ROS_DOMAIN_ID:-0}"
  if ! [[ "$dom" =~ ^[0-9]+$ ]] || (( dom > 232 )); then
    agent_fail "ROS_DOMAIN_ID must be an integer 0..232, got '$dom'"
  fi
  export ROS_DOMAIN_ID="$dom"
  local -a ros=(--ros-args)
  [[ -n "$ns" ]] && ros+=(-r "__ns:=$ns")
  if [[ "${ROS_SECURITY_ENABLE:-}" == "true" && -z "${ROS_SECURITY_ENCLAVE_OVERRIDE:-}" ]]; then
    local role="${ns#/}"
    [[ -n "$role" ]] || role="${module##*.}"
    ros+=(--enclave "/resilient_mas/$role")
  fi
  [[ "$scenario" != "-" ]] && ros+=(-p "scenario:=$scenario")
  ros+=("${params[@]}" "${extra[@]}")
  # AGENT_PRE: the module's own arguments before --ros-args (followers.sh: --ids)
  exec python3 -m "$module" ${AGENT_PRE[@]+"${AGENT_PRE[@]}"} "${ros[@]}"
}
