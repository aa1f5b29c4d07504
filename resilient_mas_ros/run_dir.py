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

"""
The run file of a run directory: ``DIR/run.json``, written by run_scenario.sh.

It holds what a client needs to reach the run from any shell: the ROS domain, the discovery
range, the fault key's path and the run's id, to which signed commands are bound
(``resilient-mas inject --run-dir DIR``). One home for its name and keys, for the writer and
the reader.
"""
import json
from pathlib import Path
from typing import NamedTuple, Optional

RUN_FILE = 'run.json'


class RunFile(NamedTuple):
    """What ``run.json`` says about a run."""

    domain: int
    discovery_range: str
    fault_key: Optional[str]
    run_id: str


def write_run_file(out, domain, env, key_file, run_id=''):
    """Write ``out/run.json``: the run's ROS domain, discovery range, fault key path and id."""
    info = {'ros_domain_id': int(domain),
            'ros_automatic_discovery_range': env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', ''),
            'fault_key': key_file, 'run_id': run_id}
    (Path(out) / RUN_FILE).write_text(json.dumps(info, indent=1) + '\n')


def read_run_file(run_dir):
    """
    Return the :class:`RunFile` of the run in ``run_dir``.

    :raises ValueError: no run file there, or not one of run_scenario.sh (the message says so).
    """
    path = Path(run_dir) / RUN_FILE
    try:
        info = json.loads(path.read_text())
        return RunFile(int(info['ros_domain_id']), info.get('ros_automatic_discovery_range') or '',
                       info.get('fault_key'), str(info.get('run_id') or ''))
    except FileNotFoundError:
        raise ValueError(f'{path} does not exist: --run-dir takes the --out directory of a '
                         'run_scenario.sh run') from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f'{path} is not a run file of run_scenario.sh: {exc}') from None
