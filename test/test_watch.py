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

"""``resilient-mas watch``: the dashboard's view (resilient_mas_ros.cli.watch.TeamView)."""
import json
import re
import sys
import time

import pytest
from resilient_mas_ros.cli.watch import TeamView
from ros_procs import ROOT


class Clock:
    t = 100.0

    def __call__(self):
        return self.t


def test_the_view_shows_status_error_faults_and_progress_with_eta():
    clock = Clock()
    v = TeamView(clock)
    assert v.progress() == 'waiting for the start signal' and v.progress_bar() == []
    v.on_start('not json')
    v.on_start(json.dumps({'start_ns': 10**9, 'dt_ns': 10**6, 'steps': 1000,
                           'num_followers': 3, 'protocol': 'theorem4'}))
    assert v.agents() == [1, 2, 3]
    v.on_leader(10**9 + 100 * 10**6, [0.0, 0.0])
    v.on_ground_truth(1, [3.0, 4.0])
    v.on_ground_truth(2, [1.0])                       # wrong length: ignored
    v.on_faults(1, json.dumps({'agent': 1, 'seq': 0, 'faults': {
        'sensor': [{'profile': 'bias', 'value': 0.5}], 'actuator': []}}))
    v.on_status('/follower_2/follower: intruders', 2, 'unexpected publisher on /leader/state')
    v.on_status('/follower_3/follower: fault estimate', 1, 'norm 3.1 > 3.0')
    v.on_status('/leader: rejected messages', 1, 'not a follower')   # not a follower's
    v.on_index(2.5)
    assert v.row(1) == ('ok', '', '5.0000', 'sensor bias')
    assert v.row(2)[:2] == ('intruder', 'intruders: unexpected publisher on /leader/state')
    assert v.row(3)[0] == 'warn'
    clock.t += 10.0                                  # 100 more steps in 10 s
    v.on_leader(10**9 + 200 * 10**6, [0.0, 0.0])
    assert v.progress() == 'step 200 of 1000 (20 %), ETA 80 s'
    bar, = v.progress_bar()
    assert (bar.completed, bar.total) == (200, 1000)
    assert v.row(1)[0] == 'stale' and 'no ground truth for 10 s' in v.row(1)[1]
    # follower 3's node left the graph (its process is down): an outage, not just stale
    v.on_graph([1, 2])
    assert v.row(3)[0] == 'warn'                     # never seen on the graph: no judgement
    v.on_graph([1, 2, 3])
    v.on_graph([1, 2])
    assert v.row(3) == ('outage', 'its node left the ROS graph (its process is down)', '-', '-')
    v.on_graph([1, 2, 3])
    assert v.row(3)[0] == 'warn'                     # back
    v.on_graph([1, 2])
    v.on_leader(10**9 + 1000 * 10**6, [0.0, 0.0])
    assert v.done() and v.progress() == 'step 1000 of 1000 (100 %); run finished'
    assert v.row(1)[0] == 'ok'                       # the run is over: not stale
    assert v.row(3)[0] == 'warn'                     # nor an outage


def test_the_view_renders_as_plain_text():
    from rich.console import Console
    v = TeamView()
    v.on_start(json.dumps({'start_ns': 0, 'dt_ns': 10**6, 'steps': 10, 'num_followers': 2}))
    console = Console(width=120, record=True, color_system=None)
    console.print(v.render())
    text = console.export_text()
    assert 'follower 1' in text and 'follower 2' in text and 'started: 10 steps of 1 ms' in text


@pytest.mark.ros
@pytest.mark.realtime
def test_watch_follows_a_real_run_to_its_end(ros_env, tmp_path):
    """
    ``resilient-mas watch`` and a real run beside it, each on a pseudo-terminal.

    The watch comes first, on the run's domain (an observer does not make a domain busy), and
    the run starts once its screen is up: started after the run it could miss the run's
    beginning (its start-up beside two CPU burners and another test's team took over 12 s once).
    Follower 3 has a planned outage (killed at 4 s, back at 9 s): the watch's live screen shows
    it stale meanwhile (from STALE_S = 2 s after its last sample; an outage if its node leaves
    the graph), and at the end every follower
    up and the run at 100 %. ``run_scenario.sh`` shows its progress lines with an ETA on the
    terminal; run on pipes (every other run test) it prints none.
    """
    from pty_proc import PtyProc

    out = tmp_path / 'run'
    watch = PtyProc([sys.executable, '-m', 'resilient_mas_ros.cli', 'watch',
                     '--domain', ros_env['ROS_DOMAIN_ID'], '--for', '300'], cwd=ROOT, env=ros_env)
    run = None
    try:
        deadline = time.monotonic() + 120
        while 'waiting for the start signal' not in watch.text:
            assert watch.proc.poll() is None and time.monotonic() < deadline, \
                f'the watch showed no screen within 120 s:\n{watch.text[-3000:]}'
            time.sleep(0.1)
        run = PtyProc(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                       'config/paper_theorem4.yaml', '--mode', 'realtime', '--duration', '12',
                       '--rate', '20', '--no-record', '--outage', 'follower_3@4:5',
                       '--out', str(out)],
                      cwd=ROOT, env=ros_env)
        code = run.wait(timeout=240)
        watch_code = watch.wait(timeout=60)
    finally:
        watch.kill()
        if run is not None:
            run.kill()
    assert code == 0, run.text[-3000:]
    assert watch_code == 0, watch.text[-3000:]
    console = run.text
    assert re.search(r'theorem4: step \d+ of \d+ .*, ETA \d+ s', console), console[-3000:]
    text = watch.text
    last = text[text.rindex('follower 1'):]
    assert re.search(r'step (\d+) of \1 \(100 %\); run finished', last), text[-3000:]
    # at the end every follower is up (not stale, not an intruder, no error); warn is right:
    # follower 4 reads follower 3, whose killed process the graph may still list beside the new
    # one (a same-name WARN, planned: it stays until the killed participant's lease ends)
    for i in range(1, 5):
        assert re.search(rf'follower {i}\s+\S*\s*(ok|warn)', last), last
    steps = [int(k) for k in re.findall(r'step (\d+) of 240', text)]   # 12 s at 20 Hz
    # stale from its last sample on; an outage once its node leaves the graph (a killed
    # participant stays listed until its lease ends, which may outlast the 5 s outage)
    assert re.search(r'follower 3\s+\S*\s*(stale|outage)', text), \
        f'never stale; the screens showed steps {steps[:1]}..{steps[-1:]}:\n{text[-3000:]}'
    assert 'ETA' in text                            # an earlier screen, while it ran


@pytest.mark.parametrize('terminal', [True, False], ids=['terminal', 'pipe'])
def test_progress_lines_only_on_a_terminal(tmp_path, capsys, terminal):
    """run_scenario.sh echoes the monitor's progress (with an ETA) on a terminal, else nothing."""
    from resilient_mas_ros.cli.team_run import Run
    run = Run.__new__(Run)
    run.procs, run.logs, run.protocol = {'monitor': None}, tmp_path, 'theorem4'
    run.progress_pos, run.first_progress, run.console_is_terminal = 0, None, terminal
    log = tmp_path / 'monitor.log'
    for k in (300, 600):
        with open(log, 'a') as f:
            f.write(f'[INFO] [1.0] [monitor]: progress: step {k} of 3000 (t = {k / 1000} s)\n')
        run.show_progress()
    err = capsys.readouterr().err
    if terminal:
        assert 'theorem4: step 300 of 3000' in err and \
            re.search(r'step 600 of 3000 .*, ETA \d+ s', err), err
    else:
        assert err == ''
