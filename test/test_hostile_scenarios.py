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
Hostile and careless scenario files get one clear line, never a hang or a traceback.

Two tiers: a table of the cases found by hand (each through the real command line, in its own
process: exit status 2, exactly one line on stderr, nothing written), and a property-based test
over mutated paper scenarios (in-process, so that hundreds of cases stay cheap): every mutation
is either a valid scenario whose short run is finite, or one of the project's errors in one line.
"""
import copy
import subprocess
import sys

from hypothesis import event, given, HealthCheck, settings, strategies as st
import numpy as np
from paths import ROOT
from resilient_mas_ros.core.design_files import design_for
from resilient_mas_ros.core.errors import DesignError, GraphError, ScenarioError, UnsafePathError
from resilient_mas_ros.core.sanity import check_finite_run
from resilient_mas_ros.core.scenario import parse_scenario
from resilient_mas_ros.core.simulator import simulate
from resilient_mas_ros.core.yaml_loader import load_yaml_text
import yaml

PAPER = ROOT / 'config' / 'paper_theorem4.yaml'
BASE = yaml.safe_load(PAPER.read_text())
PROJECT_ERRORS = (ScenarioError, DesignError, GraphError, UnsafePathError)


def _with(mutate):
    raw = copy.deepcopy(BASE)
    mutate(raw)
    return yaml.safe_dump(raw)


def _with_flow(mutate):
    raw = copy.deepcopy(BASE)
    mutate(raw)
    return yaml.safe_dump(raw, default_flow_style=True, width=10 ** 9)


def _bomb(levels=10):
    lines = ['a0: &a0 [x, x, x, x, x, x, x, x, x]']
    for i in range(1, levels):
        lines.append(f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 9) + ']')
    lines.append(f'name: *a{levels - 1}')
    return '\n'.join(lines) + '\n'


def _set(path, value):
    def mutate(raw):
        d = raw
        for k in path[:-1]:
            d = d.setdefault(k, {})
        d[path[-1]] = value
    return mutate


CASES = [
    # (id, file content as bytes, what the one line must mention)
    ('alias bomb in name', _bomb().encode(), 'alias bomb'),
    ('alias bomb in plant.A',
     (_bomb().replace('name: *a9', '') + PAPER.read_text().replace(
         'plant:\n  model: two_mass_spring', 'plant:\n  model: linear\n  A: *a9').replace(
         '  params: {k1: 3.0, k2: 2.0, m1: 1.1, m2: 0.9}\n', '')).encode(), 'alias bomb'),
    ('5000-deep nesting', ('a: ' + '[' * 5000 + ']' * 5000 + '\n').encode(), 'nesting deeper'),
    ('binary content', b'\xff\xfe\x00\x01name: x\n', 'not UTF-8'),
    ('NUL bytes', b'name: x\x00\n', 'NUL'),
    ('YAML syntax error', b'plant: {model: two_mass_spring\n  params: [\n', 'not valid YAML'),
    ('integer too large for a float', PAPER.read_text().replace(
        'c: 15', 'c: 1' + '0' * 400).encode(), 'design.c'),
    ('initial bounds of 1e308', _with(_set(('initial', 'low'), -1e308)).encode(), 'initial.low'),
    ('dt of 1e-9', _with(_set(('simulation', 'dt'), 1e-9)).encode(), 'simulation.dt'),
    ('dt of 1e-300', _with(_set(('simulation', 'dt'), 1e-300)).encode(), 'simulation.dt'),
    ('100 years', _with(_set(('simulation', 'duration'), 3.2e9)).encode(),
     'simulation.duration'),
    # (the rows are counted before anything else of the matrix is read: one column each keeps
    # the file small, so the test times the check, not the YAML parser)
    ('510-follower graph (above the 500 limit)', _with_flow(_set(
        ('graph', 'adjacency'), np.zeros((510, 1), int).tolist())).encode(), 'at most 500'),
    ('2 MB file', b'# ' + b'x' * 2_000_000 + b'\n', 'larger than'),
    ('maxiter 1e9', _with(_set(('design', 'hinf'),
                               {'method': 'gamma_min', 'maxiter': 10 ** 9})).encode(),
     'design.hinf.maxiter'),
    ('weights of 1e308', _with(_set(('design', 'Q'), 1e308)).encode(), 'design.Q'),
    ('c of 1e308', _with(_set(('design', 'c'), 1e308)).encode(), 'design.c'),
    ('slope of 1e300', _with(lambda r: r['faults'][0].update(slope=1e300)).encode(), 'slope'),
    ('H-infinity gamma 1e-6', _with(_set(('design', 'hinf'), {
        'method': 'iteration', 'gamma': 1e-6})).encode(), 'H-infinity'),
    ('name is a mapping', _with(_set(('name',), {'a': 1})).encode(), 'name'),
]


def test_every_hostile_scenario_gets_one_clear_line(tmp_path):
    """
    ``resilient-mas simulate`` on each hostile file: exit 2, one stderr line naming the fault.

    No traceback, nothing written. Each case runs the real CLI in a process of its own, forked
    from one interpreter that loaded the CLI's modules once (test/forked.py); the first case
    also runs as a fresh ``python -m resilient_mas_ros.cli``, which must answer the same.
    """
    from forked import run_jobs, THIRD_PARTY

    jobs, dirs = [], []
    for i, (case, content, _) in enumerate(CASES):
        d = tmp_path / f'case{i}'
        d.mkdir()
        (d / 'hostile.yaml').write_bytes(content)
        dirs.append((d, sorted(d.rglob('*'))))
        jobs.append({'cli': ['simulate', str(d / 'hostile.yaml'), '--duration', '0.01'],
                     'cwd': str(d), 'stdout': str(tmp_path / f'out{i}'),
                     'stderr': str(tmp_path / f'err{i}')})
    # The timeout only guards against a hang; measured, each case answers well within a second.
    codes, _ = run_jobs(jobs, preload=THIRD_PARTY + ['resilient_mas_ros.cli.simulate'])
    bad = []
    for i, ((case, _, mention), code, (d, before)) in enumerate(zip(CASES, codes, dirs)):
        err = (tmp_path / f'err{i}').read_text(errors='replace')
        lines = err.strip().splitlines()
        if code != 2 or len(lines) != 1 or mention not in lines[0] or 'Traceback' in err:
            bad.append(f'{case}: exit {code}, stderr {err[-1500:]!r}')
        elif sorted(d.rglob('*')) != before:
            bad.append(f'{case}: wrote {sorted(set(d.rglob("*")) - set(before))}')
    assert len(codes) == len(CASES) and not bad, '\n'.join(bad)
    r = subprocess.run([sys.executable, '-m', 'resilient_mas_ros.cli', *jobs[0]['cli']],
                       capture_output=True, text=True, timeout=60, cwd=dirs[0][0])
    assert (r.returncode, r.stderr) == (codes[0], (tmp_path / 'err0').read_text()), r.stderr


# -- property-based: mutated paper scenarios ------------------------------------------------

def _paths(obj, prefix=()):
    """Every key path in the scenario (dict keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, prefix + (i,))
    return out


