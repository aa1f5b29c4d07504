#!/usr/bin/env python3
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
Run many short jobs, each in a process forked from one warm interpreter.

Each job would otherwise be a fresh ``python -c "import X"`` or ``python -m
resilient_mas_ros.cli ...`` paying about a second of imports. Here this process imports the
``preload`` modules once (ROS-free ones: the parent refuses to go on if rclpy got loaded) and
forks a child per job; the child starts with exactly those modules loaded and nothing else run,
and exits with the job's status. The CLI runs through its real ``main`` with the job's argv,
working directory and stdout/stderr files; an uncaught exception prints its traceback and exits
1, as the interpreter would.

stdin: JSON ``{"preload": [module], "jobs": [job]}``, a job being ``{"import": module}`` (exit
0, or 3 if rclpy ended up in ``sys.modules``) or ``{"cli": [arg], "cwd": dir, "stdout": file,
"stderr": file, "env": {name: value}}`` (``env``, optional: the child's whole
environment). stdout: the JSON list of the jobs' exit statuses.

``--serve MODULE...``: preload the modules, then read one JSON job per line and answer each with
one line ``{"code": status}``, until stdin closes; a job's ``timeout`` (s, default 120) kills
its child (status -9, ``"timeout": true``).
"""
import json
import os
import signal
import sys
import time
import traceback


def _child(job):
    if 'env' in job:
        os.environ.clear()
        os.environ.update(job['env'])
    if 'cwd' in job:
        os.chdir(job['cwd'])
    for fd, key in ((1, 'stdout'), (2, 'stderr')):
        if key in job:
            f = os.open(job[key], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(f, fd)
            os.close(f)
    try:
        if 'import' in job:
            __import__(job['import'])
            return 3 if 'rclpy' in sys.modules else 0
        from resilient_mas_ros.cli import main
        sys.argv = ['resilient-mas'] + list(job['cli'])
        return int(main(job['cli']) or 0)
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or 0
        print(exc.code, file=sys.stderr)
        return 1
    except BaseException:   # as the interpreter does: the traceback, status 1
        traceback.print_exc()
        return 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()


def _preload(modules):
    for mod in modules:
        __import__(mod)
    if 'rclpy' in sys.modules:
        sys.exit(f'fork_runner: preloading {modules} imported rclpy')
    sys.stdout.flush()
    sys.stderr.flush()


def _run(job):
    """Run ``job`` in a forked child; return ``(exit status, timed out)``."""
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            code = _child(job)
        finally:
            os._exit(code)
    deadline = time.monotonic() + float(job.get('timeout', 120))
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status), False
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return -signal.SIGKILL, True
        time.sleep(0.005)


def main():
    """Read the jobs, run each in a forked child, print their exit statuses."""
    if sys.argv[1:2] == ['--serve']:
        _preload(sys.argv[2:])
        for line in sys.stdin:
            code, late = _run(json.loads(line))
            print(json.dumps({'code': code, 'timeout': late}), flush=True)
        return
    spec = json.load(sys.stdin)
    _preload(spec.get('preload', []))
    print(json.dumps([_run(job)[0] for job in spec['jobs']]))


if __name__ == '__main__':
    main()
