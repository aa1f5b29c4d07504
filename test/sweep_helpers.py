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

"""What the sweep tests read of a run store while a sweep may still be writing it."""
import sqlite3

from resilient_mas_ros.study_store import FILE_NAME


def stored(out, columns='key, status, finished_at, worker'):
    """Rows (tuples of ``columns``) of the run store in directory ``out``; [] before it exists."""
    path = out / FILE_NAME
    if not path.exists():
        return []
    db = sqlite3.connect(f'file:{path}?mode=ro', uri=True, timeout=30)
    try:
        return db.execute(f'SELECT {columns} FROM runs').fetchall()
    except sqlite3.OperationalError:        # the table is not made yet
        return []
    finally:
        db.close()
