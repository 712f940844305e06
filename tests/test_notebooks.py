"""Notebook checks: static rules for every notebook, then a smoke run of the whole sequence.

The smoke run is three tests: two chains of notebooks that share nothing (`GROUPS`), which the
two xdist workers run side by side, then 07 and 10 on the data of both (`AUDITS`: they audit
what the others write). Each chain starts from an empty data folder, so its first notebook still
runs the validation experiments (the search and the tying check) before its own; their trained
runs and the search's study come from the run cache the whole test session shares (conftest's
smoke validation), not from a second training.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess

import pytest

from uwm import paths

NOTEBOOKS = sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
PARAMETERS = {"PROFILE", "RETRAIN", "SEEDS", "DATA_DIR", "FIGURES_DIR"}
CELL_TIMEOUT_S = 600
NO_NOTEBOOKS = pytest.mark.skip(reason="no notebooks/NN_*.ipynb yet")
# Logic belongs in uwm/, notebooks only call it.
DEFINITION = re.compile(r"^\s*(async\s+def|def|class)\s|^\s*lambda\b|^\s*[\w.]+\s*=\s*lambda\b")

nb_params = [pytest.param(p, id=p.stem) for p in NOTEBOOKS] or [pytest.param(None, marks=NO_NOTEBOOKS)]


def read(path):
    return json.loads(path.read_text(encoding="utf-8"))


def code_cells(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def source(cell):
    s = cell["source"]
    return "".join(s) if isinstance(s, list) else s


# ------------------------------------------------------------------ static checks

@pytest.mark.parametrize("path", nb_params)
def test_committed_without_outputs(path):
    nb = read(path)
    dirty = [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code"
             and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not dirty, f"cells {dirty} carry outputs: commit the notebook stripped"
    assert "papermill" not in nb["metadata"], "an executed copy was committed (papermill metadata)"
    tags = [t for c in nb["cells"] for t in c.get("metadata", {}).get("tags", [])]
    assert "injected-parameters" not in tags, "papermill's injected cell was committed"


@pytest.mark.parametrize("path", nb_params)
def test_kernelspec_is_python3(path):
    ks = read(path)["metadata"].get("kernelspec", {})
    assert ks.get("name") == "python3", f"kernelspec {ks!r}: use `jupytext --set-kernel python3`"


@pytest.mark.parametrize("path", nb_params)
def test_parameters_cell(path):
    import papermill as pm

    nb = read(path)
    tagged = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, f"{len(tagged)} cells tagged `parameters`, need exactly one"
    assert tagged[0]["cell_type"] == "code"
    names = set(pm.inspect_notebook(str(path)))
    assert names == PARAMETERS, f"parameters {sorted(names)} != {sorted(PARAMETERS)}"


@pytest.mark.parametrize("path", nb_params)
def test_no_definitions_in_notebook(path):
    bad = [(i, line) for i, c in enumerate(code_cells(read(path)))
           for line in source(c).splitlines() if DEFINITION.match(line)]
    assert not bad, f"define functions in uwm/, not in the notebook: {bad}"


@pytest.mark.skipif(shutil.which("make") is None, reason="GNU make not installed")
@pytest.mark.parametrize("target", ["figures", "smoke"])
def test_make_dry_run_lists_every_notebook(target):
    if not NOTEBOOKS:
        pytest.skip("no notebooks/NN_*.ipynb yet")
    # -B: list every step even when build/ is up to date; -n: run nothing.
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    out = subprocess.run(["make", "-n", "-B", "--no-print-directory", target], cwd=paths.ROOT,
                         capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    for nb in NOTEBOOKS:
        assert f"notebooks/{nb.name}" in out.stdout, f"`make -n {target}` skips {nb.name}"
    runs = [ln for ln in out.stdout.splitlines() if "uwm.build.staging" in ln]  # papermill, staged
    assert len(runs) == len(NOTEBOOKS)
    assert "uwm run" not in out.stdout, f"`make {target}` must never chain to training"
    if target == "smoke":
        assert all("DATA_DIR ../build/smoke/data" in ln and "RETRAIN True" in ln for ln in runs)
    else:
        assert all("RETRAIN False" in ln and "PROFILE paper" in ln for ln in runs)


# ------------------------------------------------------------------ smoke execution

AUDITS = ("07_multiverse", "10_claim_audit")
"""Read the smoke data of every other notebook (the Makefile's SMOKE_AUDIT): they run last."""
GROUPS = {"claims": ("00_theorem_check", "01_invariants", "02_collapse", "03_context_probe",
                     "04_blind_rollout", "05_action_binding", "06_ablations"),
          "ours": ("08_predictors", "09_belief", "11_regime", "12_testbeds")}
"""The rest in two chains that share nothing but the validation's run cache, so the two xdist
workers run them side by side: 09 reuses 08's runs, so they stay in one chain. 12 runs without
the spring's smoke files of 03–05 (its figure and tables say which are absent; the paper-profile
`make figures` and `tests/test_figure_style.py` draw it with them), so that the chains stay
independent and about equally long."""


def _snapshot():
    """Hashes of everything the smoke run must leave alone."""
    files = [paths.README, *sorted(paths.DATA.rglob("*")), *sorted(paths.FIGURES.rglob("*"))]
    return {str(f.relative_to(paths.ROOT)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in files if f.is_file()}


def _folders(folder):
    """folder/{data,figures,executed}, made, with the committed paper numbers the audit reads."""
    data, figures, executed = folder / "data", folder / "figures", folder / "executed"
    for d in (data, figures, executed):
        d.mkdir(parents=True, exist_ok=True)
    reference = paths.DATA / "paper_reported.json"  # committed; the audit compares against it
    if reference.exists() and not (data / reference.name).exists():
        shutil.copy(reference, data / reference.name)
    return data, figures, executed


def _run(names, folder, runs) -> list[str]:
    """Run notebooks `names` in order (the Makefile's runner: the kernel over IPC, the executed
    copy written once) into folder/{data,figures,executed}; one line per failure."""
    import papermill as pm

    from uwm.build import papermill_runner

    data, figures, executed = _folders(folder)
    env = {**os.environ, "TQDM_DISABLE": "1", "UWM_RUNS": str(runs)}  # never the paper-profile run cache
    failures = []
    old = dict(os.environ)
    os.environ.update(env)  # the kernels inherit the environment
    try:
        for name in names:
            nb = paths.NOTEBOOKS / f"{name}.ipynb"
            try:
                papermill_runner.run(nb, executed / nb.name, {"PROFILE": "smoke", "RETRAIN": True,
                                                              "DATA_DIR": str(data), "FIGURES_DIR": str(figures)},
                                     cwd=str(paths.NOTEBOOKS), execution_timeout=CELL_TIMEOUT_S)
            except pm.PapermillExecutionError as e:
                failures.append(f"{nb.name}: cell {e.cell_index}: {e.ename}: {e.evalue}")
            except Exception as e:  # kernel death, timeout, bad notebook JSON
                failures.append(f"{nb.name}: {type(e).__name__}: {e}")
    finally:
        os.environ.clear()
        os.environ.update(old)
    return failures


@pytest.fixture(scope="session")
def _smoke_groups(tmp_path_factory, _smoke_validation_once):
    """Each chain of `GROUPS` run once per test session, by the first worker that asks for it
    (a file lock per chain in the session's shared folder): its folders and failures."""
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    shared = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "smoke-notebooks"
    shared.mkdir(exist_ok=True)

    def get(group: str) -> tuple:
        folder = shared / group
        with FileLock(str(shared / f"{group}.lock")):
            if not (folder / "result.json").exists():
                runs = folder / "runs"
                shutil.copytree(_smoke_validation_once / "runs", runs)
                before = _snapshot()
                failures = _run(GROUPS[group], folder, runs)
                if _snapshot() != before:
                    failures.append("the smoke run wrote into data/, figures/ or README.md")
                (folder / "result.json").write_text(json.dumps(failures))
        return folder, json.loads((folder / "result.json").read_text())

    return get


@pytest.mark.notebook
@pytest.mark.slow
@pytest.mark.timeout(3600)
@pytest.mark.parametrize("group", list(GROUPS))
def test_notebooks_smoke(group, _smoke_groups):
    if not NOTEBOOKS:
        pytest.skip("no notebooks/NN_*.ipynb yet")
    folder, failures = _smoke_groups(group)
    assert not failures, "notebooks failed (executed copies in %s):\n  %s" % (folder / "executed", "\n  ".join(failures))
    written = sorted(p.name for p in (folder / "data").glob("*.json"))
    # the folder started empty: the chain's first notebook ran the validation experiments itself
    assert {"lstm_tuning.json", "protocol_validation.json"} <= set(written), written
    if group == "claims":
        data = folder / "data"
        for name in ("collapse", "action_binding"):  # the implementation check is made where the runs are
            check = json.loads((data / f"{name}.json").read_text(encoding="utf-8"))["checks"]["stop_gradient"]
            assert check["ok"] is True and check["n_models"] >= 1, (name, check)
        assert json.loads((data / "action_binding.json").read_text(encoding="utf-8"))["config"]["actions"]


@pytest.mark.notebook
@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_notebooks_smoke_audit(tmp_path, smoke_validation_runs, _smoke_groups):
    """07 and 10 on the data of both chains (waiting for the other worker's chain, or running it)."""
    if not NOTEBOOKS:
        pytest.skip("no notebooks/NN_*.ipynb yet")
    data = tmp_path / "data"
    data.mkdir()
    for group in GROUPS:
        folder, failures = _smoke_groups(group)
        assert not failures, f"chain {group} failed first: {failures}"
        for f in (folder / "data").glob("*.json"):
            shutil.copy(f, data / f.name)  # the validation files of both chains are the same choices
    before = _snapshot()
    failures = _run(AUDITS, tmp_path, smoke_validation_runs)
    assert not failures, "notebooks failed (executed copies in %s):\n  %s" % (tmp_path / "executed", "\n  ".join(failures))
    assert _snapshot() == before, "the smoke run wrote into data/, figures/ or README.md"
    assert (data / "multiverse.json").exists() and (tmp_path / "figures" / "claims.json").exists()


def test_the_smoke_chains_cover_every_notebook_once():
    names = [*GROUPS["claims"], *GROUPS["ours"], *AUDITS]
    assert sorted(names) == [p.stem for p in NOTEBOOKS] and len(set(names)) == len(names)
