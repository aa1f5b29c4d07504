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
The documentation: it builds, the README stays short, and what it quotes exists.

The Sphinx site builds with warnings as errors; every command, flag and file the README and the
docs quote exists.

A quoted command is a code span or a code-block line naming ``resilient-mas VERB``, a script of
``scripts/`` or a benchmark; each ``--flag`` that follows it must be an option of that very
command (read from its argparse parser, or from the script's option cases; a per-agent script's
common options from cli/agent.py). A flag quoted on
its own must be an option of some command. A quoted path under ``config/``, ``scripts/``,
``benchmarks/``, ``test/``, ``docs/`` or ``launch/`` must exist.
"""
import re
import subprocess
import sys

import pytest
from resilient_mas_ros import cli
from resilient_mas_ros.cli import agent, orchestrate
from ros_procs import ROOT
from tools import executable

DOCS = ROOT / 'docs'
PAGES = [ROOT / 'README.md'] + sorted(DOCS.glob('*.md'))
HEAD = re.compile(r'(?:\.venv/bin/)?resilient-mas\s+(?P<verb>[a-z]+)'
                  r'|(?:\bscripts/|(?<![\w/.-]))(?P<script>[a-z_]+)\.sh\b'
                  r'|benchmarks/(?P<bench>[a-z_]+)\.py')
FLAG = re.compile(r'(?<![\w-])--[a-z][a-z0-9-]*')
PATH = re.compile(r'(?<![\w/.-])((?:config|scripts|benchmarks|test|docs|launch)/[\w./*-]*\w)')
# flags of other programs the docs quote: pytest, pip / pip-compile, ros2 launch
FOREIGN = {'--durations', '--count', '--basetemp', '--require-hashes', '--upgrade',
           '--upgrade-package', '--show-args'}


def _code(text):
    """Yield the code of ``text``: each line of a fenced block, each inline span."""
    for block in re.findall(r'^```[^\n]*\n(.*?)^```', text, re.S | re.M):
        for line in block.replace('\\\n', ' ').splitlines():
            yield re.split(r'\s#\s', line, maxsplit=1)[0]   # no shell comments
    prose = re.sub(r'^```[^\n]*\n.*?^```', '', text, flags=re.S | re.M)
    yield from (s.replace('\n', ' ') for s in re.findall(r'`([^`]+)`', prose))


def _options(parser):
    return {s for a in parser._actions for s in a.option_strings}


def _subparsers(parser):
    for a in parser._actions:
        if a.__class__.__name__ == '_SubParsersAction':
            return a.choices
    return {}


def _verb_options():
    """{verb: its options, with those of its own sub-verbs (inject set / clear)}."""
    out = {}
    for verb, p in _subparsers(cli.build_parser()).items():
        opts = _options(p)
        for sub in _subparsers(p).values():
            opts |= _options(sub)
        out[verb] = opts
    return out


def _source_options(path):
    """Options a script declares: argparse's add_argument, or a bash case pattern or test."""
    text = path.read_text()
    if path.suffix == '.py':
        return set(re.findall(r"add_argument\(\s*'(--[\w-]+)'", text))
    return set(re.findall(r'^\s*(--[\w-]+)\)', text, re.M)) | \
        set(re.findall(r'== "(--[\w-]+)"', text))


@pytest.fixture(scope='module')
def known():
    verbs = _verb_options()
    scripts = {}
    common = _options(agent.build_parser())   # every per-agent script's options
    for sh in (ROOT / 'scripts').glob('*.sh'):
        opts = _source_options(sh)
        if '_agent.sh' in sh.read_text():   # a per-agent script: the common options too
            opts |= common
        scripts[sh.stem] = opts
    scripts['run_scenario'] = _options(orchestrate.build_parser())
    benches = {b.stem: _source_options(b) for b in (ROOT / 'benchmarks').glob('*.py')}
    every = set().union(*verbs.values(), *scripts.values(), *benches.values()) | FOREIGN
    return verbs, scripts, benches, every