PATHS = _paths(BASE)

hostile_values = st.one_of(
    st.none(), st.booleans(),
    st.integers(min_value=-10 ** 30, max_value=10 ** 30),
    st.sampled_from([0, -1, 1, 10 ** 400, -10 ** 400, 1e308, -1e308, 1e-300, 1e-9,
                     float('inf'), float('-inf'), float('nan'), 5000, 10 ** 9]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.sampled_from(['all', 'identity', 'theorem1', 'standard', 'linear', 'ramp', 'sensor',
                     'y1', 'zero', 'iteration', '']),
    st.lists(st.integers(-3, 3), max_size=6),
    st.lists(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=5), max_size=5),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def _mutated(draw_path, value, raw):
    d = raw
    for k in draw_path[:-1]:
        d = d[k]
    last = draw_path[-1]
    if value == '__delete__':
        del d[last]
    else:
        d[last] = value


@st.composite
def mutated_scenarios(draw):
    raw = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(raw)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        value = draw(st.one_of(hostile_values, st.just('__delete__')))
        _mutated(path, value, raw)
    return raw


def _run_mutation(raw):
    """Return the outcome of a scenario as the tools treat it: None if valid and finite."""
    try:
        text = yaml.safe_dump(raw)
    except (yaml.YAMLError, RecursionError):
        return 'unrepresentable'
    try:
        sc = parse_scenario(load_yaml_text(text, 'mutated.yaml'), '')
        sc = sc.with_overrides(duration=min(sc.duration, 20 * sc.dt))
        if sc.design.hinf_method != 'pole_placement':   # a search costs seconds: budget it
            sc = sc.with_overrides()
        d = design_for(sc)
        res = simulate(sc, d)
        check_finite_run(res, sc.dt)
        assert np.all(np.isfinite(res.index))
    except PROJECT_ERRORS as exc:
        msg = str(exc)
        assert msg and '\n' not in msg, f'error not on one line: {msg!r}'
        return type(exc).__name__
    return None


@settings(max_examples=500, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated_scenarios())
def test_mutated_scenarios_are_valid_or_one_clear_line(raw):
    if raw.get('design', {}) and isinstance(raw.get('design'), dict):
        h = raw['design'].get('hinf')
        if isinstance(h, dict) and h.get('method') in ('gamma_min', 'iteration'):
            h['time_budget'] = 2.0   # keep a search from costing minutes; still exercised
    event(f'outcome: {_run_mutation(raw) or "valid and finite"}')
