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
A YAML reader for shared input files: bounded in size, nesting and alias expansion.

``yaml.safe_load`` builds only plain data, but it still lets a 1 kB file expand into gigabytes
through aliases (each alias is a reference to an earlier node, so nine aliases of nine aliases
of ... are cheap to parse and explode only when something walks them), recurses without bound
on deep nesting, and raises multi-line errors. :func:`load_yaml_text` composes the node graph
first, measures its size as it would be once every alias is expanded (memoized, so the
measurement is linear in the file), and refuses it before any Python object is built.
Every error is one :class:`YamlInputError` line: ``FILE:LINE:COL: message``.
"""
from __future__ import annotations

import os

from typing import Any, Union

import yaml

from .errors import ScenarioError

PathLike = Union[str, os.PathLike]

MAX_FILE_BYTES = 1024 * 1024        # a scenario of 1,000 followers is ~100 kB
MAX_DEPTH = 32                      # the schema nests 5 deep
MAX_EXPANDED_NODES = 500_000        # nodes after expanding every alias


class YamlInputError(ScenarioError):
    """A YAML file that cannot or must not be read; the message is ``FILE:LINE:COL: why``."""

    def __init__(self, message: str) -> None:
        super().__init__('', message)


def _where(source, mark):
    if mark is None:
        return f'{source}'
    return f'{source}:{mark.line + 1}:{mark.column + 1}'


def _one_line(text):
    return ' '.join(str(text).split())


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader that stops composing past MAX_DEPTH levels of nesting."""

    def __init__(self, stream, source):
        super().__init__(stream)
        self._depth = 0
        self._source = source

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlInputError(f'{_where(self._source, mark)}: nesting deeper than '
                                     f'{MAX_DEPTH} levels')
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(node, memo, source):
    """Return number of nodes of ``node`` with every alias expanded; raises past the budget."""
    key = id(node)
    if key in memo:
        return memo[key]
    if isinstance(node, yaml.ScalarNode):
        size = 1
    elif isinstance(node, yaml.SequenceNode):
        size = 1 + sum(_expanded_size(c, memo, source) for c in node.value)
    else:
        size = 1 + sum(_expanded_size(k, memo, source) + _expanded_size(v, memo, source)
                       for k, v in node.value)
    if size > MAX_EXPANDED_NODES:
        raise YamlInputError(f'{_where(source, node.start_mark)}: expands to more than '
                             f'{MAX_EXPANDED_NODES} values (an alias bomb?); refused')
    memo[key] = size
    return size


def load_yaml_text(text: str, source: str = '<string>') -> Any:
    """
    Parse YAML ``text`` into plain data within the module's bounds.

    :raises YamlInputError: malformed YAML, too deep, too large once expanded; one line.
    """
    loader = _BoundedLoader(text, source)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, {}, source)
        return loader.construct_document(node)
    except YamlInputError:
        raise
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = _one_line(' '.join(p for p in (exc.context, exc.problem) if p))
        raise YamlInputError(f'{_where(source, mark)}: not valid YAML: {what}') from None
    except yaml.YAMLError as exc:
        raise YamlInputError(f'{source}: not valid YAML: {_one_line(exc)}') from None
    except RecursionError:   # belt and braces: MAX_DEPTH keeps this far away
        raise YamlInputError(f'{source}: nested too deeply') from None
    finally:
        loader.dispose()


def read_yaml_file(path: PathLike, what: str = 'scenario file') -> Any:
    """
    Read a UTF-8 YAML file of at most MAX_FILE_BYTES; see :func:`load_yaml_text`.

    :raises YamlInputError: unreadable, too large, not UTF-8, or not acceptable YAML.
    """
    try:
        with open(path, 'rb') as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise YamlInputError(f'cannot read {what} {path}: {exc.strerror or exc}') from None
    if len(data) > MAX_FILE_BYTES:
        raise YamlInputError(f'{path}: larger than {MAX_FILE_BYTES // 1024} KiB; a {what} is '
                             'a few kB')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        line = data.count(b'\n', 0, exc.start) + 1
        col = exc.start - (data.rfind(b'\n', 0, exc.start) + 1) + 1
        raise YamlInputError(f'{path}:{line}:{col}: not UTF-8 text (byte '
                             f'0x{data[exc.start]:02x})') from None
    if '\x00' in text:
        raise YamlInputError(f'{path}: contains NUL bytes; not a text file')
    return load_yaml_text(text, str(path))


__all__ = ['YamlInputError', 'load_yaml_text', 'read_yaml_file', 'MAX_FILE_BYTES', 'MAX_DEPTH',
           'MAX_EXPANDED_NODES']
