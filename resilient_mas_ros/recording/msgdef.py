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

r"""
Complete ``ros2msg`` message definitions, as rosbag2 stores them in MCAP schemas.

The text of a type is its ``.msg`` file, then every type it depends on (recursively, each once),
each preceded by a line of 80 ``=`` and a line ``MSG: pkg/Type``. This follows rosbag2's
``LocalMessageDefinitionSource`` (rosbag2_cpp) to the byte: dependencies are found with the same
field-type regex, visited in sorted order, depth first, and separated by ``"\n"`` + delimiter,
so a reader that handles rosbag2 bags (Foxglove, rosbags, mcap_ros2) handles ours.

Definitions are looked up as ``<prefix>/share/<pkg>/msg/<Type>.msg`` for every prefix in
``AMENT_PREFIX_PATH`` (then ``sys.prefix``), the layout of both a sourced ROS 2 install and the
PyPI ROS 2 wheels.
"""
from functools import lru_cache
import os
from pathlib import Path
import re
import sys

from ..core.errors import ResilientMasError

DELIMITER = '=' * 80 + '\n'

# Same patterns as rosbag2_cpp/local_message_definition_source.cpp.
_TYPE_NAME = re.compile(r'^([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)$')
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'))
_MAX_DEPTH = 50


class DefinitionNotFoundError(ResilientMasError, LookupError):
    """No ``.msg`` file for a type (package not installed, or not a ``pkg/msg/Type`` name)."""


def search_prefixes():
    """Install prefixes searched for ``share/<pkg>/msg``: ``AMENT_PREFIX_PATH``, ``sys.prefix``."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    return tuple(prefixes)


def split_type_name(type_name):
    """
    ``('pkg', 'Type')`` of ``pkg/msg/Type`` or ``pkg/Type``.

    Raises
    ------
    DefinitionNotFoundError
        If the name has another shape.

    """
    m = _TYPE_NAME.match(type_name)
    if not m:
        raise DefinitionNotFoundError(f'type name {type_name!r} is not of the form pkg/msg/Type')
    return m.group(1), m.group(2)


def msg_file(type_name, prefixes=None):
    """Path of the ``.msg`` file of ``type_name`` (first match along ``prefixes``)."""
    pkg, name = split_type_name(type_name)
    for prefix in prefixes if prefixes is not None else search_prefixes():
        path = Path(prefix) / 'share' / pkg / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    raise DefinitionNotFoundError(f'no definition of {type_name} (looked for share/{pkg}/msg/'
                                  f'{name}.msg under AMENT_PREFIX_PATH)')


def dependencies(text, package):
    """
    Non-primitive field types of a ``.msg`` text, as written, sorted (``pkg/Type`` form).

    Parameters
    ----------
    text : str
        The ``.msg`` file contents.
    package : str
        Package of the type, prefixed to unqualified field types (``Header`` in std_msgs).

    """
    deps = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if '/' in t else f'{package}/{t}')
    return sorted(deps)


@lru_cache(maxsize=None)
def _load(type_name, prefixes):
    return msg_file(type_name, prefixes).read_text(encoding='utf-8')


def full_text(type_name, prefixes=None):
    r"""
    Return the complete ``ros2msg`` definition of ``type_name``.

    E.g. ``sensor_msgs/msg/JointState``.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``).
    prefixes : sequence of str, optional
        Install prefixes to search; default :func:`search_prefixes`.

    Returns
    -------
    str
        The root ``.msg`` text followed by each dependency as ``"\n" + "=" * 80 + "\n" +
        "MSG: pkg/Type\n" + text``.

    Raises
    ------
    DefinitionNotFoundError
        If the type or one of its dependencies has no ``.msg`` file.

    """
    prefixes = tuple(prefixes) if prefixes is not None else search_prefixes()
    seen = set()

    def append(name, depth):
        if depth <= 0:
            raise DefinitionNotFoundError(f'dependencies of {type_name} nest too deeply')
        text = _load(name, prefixes)
        out = [text]
        for dep in dependencies(text, split_type_name(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += ['\n', DELIMITER, f'MSG: {dep}\n', append(dep, depth - 1)]
        return ''.join(out)

    return append(type_name, _MAX_DEPTH)


def split_full_text(text):
    """Inverse of :func:`full_text`: ``[(type_name or None for the root, msg_text), ...]``."""
    parts = text.split('\n' + DELIMITER)
    out = [(None, parts[0])]
    for part in parts[1:]:
        head, _, body = part.partition('\n')
        if not head.startswith('MSG: '):
            raise ValueError(f'bad delimiter line {head!r} in a ros2msg definition')
        out.append((head[len('MSG: '):].strip(), body))
    return out
