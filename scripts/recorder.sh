#!/usr/bin/env bash
# Start the recorder (one process): scripts/recorder.sh OUT.mcap [options]
# Records every topic of the domain (topics appearing later too) to OUT.mcap; SIGINT/SIGTERM
# finalize the file. Useful parameters: -p scenario:=FILE (stored in the recording, with the
# design of the run: --design-file FILE, or computed here from the scenario for --protocol),
# -p seed:=S, -p regex:=..., -p exclude_regex:=..., -p flush_interval:=1.0
# Common options (--domain, --network, -p, --): see _agent.sh.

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
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: recorder.sh OUT.mcap [options]"
out="$1"; shift
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac
agent_run resilient_mas_ros.nodes.recorder "" - -p "output:=$out" "$@"
