"""The package as installed: console script, version, declared dependencies, CLI output."""
from __future__ import annotations

import ast
import logging
import re
import subprocess
import sys
import tomllib

from uwm import __version__, cli, paths

PYPROJECT = tomllib.loads((paths.ROOT / "pyproject.toml").read_text(encoding="utf-8"))
# import name -> distribution name, where they differ
DIST = {"sklearn": "scikit-learn", "markdown_it": "markdown-it-py", "jupyter_server_mathjax": "jupyter-server-mathjax",
        "dask": "dask", "yaml": "pyyaml"}
STDLIB = set(sys.stdlib_module_names)


def _imports() -> set:
    names = set()
    for f in (paths.ROOT / "uwm").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in STDLIB and n != "uwm"}


def _dist(req: str) -> str:
    return re.split(r"[<>=!~\[ ;]", req, maxsplit=1)[0].lower().replace("_", "-")


def test_every_runtime_import_is_declared():
    declared = {_dist(r) for r in PYPROJECT["project"]["dependencies"]}
    missing = sorted(n for n in _imports() if DIST.get(n, n).lower().replace("_", "-") not in declared)
    assert not missing, f"imported by uwm/ but not in [project] dependencies: {missing}"
    assert {"cycler", "threadpoolctl"} <= declared


def test_test_tools_are_not_runtime_dependencies():
    declared = {_dist(r) for r in PYPROJECT["project"]["dependencies"]}
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert {"pytest", "pytest-xdist", "hypothesis"} <= {_dist(r) for r in extras["test"]}
    assert not declared & {"pytest", "pytest-xdist", "pytest-timeout", "hypothesis", "jupytext"}


def test_console_script_and_metadata():
    proj = PYPROJECT["project"]
    assert proj["scripts"]["uwm"] == "uwm.cli:main"
    assert proj.get("authors") and proj.get("classifiers") and proj.get("urls")


def test_version():
    r = subprocess.run([sys.executable, "-m", "uwm", "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"uwm {__version__}"


def test_list_columns_are_aligned(capsys):
    assert cli.main(["list"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln]
    starts = {ln.index("notebooks/") for ln in lines}
    summary_starts = {len(ln) - len(ln.split(".ipynb", 1)[1].lstrip()) for ln in lines}
    assert len(lines) >= 7 and len(starts) == 1 and len(summary_starts) == 1


def test_quiet_and_verbose_set_the_log_level():
    cli.setup_logging(quiet=True)
    assert logging.getLogger().level == logging.WARNING
    cli.setup_logging(verbose=True)
    assert logging.getLogger().level == logging.DEBUG
    cli.setup_logging()
    assert logging.getLogger().level == logging.INFO


def test_status_goes_to_stderr_not_stdout(tmp_path):
    r = subprocess.run([sys.executable, "-m", "uwm", "check-data", "--data", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == "" and r.stderr.strip()
    q = subprocess.run([sys.executable, "-m", "uwm", "-q", "list"], capture_output=True, text=True, timeout=60)
    assert q.returncode == 0 and q.stderr == "" and "theorem" in q.stdout
