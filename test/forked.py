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

"""Many short CLI runs or fresh imports, each a process forked from one warm interpreter."""
import json
from pathlib import Path
import subprocess
import sys

RUNNER = Path(__file__).resolve().parent / 'helpers' / 'fork_runner.py'
#: ROS-free packages a child may start with (importing them never loads rclpy)
THIRD_PARTY = ['numpy', 'scipy.linalg', 'scipy.sparse', 'yaml', 'tqdm']


def run_jobs(jobs, preload=THIRD_PARTY, timeout=600):
    """Run ``jobs`` (see test/helpers/fork_runner.py); return (exit statuses, stderr)."""
    res = subprocess.run([sys.executable, str(RUNNER)], capture_output=True, text=True,
                         input=json.dumps({'preload': list(preload), 'jobs': list(jobs)}),
                         timeout=timeout)
    assert res.returncode == 0, f'fork_runner failed ({res.returncode}): {res.stderr[-3000:]}'
    return json.loads(res.stdout.strip().splitlines()[-1]), res.stderr
