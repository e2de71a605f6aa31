"""Stopping a run with Ctrl-C, and keeping what it had computed.

A long run must stop within a second or two of Ctrl-C and hand back its completed
avalanches. Python delivers SIGINT to the main thread only, and only between two
bytecodes: a compiled kernel that runs for minutes in the main thread would not see it
until it returns. So:

* the resumable kernels (:mod:`drumflow._kernels`) return to Python after a bounded number
  of steps (``C_STEP_PAUSE``), and the loop that calls them asks :class:`StopRequest` after
  every call;
* the parallel kernels (the fast path, chains on threads) run in worker threads and poll a
  shared flag (:attr:`StopRequest.flag`, one int64 that a compiled kernel can read), while
  the main thread waits in short, interruptible slices (:func:`run_on_threads`).

While a :class:`StopRequest` is active in the main thread, the first Ctrl-C only sets the
flag: the run ends at its next check and raises :class:`RunInterrupted` holding the
completed part (also when the run had just finished: a Ctrl-C is never swallowed). A second
Ctrl-C raises :class:`KeyboardInterrupt` at once.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

import numpy as np

__all__ = ["RunInterrupted", "StopRequest", "run_on_threads"]


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run; :attr:`result` holds what was complete when it stopped.

    A subclass of :class:`KeyboardInterrupt`, so that code which does not look for it still
    stops as on any Ctrl-C.

    Parameters
    ----------
    result : object
        The partial result (for :func:`drumflow.simulate`, a :class:`~drumflow.run.Run` whose
        ``metadata["interrupted"]`` is true and whose table holds the completed avalanches).
    """

    def __init__(self, result: Any):
        super().__init__("interrupted")
        self.result = result


class StopRequest:
    """A stop flag that Ctrl-C sets, which compiled kernels and worker threads poll.

    Use it as a context manager around a run. In the main thread it replaces the SIGINT
    handler for the duration (and restores the previous one on exit); elsewhere (a run
    started from a worker thread), or where SIGINT is ignored (a background job), it installs
    nothing and only :meth:`set` stops it.

    Examples
    --------
    >>> with StopRequest() as stop:
    ...     stop.requested
    False
    >>> stop.set(); stop.requested, int(stop.flag[0])
    (True, 1)
    """

    def __init__(self) -> None:
        #: One int64 that the kernels read: nonzero means stop.
        self.flag = np.zeros(1, dtype=np.int64)
        self._previous = None
        self._installed = False

    @property
    def requested(self) -> bool:
        """Whether a stop has been asked for."""
        return bool(self.flag[0])

    def set(self) -> None:
        """Ask the run to stop at its next check."""
        self.flag[0] = 1

    def _handler(self, signum, frame) -> None:
        if self.flag[0]:
            raise KeyboardInterrupt  # the second Ctrl-C: at once
        self.set()

    def __enter__(self) -> StopRequest:
        # a process started with SIGINT ignored (a background job) keeps ignoring it
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
        ):
            try:
                self._previous = signal.signal(signal.SIGINT, self._handler)
                self._installed = True
            except ValueError:  # not in the main interpreter (a subinterpreter)
                self._installed = False
        return self

    def __exit__(self, *exc) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False


def run_on_threads(tasks, threads: int, stop: StopRequest, poll=None, every: float = 0.1) -> list:
    """Run ``tasks`` (callables without arguments) on ``threads`` threads; their results in order.

    The main thread waits in slices of ``every`` seconds, calling ``poll()`` after each (a
    progress bar), so that Ctrl-C sets ``stop`` at once; the tasks are expected to poll
    ``stop`` and return early. A task that fails sets ``stop`` too, so that the others end,
    and its exception is raised here.

    Parameters
    ----------
    tasks : iterable of callable
        The work, each a callable without arguments; all are submitted at once.
    threads : int
        The number of worker threads.
    stop : StopRequest
        The stop flag the tasks poll; set here when a task fails (Ctrl-C sets it through
        its handler).
    poll : callable, optional
        Called without arguments after each wait of ``every`` seconds (e.g. to update a
        progress bar); ``None``: nothing is called.
    every : float
        The longest the main thread waits at a time, in seconds.

    Returns
    -------
    list
        The result of each task, in the order of ``tasks``.

    Raises
    ------
    Exception
        The exception of a task that failed.
    """
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    with ThreadPoolExecutor(max_workers=threads) as pool:
        futures = [pool.submit(task) for task in tasks]
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=every, return_when=FIRST_EXCEPTION)
            if poll is not None:
                poll()
            if any(f.exception() is not None for f in finished):
                stop.set()
        return [f.result() for f in futures]