def _quoted_commands():
    """Yield (page, code, head match, flags after it up to the next command)."""
    for page in PAGES:
        for code in _code(page.read_text()):
            heads = list(HEAD.finditer(code))
            for h, nxt in zip(heads, heads[1:] + [None]):
                tail = code[h.end():nxt.start() if nxt else len(code)]
                yield page, code, h, FLAG.findall(tail)


def test_every_quoted_command_and_flag_exists(known):
    verbs, scripts, benches, every = known
    bad = []
    for page, code, h, flags in _quoted_commands():
        where = f'{page.relative_to(ROOT)}: `{code.strip()[:90]}`'
        if h['verb']:
            opts = verbs.get(h['verb'])
            name = f"resilient-mas {h['verb']}"
        elif h['script']:
            opts = scripts.get(h['script'])
            name = f"scripts/{h['script']}.sh"
        else:
            opts = benches.get(h['bench'])
            name = f"benchmarks/{h['bench']}.py"
        if opts is None:
            bad.append(f'{where}: there is no {name}')
            continue
        if h['script'] in ('run_tests', 'soak_tests'):
            continue   # their arguments are pytest's
        bad += [f'{where}: {name} has no option {f}' for f in flags
                if f not in opts | {'--help'} | FOREIGN]
    assert not bad, '\n'.join(bad)


def test_every_flag_quoted_alone_exists_somewhere(known):
    every = known[3]
    bad = []
    for page in PAGES:
        for code in _code(page.read_text()):
            if code.lstrip().startswith('--') and not HEAD.search(code):
                bad += [f'{page.relative_to(ROOT)}: `{code.strip()[:60]}`: no command has {f}'
                        for f in FLAG.findall(code) if f not in every]
    assert not bad, '\n'.join(bad)


def test_every_quoted_path_exists():
    bad = []
    for page in PAGES:
        for code in _code(page.read_text()):
            for p in PATH.findall(code):
                if re.search(r'[*<]|N\.', p) or (ROOT / p).exists():   # a pattern, or real
                    continue
                if p.startswith('docs/') and page.parent == DOCS and (DOCS / p).exists():
                    continue
                bad.append(f'{page.relative_to(ROOT)}: {p}')
    assert not bad, 'quoted paths that do not exist:\n' + '\n'.join(sorted(set(bad)))


def test_the_checker_sees_a_wrong_flag(known, tmp_path, monkeypatch):
    """The flag check can fail: a made-up flag on a real command is caught."""
    page = tmp_path / 'page.md'
    page.write_text('Run `resilient-mas simulate x.yaml --no-such-flag` and\n'
                    '```bash\nscripts/run_scenario.sh a.yaml --mode lockstep --bogus 1\n```\n')
    monkeypatch.setattr(sys.modules[__name__], 'PAGES', [page])
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    with pytest.raises(AssertionError) as err:
        test_every_quoted_command_and_flag_exists(known)
    assert 'has no option --no-such-flag' in str(err.value)
    assert 'has no option --bogus' in str(err.value)
    assert 'no option --mode' not in str(err.value)


def test_readme_is_short():
    lines = (ROOT / 'README.md').read_text().splitlines()
    assert len(lines) <= 200, f'README.md has {len(lines)} lines; the rest belongs in docs/'


def test_no_tracker_numbers_in_docs():
    bad = [f'{p.relative_to(ROOT)}: {m.group(0)}' for p in PAGES
           for m in re.finditer(r'\b(?:issue|stop) #?\d+\b', p.read_text(), re.I)]
    assert not bad, bad


@pytest.mark.slow
def test_sphinx_builds_with_warnings_as_errors(tmp_path):
    sphinx = executable('sphinx-build')
    res = subprocess.run([sphinx, '-W', '--keep-going', '-q', '-b', 'html', str(DOCS),
                          str(tmp_path / 'html')], capture_output=True, text=True, timeout=300,
                         cwd=ROOT)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-5000:]
    html = (tmp_path / 'html' / 'cli.html').read_text()
    assert '--compare-standard' in html and '--outage' in html   # argparse was read
    assert 'design_for' in (tmp_path / 'html' / 'api.html').read_text()   # so were docstrings
