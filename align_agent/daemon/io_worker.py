"""Filesystem work off the control loop's thread.

Whatever the disk decides the latency of (file creation, rename, write,
fsync, log handlers writing files) runs here, in order, in one helper
thread. The loop only queues a call, which takes about a microsecond. On an
SD card or eMMC a rename or fsync can take tens of milliseconds, and a
contact transition is the moment the loop can least afford that. A job that
raises is counted and remembered; it never reaches the loop.

Python logging goes the same way: :func:`log_off_thread` swaps the root
logger's handlers for a ``QueueHandler``, and a ``QueueListener`` thread
writes the records.
"""

from __future__ import annotations

import logging
import logging.handlers
import queue
import threading


class IoWorker:
    def __init__(self, name: str = "align-io"):
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self.errors = 0
        self.last_error = ""
        self.done = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, fn, *args) -> None:
        """Run ``fn(*args)`` on the helper thread, after every job queued before it."""
        self._q.put((fn, args))

    def _run(self) -> None:
        while True:
            job = self._q.get()
            if job is None:
                return
            fn, args = job
            try:
                fn(*args)
            except Exception as e:  # a full disk or a vanished directory: counted, never raised
                self.errors += 1
                self.last_error = f"{getattr(fn, '__qualname__', fn)}: {e}"
            self.done += 1

    def drain(self, timeout: float = 5.0) -> bool:
        """Wait until every job queued so far has run (tests, shutdown)."""
        ev = threading.Event()
        self.submit(ev.set)
        return ev.wait(timeout)

    def close(self, timeout: float = 5.0) -> None:
        """Run what is queued, then stop the thread."""
        self._q.put(None)
        self._thread.join(timeout)


def log_off_thread(logger: logging.Logger | None = None) -> logging.handlers.QueueListener | None:
    """Move ``logger``'s handlers (the root logger's by default) behind a queue: the
    caller's thread only enqueues the record, and a listener thread formats and writes it.
    Returns the started listener (stop it at exit), or None when there is nothing to move."""
    logger = logger or logging.getLogger()
    handlers = [h for h in logger.handlers if not isinstance(h, logging.handlers.QueueHandler)]
    if not handlers:
        return None
    q: queue.SimpleQueue = queue.SimpleQueue()
    listener = logging.handlers.QueueListener(q, *handlers, respect_handler_level=True)
    for h in handlers:
        logger.removeHandler(h)
    logger.addHandler(logging.handlers.QueueHandler(q))
    listener.start()
    return listener
