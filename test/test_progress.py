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

"""The progress of a long design search on the console (``resilient_mas_ros.cli.progress``)."""
import io
import os

from forked import cli
from paths import CONFIG
from resilient_mas_ros.cli.progress import DesignProgress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_off_a_terminal_a_line_at_the_first_iteration_then_every_interval():
    out, now = io.StringIO(), [100.0]
    with DesignProgress('design', budget=600, file=out, every_s=5.0, clock=lambda: now[0]) as p:
        for k in range(1, 40):
            p(k, 10.0 / k)
            now[0] += 0.5          # 0.5 s an iteration: a line every 10 iterations
    lines = out.getvalue().splitlines()
    assert lines[0] == ('design: gamma minimization: iteration 1, gamma = 10.0000 '
                        '(0 s of a time budget of 600 s)')
    assert [ln.split(',')[0].rsplit(' ', 1)[1] for ln in lines] == ['1', '11', '21', '31']


def test_on_a_terminal_one_line_rewritten_and_ended():
    out = _Tty()
    with DesignProgress('design', file=out) as p:
        for k in range(1, 120):
            p(k, 2.0)
    text = out.getvalue()
    assert text.count('\r') == 2 and text.endswith('\n') and text.count('\n') == 1, repr(text)
    assert 'iteration 100, gamma = 2.0000' in text


def test_design_of_a_gamma_min_scenario_shows_its_progress(tmp_path):
    """``resilient-mas design`` on a gamma_min scenario: its progress on stderr, not a TTY."""
    sc = tmp_path / 'gm.yaml'
    sc.write_text((CONFIG / 'paper_theorem4.yaml').read_text().replace(
        'hinf: {method: pole_placement, omega: 1.0, zeta: 0.9}',
        'hinf: {method: gamma_min, maxiter: 30}'))
    res = cli('design', str(sc), env=dict(os.environ, RESILIENT_MAS_CACHE=str(tmp_path / 'c')),
              timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert 'design: gamma minimization: iteration 1, gamma = ' in res.stderr, res.stderr
