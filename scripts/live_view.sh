#!/usr/bin/env bash
# The live view of a team on this host: a Foxglove WebSocket server of every team topic (open
# ws://127.0.0.1:PORT in Foxglove, "Foxglove WebSocket"), and /live/tracking_error to plot.
#   scripts/live_view.sh [PORT] [--run-dir DIR | --domain D] [--fault-key FILE |
#                        -p open_channel:=true] [-p host:=ADDRESS] [-p backlog:=N]
# PORT defaults to 8765; it binds 127.0.0.1 unless -p host:= says otherwise (then it warns).
# With the run's --fault-key FILE, clients' fault commands (Foxglove's Publish panel, topic
# /fault_injector/command, std_msgs/msg/String) are signed for them; with
# -p open_channel:=true they go unsigned; otherwise clients cannot publish. Beside a run of
# run_scenario.sh, --run-dir DIR (its --out) gives the run's domain, key and id (its injector
# takes only commands bound to the run).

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
port=8765
if [[ $# -ge 1 && "$1" != -* ]]; then
  [[ "$1" =~ ^[0-9]+$ ]] || agent_fail "PORT must be a number 1..65535, got '$1'"
  port="$1"; shift
fi
agent_run resilient_mas_ros.nodes.live_view "" - -p "port:=$port" "$@"
