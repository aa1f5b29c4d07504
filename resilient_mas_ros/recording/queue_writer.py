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
Keep file work off the ROS callback thread: callbacks append, a writer thread writes.

A subscription callback does one ``deque.append`` (atomic under the GIL, no lock); the writer
thread moves batches into the :class:`.mcap_io.RecordingWriter`, compresses and flushes a
chunk every ``flush_interval`` seconds, so a killed recorder loses at most about one interval.
:meth:`QueueWriter.close` drains the queue and finalizes the file.
"""
from collections import deque
import threading
import time


class QueueWriter:
    """
    Thread-safe front of a :class:`.mcap_io.RecordingWriter`.

    Parameters
    ----------
    writer : RecordingWriter
        Owned from now on: closed by :meth:`close`.
    flush_interval : float
        Seconds between chunk flushes (> 0).
    idle_sleep : float
        Seconds the writer thread sleeps when the queue is empty.

    """

    def __init__(self, writer, flush_interval=1.0, idle_sleep=0.005):
        if not flush_interval > 0:
            raise ValueError(f'flush_interval must be > 0, got {flush_interval}')
        self.writer = writer
        self.flush_interval = float(flush_interval)
        self.idle_sleep = float(idle_sleep)
        self._queue = deque()
        self._lock = threading.Lock()       # guards self.writer
        self._stop = threading.Event()
        self._error = None
        self.enqueued = 0
        self._thread = threading.Thread(target=self._run, name='mcap-writer', daemon=True)
        self._thread.start()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if not self.writer.closed:
            self.close()

    def put(self, channel_id, log_time, publish_time, data, sequence=0):
        """Queue one message (called from ROS callbacks; never blocks)."""
        self._queue.append((channel_id, log_time, publish_time, data, sequence))
        self.enqueued += 1

    def add_topic(self, *args, **kwargs):
        """:meth:`RecordingWriter.add_topic` under the writer lock; returns the channel id."""
        with self._lock:
            return self.writer.add_topic(*args, **kwargs)

    def add_run_info(self, *args, **kwargs):
        """:meth:`RecordingWriter.add_run_info` under the writer lock."""
        with self._lock:
            self.writer.add_run_info(*args, **kwargs)

    def counts(self):
        """Messages written so far per topic (queued ones not included)."""
        with self._lock:
            return self.writer.counts()

    @property
    def pending(self):
        """Messages queued but not yet written."""
        return len(self._queue)

    @property
    def error(self):
        """Return the exception that stopped the writer thread, or None."""
        return self._error

    def _drain(self, batch=None):
        q = self._queue
        n = len(q) if batch is None else min(len(q), batch)
        with self._lock:
            write = self.writer.write
            for _ in range(n):
                cid, log_time, pub_time, data, seq = q.popleft()
                write(cid, log_time, pub_time, data, seq)

    def _run(self):
        last_flush = time.monotonic()
        try:
            while not self._stop.is_set():
                if self._queue:
                    self._drain(batch=2000)   # bounded, so flushes happen under load too
                else:
                    time.sleep(self.idle_sleep)
                if time.monotonic() - last_flush >= self.flush_interval:
                    with self._lock:
                        self.writer.flush()
                    last_flush = time.monotonic()
        except BaseException as exc:   # noqa: BLE001 - reported by close()
            self._error = exc

    def close(self):
        """
        Stop the thread, write what is queued, finalize the file; returns counts per topic.

        Raises
        ------
        Exception
            Whatever made the writer thread fail (disk full, ...), after closing the file.

        """
        self._stop.set()
        self._thread.join()
        try:
            if self._error is None:
                while self._queue:
                    self._drain()
        finally:
            with self._lock:
                self.writer.close()
        if self._error is not None:
            raise self._error
        return self.writer.counts()
