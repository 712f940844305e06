"""Worker processes for the evaluation (`uwm.experiments.map_units`, `evaluate_all`).

A spawned worker imports torch, scikit-learn and SciPy again before its first unit, about 3 s
of CPU each time, and every pool starts its workers anew. Where the platform has it (Linux,
macOS), a pool's workers are forked from multiprocessing's fork server instead, which imports
those libraries once (`PRELOAD`) and lives as long as the process that started it; a worker is
then ready in a fraction of a second. Elsewhere (Windows) the workers are spawned as before.

What a forked worker inherits and what it does not:
- the fork server was started once, with the environment of that moment, so each worker first
  takes the environment of the process that made its pool (`_start`), as a spawned worker
  would (the run cache's `UWM_RUNS`, the expected profile); this module imports only the
  standard library, so nothing of the package is imported before that;
- the working directory and `sys.path` are the pool maker's (multiprocessing sends them with
  each worker);
- what torch reads once as it is imported (the CPU code path: `ATEN_CPU_CAPABILITY`,
  `MKL_CBWR`) is that of the fork server's start: set such variables before the command starts,
  as `make` and the emulated-path tests do, never in the middle of it.

A unit must still draw only from its own seeded generators: its numbers are those of one
process byte for byte (`tests/test_experiments.py`).
"""
from __future__ import annotations

import logging
import multiprocessing
import os

PRELOAD = ("numpy", "torch", "scipy.stats", "sklearn.linear_model", "sklearn.pipeline",
           "sklearn.preprocessing", "sklearn.metrics")
"""Imported once by the fork server: the libraries every evaluation worker needs."""


def _start(env: dict, level: int) -> None:
    """A worker's first step: the environment of the pool's maker, and its log level (a quiet
    command's workers are quiet too)."""
    os.environ.clear()
    os.environ.update(env)
    logging.basicConfig(level=level, format="%(message)s")


def context():
    """The fork server's multiprocessing context, with `PRELOAD`, where there is one; else spawn."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))  # no effect once the server runs: it has them
    return ctx


def pool(width: int):
    """A process pool of `width` workers (`context`), each started by `_start`."""
    import concurrent.futures

    return concurrent.futures.ProcessPoolExecutor(width, mp_context=context(), initializer=_start,
                                                  initargs=(dict(os.environ), logging.getLogger().getEffectiveLevel()))
