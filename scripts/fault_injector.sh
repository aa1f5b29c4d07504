#!/usr/bin/env bash
# Start the fault injector (one process): scripts/fault_injector.sh SCENARIO [common options]
# It plays the scenario's scheduled faults and takes live commands on /fault_injector/command.
# shellcheck source=scripts/_agent.sh
source "$(dirname "${BASH_SOURCE[0]}")/_agent.sh"
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: fault_injector.sh SCENARIO [options]"
sc="$1"; shift
agent_run resilient_mas_ros.nodes.fault_injector "" "$sc" "$@"
