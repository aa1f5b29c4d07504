#!/usr/bin/env bash
# Start the leader (one process): scripts/leader.sh SCENARIO [--wait-for CLIENTS] [common options]
# It waits for every follower of the scenario, then starts the run.
#   --wait-for CLIENTS  comma-separated, of monitor,recorder: also wait until these (on any
#                       host) have matched every stream they need (the start barrier), so they
#                       get step 0 too; monitor also makes the lockstep window wait for it
# Options: see _agent.sh.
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
