"""The evaluation's worker processes (`uwm.pools`): forked from a server that outlives a pool,
they must still see the environment of the process that made their pool."""
from __future__ import annotations

import multiprocessing
import os

from uwm import pools


def _getenv(name: str):
    return os.environ.get(name)


def test_a_worker_sees_the_environment_its_pool_was_made_in(monkeypatch):
    # the server was started by the first pool (here, or by an earlier test of this process)
    # with the environment of that moment; a later pool's workers must not inherit that one
    for value in ("first", "second"):
        monkeypatch.setenv("UWM_POOLS_PROBE", value)
        with pools.pool(1) as p:
            assert p.submit(_getenv, "UWM_POOLS_PROBE").result() == value
    monkeypatch.delenv("UWM_POOLS_PROBE")
    with pools.pool(1) as p:
        assert p.submit(_getenv, "UWM_POOLS_PROBE").result() is None


def test_workers_are_spawned_where_there_is_no_fork_server(monkeypatch):
    assert pools.context().get_start_method() == "forkserver"  # this machine (Linux)
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    assert pools.context().get_start_method() == "spawn"
