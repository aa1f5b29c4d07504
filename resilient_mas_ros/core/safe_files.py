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
Writing and reading the project's own JSON files without ever clobbering anything else.

A scenario file is shared input: a path it names (``design.gains_file``) must never make the
tools replace a device node, a FIFO, a directory, a symlink or a file the project did not write,
nor write outside the places the user chose. The rules, applied by :func:`write_json_file`:

* the target's folder must already exist (only the project's cache folder is ever created);
* a target that does not exist is created atomically with ``link(2)``, which never replaces
  anything (a name that appears meanwhile makes the write fail, not overwrite);
* an existing target is replaced only if it is a regular file (``lstat``: a symlink is not) that
  the project wrote (``is_ours``), through a temp file in the same folder and ``rename(2)``;
* the temp file is created with ``O_EXCL`` and removed on every path out.

:func:`read_json_file` reads only regular files and at most ``MAX_JSON_BYTES``.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import stat
import tempfile

from typing import Any, Callable, Union

from .errors import UnsafePathError

PathLike = Union[str, os.PathLike]

# A design file is a few kB; anything near this size is not one of ours.
MAX_JSON_BYTES = 16 * 1024 * 1024


def _describe(mode):
    for test, what in ((stat.S_ISLNK, 'a symbolic link'), (stat.S_ISDIR, 'a directory'),
                       (stat.S_ISFIFO, 'a FIFO'), (stat.S_ISCHR, 'a character device'),
                       (stat.S_ISBLK, 'a block device'), (stat.S_ISSOCK, 'a socket')):
        if test(mode):
            return what
    return 'not a regular file'


def read_json_file(path: PathLike, what: str = 'file') -> Any:
    """
    Parse the JSON in the regular file ``path`` (symlinks to one are followed).

    :raises UnsafePathError: ``path`` is not a regular file or is larger than MAX_JSON_BYTES.
    :raises OSError: it cannot be read.  :raises ValueError: it is not JSON.
    """
    path = Path(path)
    # O_NONBLOCK: opening a FIFO must not wait for a writer (regular files ignore the flag).
    with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), 'rb') as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise UnsafePathError(f'{what} {path} is {_describe(st.st_mode)}, not a regular file')
        if st.st_size > MAX_JSON_BYTES:
            raise UnsafePathError(f'{what} {path} is {st.st_size} bytes, more than the '
                                  f'{MAX_JSON_BYTES} a {what} can be')
        data = f.read(MAX_JSON_BYTES + 1)
    return json.loads(data.decode('utf-8'))


def check_writable_target(path: PathLike, is_ours: Callable[[Any], bool],
                          what: str = 'file') -> bool:
    """
    Refuse ``path`` unless writing it would create a new file or replace one of ours.

    :param is_ours: callable taking the parsed JSON of the existing file; true if the project
        wrote it.
    :returns: True if ``path`` exists (and may be replaced), False if it is to be created.
    :raises UnsafePathError: with the reason, in one line.
    """
    path = Path(path)
    parent = path.parent
    if not parent.is_dir():
        raise UnsafePathError(f'{what} {path}: folder {parent} does not exist (it is not '
                              'created for you)')
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    if not stat.S_ISREG(st.st_mode):
        raise UnsafePathError(f'{what} {path} is {_describe(st.st_mode)}; refusing to replace '
                              'it')
    try:
        ours = bool(is_ours(read_json_file(path, what)))
    except (OSError, ValueError):
        ours = False
    if not ours:
        raise UnsafePathError(f'{what} {path} exists and was not written by resilient_mas_ros; '
                              'refusing to replace it')
    return True


def write_json_file(path: PathLike, obj: Any, is_ours: Callable[[Any], bool],
                    what: str = 'file') -> None:
    """Write ``obj`` as JSON to ``path`` following the module's rules; see there."""
    path = Path(path)
    exists = check_writable_target(path, is_ours, what)
    text = json.dumps(obj, indent=1).encode('utf-8')
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f'.{path.name}.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'wb') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        if exists:
            check_writable_target(path, is_ours, what)   # narrow the window; still ours?
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)   # atomic, and never replaces what appeared meanwhile
            except FileExistsError:
                raise UnsafePathError(f'{what} {path} appeared while it was being written; '
                                      'not replaced') from None
    finally:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass


def is_within(path: PathLike, folder: PathLike) -> bool:
    """Return True if ``path`` (resolved) lies inside ``folder`` (resolved)."""
    try:
        Path(path).resolve().relative_to(Path(folder).resolve())
    except ValueError:
        return False
    return True


__all__ = ['MAX_JSON_BYTES', 'read_json_file', 'check_writable_target', 'write_json_file',
           'is_within']
