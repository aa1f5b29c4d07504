#!/usr/bin/env bash
# Start the leader (one process): scripts/leader.sh SCENARIO [common options]
# It waits for every follower of the scenario, then starts the run. Options: see _agent.sh.
# shellcheck source=scripts/_agent.sh
source "$(dirname "${BASH_SOURCE[0]}")/_agent.sh"
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: leader.sh SCENARIO [options]"
sc="$1"; shift
agent_run resilient_mas_ros.nodes.leader "" "$sc" "$@"
