#!/usr/bin/env bash
# Start follower ID (one process, namespace /follower_ID): scripts/follower.sh ID SCENARIO [opts]
# Options: see _agent.sh; e.g. -p use_injector:=false to run without a fault injector.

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
[[ $# -ge 2 && "$1" =~ ^[0-9]+$ ]] || agent_fail "usage: follower.sh ID SCENARIO [options]"
id="$1"; sc="$2"; shift 2
agent_run resilient_mas_ros.nodes.follower "/follower_$id" "$sc" -p "agent_id:=$id" "$@"
