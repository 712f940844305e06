"""Shared test setup: one torch thread (results depend on it), Agg for unit-test figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # tests only: the library never picks a backend, notebooks use inline

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)


def pytest_configure(config):
    """pytest-xdist's default (`load`) scheduler hands each worker a quarter of its share of the
    tests at the start: the first worker got the notebook smoke run together with every slow test
    sorted after it, and ran them one after another while the other worker ran out of work. One
    test at a time (after the two each worker starts with) lets the longest-first order work."""
    if getattr(config.option, "maxschedchunk", "") is None:  # xdist present, option not given
        config.option.maxschedchunk = 1


def _rank(item) -> int:
    if item.get_closest_marker("notebook"):
        return 5 if "audit" in item.name else 0  # the audit waits for both chains: last
    if item.get_closest_marker("slow"):  # those on the shared smoke validation after the others:
        return 2 if "smoke_validation" in item.fixturenames else 1  # it is being computed first
    return 3


def pytest_collection_modifyitems(items):
    """Longest first, so that `-n 2` keeps both workers busy to the end: the two notebook chains
    (one per worker), then every `slow` test, then the rest, and the smoke audit last (it waits
    for both chains). xdist starts each worker with two tests, the second of which waits for the
    first: after each chain comes a quick test (milliseconds), so the two chains start at once
    on different workers."""
    items.sort(key=_rank)
    chains = [it for it in items if _rank(it) == 0]
    quick = [it for it in items if _rank(it) == 3]
    if chains and len(quick) >= len(chains):
        rest = [it for it in items if it not in chains and it not in quick[:len(chains)]]
        head = [x for pair in zip(chains, quick) for x in pair]
        items[:] = head + rest


@pytest.fixture(scope="session")
def _smoke_validation_once(tmp_path_factory):
    """The smoke profile's validation experiments (the search and the tying check), computed once
    for the whole test session, xdist workers included (a file lock in their shared folder)."""
    import os
    import subprocess
    import sys

    from filelock import FileLock

    # this session's own folder, common to its xdist workers (each has basetemp/popen-gwN; without
    # xdist, basetemp's parent is shared by every session of the user, and would hand this session
    # the validation of an earlier one, made by other code or another smoke profile)
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    done = shared / "smoke-validation"
    with FileLock(str(shared / "smoke-validation.lock")):
        if not (done / "ok").exists():
            env = {**os.environ, "UWM_RUNS": str(done / "runs"), "TQDM_DISABLE": "1", "OMP_NUM_THREADS": "1"}
            for name in ("lstm_tuning", "protocol_validation"):
                subprocess.run([sys.executable, "-m", "uwm", "-q", "run", name, "--profile", "smoke",
                                "--out", str(done / "data")], env=env, check=True, timeout=600)
            (done / "ok").write_text("")
    return done


@pytest.fixture
def smoke_validation(_smoke_validation_once, tmp_path):
    """A copy, for this test alone, of the smoke validation files (`data/`) and of the run cache
    that holds their runs (`runs/`), under tmp_path."""
    import shutil

    for sub in ("data", "runs"):
        shutil.copytree(_smoke_validation_once / sub, tmp_path / sub)
    return tmp_path / "data", tmp_path / "runs"


@pytest.fixture
def smoke_validation_runs(_smoke_validation_once, tmp_path):
    """A copy, for this test alone, of the shared smoke validation's run cache only (its trained
    runs and the search's study) as tmp_path/runs, without its data files: an experiment started
    from an empty data folder still runs the validation experiments first (`experiments.default_universe`),
    and they find their runs trained and the search finished."""
    import shutil

    shutil.copytree(_smoke_validation_once / "runs", tmp_path / "runs")
    return tmp_path / "runs"


@pytest.fixture
def tmp_data(tmp_path):
    """An empty data folder (write EXP.json files here instead of the repo's data/)."""
    d = tmp_path / "data"
    d.mkdir()
    return d
