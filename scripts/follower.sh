#!/usr/bin/env bash
# Start follower ID (one process, namespace /follower_ID): scripts/follower.sh ID SCENARIO [opts]
# Options: see _agent.sh; e.g. -p use_injector:=false to run without a fault injector.
# shellcheck source=scripts/_agent.sh
source "$(dirname "${BASH_SOURCE[0]}")/_agent.sh"
[[ $# -ge 2 && "$1" =~ ^[0-9]+$ ]] || agent_fail "usage: follower.sh ID SCENARIO [options]"
id="$1"; sc="$2"; shift 2
agent_run resilient_mas_ros.nodes.follower "/follower_$id" "$sc" -p "agent_id:=$id" "$@"
