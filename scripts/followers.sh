#!/usr/bin/env bash
# Start several followers in ONE process: scripts/followers.sh IDS SCENARIO [opts]
# IDS like 1-16 or 1,3,5-7. Each follower is its own rclpy node in namespace /follower_ID
# (the same node and topics as scripts/follower.sh starts), all spun by one executor.
# --trajectory-dir DIR writes DIR/follower_ID.npz per node. Other options: see _agent.sh.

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
[[ $# -ge 2 && "$1" =~ ^[0-9][0-9,-]*$ ]] || agent_fail "usage: followers.sh IDS SCENARIO [options] (IDS like 1-16)"
ids="$1"; sc="$2"; shift 2
AGENT_PRE=(--ids "$ids")
if [[ "${1:-}" == "--trajectory-dir" ]]; then AGENT_PRE+=(--trajectory-dir "$2"); shift 2; fi
agent_run resilient_mas_ros.nodes.followers "" "$sc" "$@"
