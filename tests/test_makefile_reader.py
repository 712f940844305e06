"""Makefile facts a reader relies on: each notebook's data prerequisites, quiet notebook runs."""
from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from uwm import paths

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed")
ENV = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}


def _eval(expr: str) -> str:
    r = subprocess.run(["make", "-s", "--no-print-directory", "--eval", f"uwm-print: ; @echo {expr}", "uwm-print"],
                       cwd=paths.ROOT, capture_output=True, text=True, timeout=60, env=ENV)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_audit_notebook_depends_on_the_cost_files():
    deps = _eval("$(call nb_data,notebooks/10_claim_audit.ipynb)").split()
    assert {"data/bench.json", "data/runs.json", "data/paper_reported.json"} <= set(deps)


@pytest.mark.parametrize("nb", ["03_context_probe", "05_action_binding"])
def test_figures_with_paper_markers_depend_on_the_paper_numbers(nb):
    assert "data/paper_reported.json" in _eval(f"$(call nb_data,notebooks/{nb}.ipynb)").split()


def test_notebooks_run_through_the_quiet_runner():
    cmd = _eval("$(RUN_NOTEBOOK)")
    assert "uwm.build.staging" in cmd and "--log-output" not in cmd
    import inspect

    from uwm.build import staging
    assert "papermill_runner.run" in inspect.getsource(staging.run)  # staged runs go over IPC
