#!/usr/bin/env bash
# Start the recorder (one process): scripts/recorder.sh OUT.mcap [options]
# Records every topic of the domain (topics appearing later too) to OUT.mcap; SIGINT/SIGTERM
# finalize the file. Useful parameters: -p scenario:=FILE (stored in the recording),
# -p design_json:=FILE, -p seed:=S, -p regex:=..., -p exclude_regex:=..., -p flush_interval:=1.0
# Common options (--domain, --network, -p, --): see _agent.sh.
# shellcheck source=scripts/_agent.sh
source "$(dirname "${BASH_SOURCE[0]}")/_agent.sh"
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: recorder.sh OUT.mcap [options]"
out="$1"; shift
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac
agent_run resilient_mas_ros.nodes.recorder "" - -p "output:=$out" "$@"
