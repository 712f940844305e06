"""Shared test setup: one torch thread (results depend on it), Agg for unit-test figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # tests only: the library never picks a backend, notebooks use inline

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)


XDIST_GROUPS = {
    "notebooks-claims": ("tests/test_notebooks.py::test_notebooks_smoke[claims]",
                         "tests/test_notebooks.py::test_notebooks_smoke_audit"),
    "cpu-paths": ("tests/test_cpu_paths.py::",),
}
"""Tests that run one after another on one worker (node id prefixes). The audit follows the
longer chain on its worker, instead of waiting on a worker of its own for the chain's lock; the
emulated code paths share module fixtures computed under a lock, which a second worker would
wait for."""


def _xdist_group(nodeid: str) -> str:
    return next((g for g, prefixes in XDIST_GROUPS.items() if nodeid.startswith(prefixes)), nodeid)


def pytest_xdist_make_scheduler(config, log):
    """Under `-n` (the `load` default): xdist's group scheduler on `XDIST_GROUPS`, in the
    collection order of `pytest_collection_modifyitems` (not reordered by group size). It hands
    a worker its next unit when two tests are left, not a share of the whole collection at the
    start as `load` does (which gave the first worker the notebook chain and every slow test
    after it, while the other ran out of work)."""
    if config.getvalue("dist") != "load":
        return None  # a --dist the caller chose
    from xdist.scheduler import LoadScopeScheduling

    class Grouped(LoadScopeScheduling):
        def _split_scope(self, nodeid):
            return _xdist_group(nodeid)

    config.option.loadscopereorder = False
    return Grouped(config, log)


def _rank(item) -> int:
    if item.get_closest_marker("notebook"):
        return 0  # the chains; the audit is grouped after the claims chain (XDIST_GROUPS)
    if item.nodeid.startswith(XDIST_GROUPS["cpu-paths"]):
        return 1  # one group, about a minute: early, so the short tests fill around it
    if item.get_closest_marker("slow"):  # those on the shared smoke validation after the others:
        return 3 if "smoke_validation" in item.fixturenames else 2  # it is being computed first
    return 4


def pytest_collection_modifyitems(items):
    """Longest first, so that `-n 2` keeps both workers busy to the end: the two notebook chains
    (one per worker, the smoke audit grouped after the claims chain), the emulated code paths,
    every `slow` test, then the rest. xdist hands each worker a second work unit at the start,
    which runs after its chain: two quick tests follow the chains, so that the code paths go to
    the first worker that finishes its chain."""
    items.sort(key=lambda it: (_rank(it), "audit" in it.name))
    chains = [it for it in items if _rank(it) == 0]
    quick = [it for it in items if _rank(it) == 4][:2]
    items[:] = chains + quick + [it for it in items if _rank(it) != 0 and it not in quick]


SMOKE_VALIDATION = ("lstm_tuning", "protocol_validation")
"""The validation experiments (`experiments.VALIDATION`); neither reads the other's file."""


@pytest.fixture(scope="session")
def _smoke_validation_once(tmp_path_factory):
    """The smoke profile's validation experiments (the search and the tying check), computed once
    for the whole test session, xdist workers included (a file lock each in their shared folder):
    each worker starts with a different one, so the two start side by side, in one run cache."""
    import os
    import subprocess
    import sys

    from filelock import FileLock

    # this session's own folder, common to its xdist workers (each has basetemp/popen-gwN; without
    # xdist, basetemp's parent is shared by every session of the user, and would hand this session
    # the validation of an earlier one, made by other code or another smoke profile)
    base = tmp_path_factory.getbasetemp()
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    shared = base.parent if worker else base
    done = shared / "smoke-validation"
    first = int(worker.removeprefix("gw")) % len(SMOKE_VALIDATION) if worker else 0
    for name in SMOKE_VALIDATION[first:] + SMOKE_VALIDATION[:first]:
        with FileLock(str(shared / f"smoke-validation-{name}.lock")):
            if not (done / f"{name}.ok").exists():
                env = {**os.environ, "UWM_RUNS": str(done / "runs"), "TQDM_DISABLE": "1", "OMP_NUM_THREADS": "1"}
                subprocess.run([sys.executable, "-m", "uwm", "-q", "run", name, "--profile", "smoke",
                                "--out", str(done / "data")], env=env, check=True, timeout=600)
                (done / f"{name}.ok").write_text("")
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
