"""Set-up of each worker process of the embedded cluster (a Dask worker preload)."""

from __future__ import annotations

import signal


def dask_setup(worker) -> None:
    """Ignore SIGINT in the worker.

    A terminal's Ctrl-C reaches the whole process group. The client handles it:
    it saves what is finished and closes the cluster, which ends the workers; a
    worker that died of the signal itself would only print tracebacks.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
