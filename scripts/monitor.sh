#!/usr/bin/env bash
# Start the monitor (one process): scripts/monitor.sh SCENARIO [common options]
# Publishes /monitor/index and /mas/team_poses; prints the index summary at the end
# (-p summary_file:=FILE also writes it).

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
[[ $# -ge 1 && "$1" != -* ]] || agent_fail "usage: monitor.sh SCENARIO [options]"
sc="$1"; shift
agent_run resilient_mas_ros.nodes.monitor "" "$sc" "$@"
