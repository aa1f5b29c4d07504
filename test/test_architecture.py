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
The package's seams: an acyclic import graph, one-way layers, ROS-free modules stay ROS-free.

The import graph is read from the source with ``ast`` (every ``import``, also those inside
functions), so a lazy import cannot hide an arrow. The layers (arrows point one way):

    core  <-  topics, recording, plotting  <-  cli  <-  nodes (only nodes/ uses rclpy)

with the named exceptions below: a CLI verb that itself starts a node may import it lazily.
"""
import ast

from ros_procs import ROOT

PKG = 'resilient_mas_ros'
SRC = ROOT / PKG


def _module_name(path):
    rel = path.relative_to(ROOT).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


MODULES = {_module_name(p): p for p in sorted(SRC.rglob('*.py'))}


def _resolve(mod, node):
    """Absolute names imported by one ast Import/ImportFrom node of module ``mod``."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = mod.split('.')
        is_pkg = MODULES[mod].name == '__init__.py'
        base = base[:len(base) - node.level + (1 if is_pkg else 0)]
        prefix = '.'.join(base + ([node.module] if node.module else []))
    else:
        prefix = node.module
    out = []
    for a in node.names:
        full = f'{prefix}.{a.name}'
        out.append(full if full in MODULES else prefix)
    return out


def _type_checking_only(tree):
    """
    Return the ids of the import nodes under ``if TYPE_CHECKING:``.

    Annotations only, never run.
    """
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, 'id', None) == 'TYPE_CHECKING':
            out |= {id(n) for b in node.body for n in ast.walk(b)}
    return out


def imports_of(mod, annotations=False):
    """
    Return {imported name: first line} of every import in ``mod`` that runs.

    {imported name: first line} of every import in ``mod`` that runs (module level or lazy; not
    those under ``if TYPE_CHECKING:`` unless ``annotations``).
    """
    tree = ast.parse(MODULES[mod].read_text(), str(MODULES[mod]))
    skip = set() if annotations else _type_checking_only(tree)
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in skip:
            for name in _resolve(mod, node):
                out.setdefault(name, node.lineno)
    return out


def package_graph(annotations=False):
    """Return {module: set of package modules it imports} (``annotations``: also for types)."""
    graph = {}
    for mod in MODULES:
        deps = set()
        for name in imports_of(mod, annotations):
            # the longest package module that the name is or lies in
            while name and name not in MODULES:
                name = name.rpartition('.')[0]
            if name and name != mod and name != PKG:
                deps.add(name)
        graph[mod] = deps
    return graph


def _find_cycle(graph):
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            c = visit(m)
            if c:
                return c
    return None


def _in(mod, *prefixes):
    return any(mod == f'{PKG}.{p}' or mod.startswith(f'{PKG}.{p}.') for p in prefixes)


#: CLI modules that start a node themselves (so they may import nodes/ or rclpy, lazily)
NODE_STARTING_CLI = {f'{PKG}.cli.replay': 'replay starts the replay node',
                     f'{PKG}.cli.inject': 'inject is a short-lived ROS client',
                     f'{PKG}.cli.watch': 'watch is a read-only ROS client (a dashboard)',
                     f'{PKG}.cli.orchestrate': 'probes the ROS domain with a short-lived node'}
#: modules outside nodes/ that use rclpy lazily, and why
RCLPY_OUTSIDE_NODES = dict(NODE_STARTING_CLI)

#: importing these never loads rclpy (the node-starting CLI verbs load it when they run)
ROS_FREE = sorted(m for m in MODULES if _in(m, 'core', 'recording', 'topics', 'cli', 'plotting')
                  and not m.endswith('.__main__'))   # __main__ runs the CLI when imported


def test_graph_sees_the_package():
    """The graph builder finds the modules and their arrows (it could not fail otherwise)."""
    g = package_graph()
    assert f'{PKG}.core.simulator' in g and f'{PKG}.nodes.follower' in g
    assert f'{PKG}.core.agents' in g[f'{PKG}.core.simulator']
    assert f'{PKG}.topics' in g[f'{PKG}.nodes.follower']
    assert _find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']


def test_import_graph_is_acyclic():
    """No import cycle in the package, counting imports inside functions."""
    cycle = _find_cycle(package_graph())
    assert cycle is None, 'import cycle: ' + ' -> '.join(cycle)


