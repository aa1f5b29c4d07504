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
The run store of a sweep: one SQLite row per finished run, committed the moment it finishes.

``DIR/runs.sqlite`` (write-ahead log, one transaction per run) holds a row per run, keyed by
:func:`run_key` -- the run's ``--set`` values, seed and protocol -- with the hash of the
scenario it was made from, the package version, its status (``ok`` with its metrics, or
``error`` with the error text), its CPU time and the worker that ran it. A sweep killed by any
signal, SIGKILL included, loses only the runs in flight: the committed rows survive, and
``--resume`` computes only the runs that are missing (or failed). A run is stored once: a run
an engine computed twice (a lost worker's task retried) is kept the first time.

Only the standard library (``sqlite3``); no ROS.
"""
import hashlib
import json
from pathlib import Path
import sqlite3
import time

from .core.errors import ResilientMasError

FILE_NAME = 'runs.sqlite'
SCHEMA = 1
_TABLES = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,          -- run_key(settings, seed, protocol)
    settings TEXT NOT NULL,        -- JSON [[path, value], ...]: the run's --set values
    seed INTEGER NOT NULL,
    protocol TEXT NOT NULL,
    scenario_hash TEXT NOT NULL,
    version TEXT NOT NULL,         -- the package version that computed it
    status TEXT NOT NULL CHECK (status IN ('ok', 'error')),
    metrics TEXT,                  -- JSON {metric: value} when ok
    error TEXT,                    -- 'ExceptionType: message' when error
    cpu_s REAL,
    worker TEXT,
    finished_at REAL NOT NULL      -- Unix time of the commit
);
"""


class StoreError(ResilientMasError, ValueError):
    """The run store cannot be made, opened or continued; the message says why and what to do."""


def run_key(settings, seed, protocol):
    """Return the identity of one run: canonical JSON of its ``--set`` values, seed, protocol."""
    return json.dumps([[list(p) for p in settings], int(seed), str(protocol)],
                      sort_keys=True, separators=(',', ':'), default=str)


def scenario_hash(raw):
    """SHA-256 (hex) of a scenario dict as canonical JSON: what a stored run was made from."""
    text = json.dumps(raw, sort_keys=True, separators=(',', ':'), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


class RunStore:
    """
    The store in ``directory`` for the sweep of the scenario with hash ``scen_hash``.

    :param resume: continue a store that holds runs; without it such a store is refused (a
        sweep never overwrites finished runs by accident).
    :param fresh: delete an existing store first (its runs are recomputed).
    :raises StoreError: a store with runs and neither flag; a store of another scenario; a file
        that is not a run store.
    """

    def __init__(self, directory, scen_hash, version, resume=False, fresh=False):
        self.path = Path(directory) / FILE_NAME
        self.scenario_hash, self.version = scen_hash, version
        if fresh:
            for suffix in ('', '-wal', '-shm'):
                Path(str(self.path) + suffix).unlink(missing_ok=True)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None, timeout=30)
            self.db.execute('PRAGMA journal_mode=WAL')
            # WAL with synchronous=NORMAL: a killed process loses no committed run
            self.db.execute('PRAGMA synchronous=NORMAL')
            self.db.executescript(_TABLES)
            meta = dict(self.db.execute('SELECT key, value FROM meta'))
            stored = self.db.execute('SELECT count(*) FROM runs').fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise StoreError(f'{self.path} is not a run store ({exc}); choose another --out') \
                from None
        if stored and not resume:
            raise StoreError(f'{self.path} already holds {stored} run(s) of a sweep: --resume '
                             'continues it, --fresh recomputes everything, or choose another '
                             '--out')
        if meta.get('scenario_hash', scen_hash) != scen_hash:
            raise StoreError(f'{self.path} holds runs of another scenario (hash '
                             f'{meta["scenario_hash"][:12]}, this one {scen_hash[:12]}): the '
                             'scenario file, --duration or --dt changed; --fresh recomputes '
                             'everything, or choose another --out')
        if meta.get('schema', str(SCHEMA)) != str(SCHEMA):
            raise StoreError(f'{self.path} has store schema {meta["schema"]}, this version '
                             f'writes {SCHEMA}; choose another --out')
        self.db.executemany('INSERT OR IGNORE INTO meta VALUES (?, ?)',
                            [('schema', str(SCHEMA)), ('scenario_hash', scen_hash),
                             ('created_by', version), ('created_at', repr(time.time()))])

    def finished(self):
        """``{key: row}`` of the runs stored with status ok (row as :meth:`rows` gives)."""
        return {k: r for k, r in self.rows().items() if r['status'] == 'ok'}

    def rows(self):
        """Every stored run: ``{key: {status, metrics, error, version, cpu_s, worker}}``."""
        out = {}
        for key, status, metrics, error, version, cpu, worker in self.db.execute(
                'SELECT key, status, metrics, error, version, cpu_s, worker FROM runs'):
            out[key] = {'status': status, 'metrics': json.loads(metrics) if metrics else None,
                        'error': error, 'version': version, 'cpu_s': cpu, 'worker': worker}
        return out

    def commit(self, settings, seed, protocol, result):
        """
        Store one finished run now (its own transaction); return False if it was stored already.

        ``result``: ``{'metrics': {...}}`` or ``{'error': 'text'}``, optionally ``cpu_s`` and
        ``worker``. A failed run stored earlier is replaced by a new result (``--resume``
        retries failures); a successful one is never replaced.
        """
        key = run_key(settings, seed, protocol)
        ok = result.get('error') is None
        values = (key, json.dumps([list(p) for p in settings], default=str), int(seed),
                  protocol, self.scenario_hash, self.version, 'ok' if ok else 'error',
                  json.dumps(result['metrics']) if ok else None, result.get('error'),
                  result.get('cpu_s'), result.get('worker'), time.time())
        with self.db:
            self.db.execute('BEGIN IMMEDIATE')
            old = self.db.execute('SELECT status FROM runs WHERE key = ?', (key,)).fetchone()
            if old is not None and old[0] == 'ok':
                return False
            self.db.execute('INSERT OR REPLACE INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?,?)',
                            values)
        return True

    def close(self):
        self.db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
