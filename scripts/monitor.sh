#!/usr/bin/env bash
# Start the monitor (one process): scripts/monitor.sh SCENARIO [common options]
# Publishes /monitor/index and /mas/team_poses; prints the index summary at the end
# (-p summary_file:=FILE also writes it).
# shellcheck source=scripts/_agent.sh
source "$(dirname "${BASH_SOURCE[0]}")/_agent.sh"
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: monitor.sh SCENARIO [options]"
sc="$1"; shift
agent_run resilient_mas_ros.nodes.monitor "" "$sc" "$@"