def test_core_is_acyclic_also_in_its_types():
    """
    Within core, no circle even through annotation-only imports (``if TYPE_CHECKING:``).

    The design sits below the protocols and the scenario: certificate <- design <- protocols,
    scenario <- design_files.
    """
    graph = package_graph(annotations=True)
    core = {m: {d for d in deps if _in(d, 'core')} for m, deps in graph.items() if _in(m, 'core')}
    cycle = _find_cycle(core)
    assert cycle is None, 'type-level import circle in core: ' + ' -> '.join(cycle)


def test_layers_point_one_way():
    """
    ``core`` imports only core.

    Nothing outside nodes/ imports nodes/ (except node-starting CLI verbs); topics imports nothing
    of the package.
    """
    bad = []
    for mod, deps in package_graph().items():
        for d in deps:
            if _in(mod, 'core') and not _in(d, 'core'):
                bad.append(f'{mod} -> {d} (core must import only core)')
            if _in(d, 'nodes') and not _in(mod, 'nodes') and mod not in NODE_STARTING_CLI:
                bad.append(f'{mod} -> {d} (only nodes/ and node-starting CLI verbs)')
        if mod == f'{PKG}.topics' and deps:
            bad.append(f'{mod} imports {sorted(deps)} (topic names depend on nothing)')
    assert not bad, '\n'.join(sorted(bad))


def test_rclpy_only_in_nodes():
    """``rclpy`` (and ROS message packages) are imported by nodes/ only, and by the named few."""
    ros = ('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'builtin_interfaces',
           'rcl_interfaces', 'rosgraph_msgs')
    bad = []
    for mod in MODULES:
        if _in(mod, 'nodes') or mod in RCLPY_OUTSIDE_NODES:
            continue
        for name, line in imports_of(mod).items():
            if name.split('.')[0] in ros:
                bad.append(f'{mod}:{line} imports {name}')
    assert not bad, '\n'.join(bad)


def test_every_ros_free_module_imports_without_rclpy():
    """
    Import each ROS-free module in a fresh process: no rclpy.

    Every module of core, topics, recording and the CLI (a verb that starts a node imports it
    when it runs), each in a child forked from an interpreter that loaded only numpy, scipy,
    yaml and tqdm (test/forked.py), then ``'rclpy' not in sys.modules``.
    """
    from forked import run_jobs

    codes, err = run_jobs([{'import': m} for m in ROS_FREE])
    bad = {m: ('imports rclpy' if c == 3 else f'exit {c}') for m, c in zip(ROS_FREE, codes) if c}
    assert len(codes) == len(ROS_FREE) > 30, codes
    assert not bad, f'{bad}\n{err[-3000:]}'


#: exceptions that are no errors (control flow), and why
NOT_ERRORS = {f'{PKG}.cli.orchestrate.Stopped': 'a stop signal, like KeyboardInterrupt',
              f'{PKG}.nodes.lifecycle.StopRequested': 'a stop signal (for KeyboardInterrupt)'}
#: modules that need a package only a sourced ROS 2 has (not on PyPI): checked where it is
OPTIONAL = {f'{PKG}.nodes.launch_support': 'launch_ros'}


def test_every_error_has_the_common_root():
    """Every exception class of the package derives from ResilientMasError and a builtin."""
    import importlib
    import importlib.util
    import inspect

    from resilient_mas_ros.core.errors import ResilientMasError

    found = []
    for mod in MODULES:
        if mod.endswith('.__main__'):
            continue   # runs the CLI when imported; defines nothing
        if mod in OPTIONAL and importlib.util.find_spec(OPTIONAL[mod]) is None:
            continue
        m = importlib.import_module(mod)
        for _, cls in inspect.getmembers(m, inspect.isclass):
            if cls.__module__ == mod and issubclass(cls, BaseException) \
                    and not issubclass(cls, Warning) and cls is not ResilientMasError \
                    and f'{mod}.{cls.__name__}' not in NOT_ERRORS:
                found.append(cls)
                assert issubclass(cls, ResilientMasError), f'{mod}.{cls.__name__}: no common root'
                builtin = [b for b in cls.__mro__[1:] if b.__module__ == 'builtins'
                           and b not in (Exception, BaseException, object)]
                assert builtin, f'{mod}.{cls.__name__} subclasses no specific builtin error'
    assert len(found) >= 12, [c.__name__ for c in found]
