#!/usr/bin/env bash
# Start the leader (one process): scripts/leader.sh SCENARIO [--wait-for CLIENTS] [common options]
# It waits for every follower of the scenario, then starts the run.
#   --wait-for CLIENTS  comma-separated, of monitor,recorder: also wait until these (on any
#                       host) have matched every stream they need (the start barrier), so they
#                       get step 0 too; monitor also makes the lockstep window wait for it
# Options: see _agent.sh.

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

# shellcheck source=scripts/_agent.sh
source "$(dirname "${BASH_SOURCE[0]}")/_agent.sh"
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: leader.sh SCENARIO [options]"
sc="$1"; shift
args=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --wait-for)
      clients=() lockstep=()
      IFS=',' read -r -a wanted <<< "${2-}"
      for w in "${wanted[@]}"; do
        w="${w// /}"
        case "$w" in
          monitor) clients+=("'/monitor/ready'"); lockstep=("'/monitor/progress'") ;;
          recorder) clients+=("'/recorder/ready'") ;;
          '') ;;
          *) agent_fail "--wait-for: unknown client '$w' (a comma-separated list of monitor, recorder)" ;;
        esac
      done
      (( ${#clients[@]} )) || agent_fail "--wait-for needs monitor, recorder or both"
      args+=(-p "clients:=[$(IFS=,; echo "${clients[*]}")]")
      (( ${#lockstep[@]} )) && args+=(-p "lockstep_clients:=[${lockstep[0]}]")
      shift 2 ;;
    --) args+=("$@"); break ;;
    *) args+=("$1"); shift ;;
  esac
done
agent_run resilient_mas_ros.nodes.leader "" "$sc" "${args[@]}"
