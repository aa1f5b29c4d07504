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
Where a sweep's runs are computed: in this process, a local process pool, or a Dask cluster.

Each executor calls ``fn(task)`` for every task and yields the results in the order they finish;
``fn`` must not raise (the sweep's worker function turns an exception into an error result).
A run the cluster gave up on (it lost the run's worker more often than it retries) is yielded
as ``failed(task, reason)``; a local pool whose worker died raises :class:`ExecutorError`
(the runs stored so far stay; ``--resume`` continues). A task is self-contained (the scenario
as a dict, not a path), so a worker needs only the installed package.

* ``jobs == 1``: in this process, one after another.
* ``jobs > 1``: a pool of ``jobs`` spawned processes (``concurrent.futures``).
* ``scheduler``: a Dask distributed cluster at that address (``dask scheduler`` and ``dask
  worker`` on any hosts; see docs/usage.md). Dask moves a lost worker's runs to another worker
  (at most ``distributed.scheduler.allowed-failures`` times; after that the run is an error).
"""
import concurrent.futures
import multiprocessing

from .core.errors import ResilientMasError

WORKER_WAIT_S = 60.0


class ExecutorError(ResilientMasError, RuntimeError):
    """The executor itself failed (not a run); the message says what and that --resume helps."""


def run_local(fn, tasks, jobs):
    """Yield ``fn(task)`` for every task: in this process (``jobs == 1``) or a spawned pool."""
    if jobs <= 1:
        for task in tasks:
            yield fn(task)
        return
    ctx = multiprocessing.get_context('spawn')
    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=ctx) as pool:
        futures = [pool.submit(fn, t) for t in tasks]
        try:
            for fut in concurrent.futures.as_completed(futures):
                try:
                    yield fut.result()
                except concurrent.futures.process.BrokenProcessPool:
                    raise ExecutorError('a worker process of the pool died (killed, or out of '
                                        'memory)') from None
        finally:
            for fut in futures:
                fut.cancel()


def run_dask(fn, tasks, scheduler, failed, say=print):
    """Yield ``fn(task)`` for every task, computed on the Dask cluster at ``scheduler``."""
    try:
        from distributed import as_completed, Client
    except ImportError:
        raise ExecutorError('--scheduler needs the Dask distributed package (pip install '
                            'distributed)') from None
    try:
        client = Client(scheduler, timeout=f'{WORKER_WAIT_S:.0f}s')
    except (OSError, TimeoutError) as exc:
        raise ExecutorError(f'cannot reach the Dask scheduler at {scheduler}: {exc}') from None
    try:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError:
            raise ExecutorError(f'the Dask scheduler at {scheduler} has no worker after '
                                f'{WORKER_WAIT_S:.0f} s (start one: dask worker '
                                f'{scheduler})') from None
        workers = client.scheduler_info().get('workers', {})
        say(f'sweep: Dask cluster at {scheduler}, {len(workers)} worker(s), '
            f'{sum(w.get("nthreads", 1) for w in workers.values())} thread(s)')
        futures = client.map(fn, tasks, pure=False)
        task_of = dict(zip(futures, tasks))
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # the cluster gave up on the run (KilledWorker, ...)
                    yield failed(task_of[fut], f'the Dask cluster gave up on the run: '
                                 f'{type(exc).__name__}: {exc}')
        finally:
            client.cancel(futures)
    finally:
        client.close()
