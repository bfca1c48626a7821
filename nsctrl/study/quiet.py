"""Dask worker preload of ``--scheduler local``: the LocalCluster's worker processes
ignore SIGINT. A Ctrl-C at the terminal reaches the whole process group; the study's
own process handles it (cancels the tasks, closes the cluster, keeps the parts), and
the workers would otherwise die printing tracebacks first."""

import signal


def dask_setup(worker) -> None:  # called by distributed in the worker process
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: leave it
        pass
