"""The package's layout: one folder per experiment, shared machinery apart, the audit reads data.

- `uwm/experiments/<name>/` holds one experiment: `compute.py` (runs and the data file), and,
  where it has them, `plots.py`, `prose.py` and `claims.py`; every registered experiment has a
  folder and every folder is registered.
- An experiment's plots, prose and claims import no other experiment, and no compute imports
  another experiment's folder except the documented reuse of a shared training run
  (`COMPUTE_REUSE`); the multiverse reaches the other computes through the registry only.
- The presentation layer (`uwm.plots`, `uwm.prose`, the whole `uwm.audit` package and every
  experiment's plots, prose and claims) imports neither torch nor the model, the simulator or
  the training code: it judges and draws what the data files say.
"""
from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from uwm import experiments, paths

EXPERIMENTS = paths.ROOT / "uwm" / "experiments"
PARTS = ("__init__", "compute", "plots", "prose", "claims")
HEAVY = ("torch", "uwm.model", "uwm.env", "uwm.train")
COMPUTE_REUSE = {
    ("context_probe", "collapse"): "the context probe reads the collapse dashboard's training run (one training, two uses)",
    ("lstm_tuning", "collapse"): "the vector-protocol search scores a recipe with the collapse dashboard's diagnosis",
    ("protocol_validation", "collapse"): "the filter-tying validation scores with the collapse dashboard's diagnosis",
    ("predictors", "blind_rollout"): "the predictors are trained and scored as notebook 04 trains and scores its models",
    ("predictors", "action_binding"): "the predictors are trained and scored as notebook 05 trains and scores its models",
    ("regime", "blind_rollout"): "the regime's action-free runs are the blind rollout's runs, scored as notebook 04 scores them",
    ("belief", "predictors"): "the belief test reads notebook 08's action-free runs (one training, two uses)",
}
"""Computes that legitimately reuse another experiment's compute (CONTRIBUTING.md)."""


def _folders() -> list[str]:
    return sorted(p.name for p in EXPERIMENTS.iterdir() if (p / "__init__.py").exists())


def _presentation_modules() -> list[str]:
    mods = ["uwm.audit", "uwm.plots", "uwm.prose"]
    for name in _folders():
        mods += [f"uwm.experiments.{name}.{part}" for part in ("plots", "prose", "claims")
                 if (EXPERIMENTS / name / f"{part}.py").exists()]
    return mods


def _imported_experiments(path) -> set[str]:
    """The other experiment folders a module of `uwm/experiments/<name>/` imports statically."""
    own = path.parent.name
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level == 2 and node.module:  # from ..other(.part) import ...
                out.add(node.module.split(".")[0])
            elif node.level == 2:  # from .. import other
                out |= {a.name for a in node.names}
            elif node.level == 0 and (node.module or "").startswith("uwm.experiments."):
                out.add(node.module.split(".")[2])
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[2] for a in node.names if a.name.startswith("uwm.experiments.")}
    return (out & set(_folders())) - {own}


def test_every_registered_experiment_is_one_folder():
    assert set(_folders()) == {e.module for e in experiments.REGISTRY.values()}
    for name in _folders():
        files = {p.stem for p in (EXPERIMENTS / name).glob("*.py")}
        assert {"__init__", "compute"} <= files and files <= set(PARTS), (name, files)
        compute = experiments.REGISTRY[name].load_module()
        assert callable(compute.compute) and isinstance(compute.REQUIRED, tuple)


def test_an_experiment_folder_does_not_pull_in_its_compute():
    """`__init__.py` imports nothing: importing `plots` must not import `compute` (torch)."""
    for name in _folders():
        tree = ast.parse((EXPERIMENTS / name / "__init__.py").read_text(encoding="utf-8"))
        assert not [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))], name


@pytest.mark.parametrize("name", _folders())
def test_no_experiment_imports_another(name):
    for path in sorted((EXPERIMENTS / name).glob("*.py")):
        others = _imported_experiments(path)
        if path.stem == "compute":
            others -= {o for (a, o) in COMPUTE_REUSE if a == name}
        assert not others, f"{path.relative_to(paths.ROOT)} imports the experiment(s) {sorted(others)}"


def test_the_exceptions_are_real():
    """A documented reuse that no longer exists is removed from COMPUTE_REUSE, not kept."""
    for a, b in COMPUTE_REUSE:
        assert b in _imported_experiments(EXPERIMENTS / a / "compute.py"), (a, b)


def test_the_layout_check_sees_a_cross_import(tmp_path):
    bad = tmp_path / "blind_rollout" / "plots.py"
    bad.parent.mkdir()
    bad.write_text("from ..action_binding.plots import protocols\nfrom .. import collapse\n", encoding="utf-8")
    assert _imported_experiments(bad) == {"action_binding", "collapse"}


def _import_in_fresh_interpreter(modules: list[str], run_audit: bool) -> subprocess.CompletedProcess:
    """Import `modules` in turn in a new interpreter (sys.modules only grows, so the first one that
    pulls in a heavy module is named), then optionally run the audit on the committed data."""
    code = (
        "import importlib, sys\n"
        f"heavy = {HEAVY!r}\n"
        "for m in sys.argv[1:]:\n"
        "    importlib.import_module(m)\n"
        "    bad = [h for h in heavy if h in sys.modules]\n"
        "    assert not bad, f'importing {m} imported {bad}'\n"
    )
    if run_audit:
        code += (
            "from uwm import audit\n"
            f"audit.claims({str(paths.DATA)!r})\n"
            "bad = [h for h in heavy if h in sys.modules]\n"
            "assert not bad, f'running the audit imported {bad}'\n"
        )
    return subprocess.run([sys.executable, "-c", code, *modules], capture_output=True, text=True, timeout=300,
                          cwd=paths.ROOT)


def test_presentation_imports_no_model_and_no_torch():
    modules = _presentation_modules()
    assert len(modules) >= 20
    r = _import_in_fresh_interpreter(modules, run_audit=True)
    assert r.returncode == 0, r.stderr[-2000:]


def test_the_import_check_sees_torch():
    r = _import_in_fresh_interpreter(["uwm.plots", "uwm.experiments.collapse.compute"], run_audit=False)
    assert r.returncode != 0 and "importing uwm.experiments.collapse.compute imported" in r.stderr


def test_a_claims_module_imported_first_still_gives_the_whole_registry():
    """The rules' vocabulary (`uwm.audit.rules`) is apart from the audit's evaluation, so importing one
    experiment's claims before the audit registers every claim, in the experiments' order."""
    code = ("import uwm.experiments.action_binding.claims\n"
            "from uwm import audit\n"
            "assert set(audit.ORDERED) == set(audit.REGISTRY), sorted(set(audit.REGISTRY) - set(audit.ORDERED))\n"
            "assert 'commutator' in audit.NOTEBOOK_CLAIMS['05_action_binding']\n"
            "assert list(audit.NOTEBOOK_CLAIMS)[0] == '00_theorem_check'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=paths.ROOT)
    assert r.returncode == 0, r.stderr[-2000:]


# ------------------------------------------------------------------ the import graph (uwm.build.imports)

def test_the_package_has_no_import_cycle_and_no_import_up_a_layer():
    """What each layer may import (`uwm.build.imports.LAYERS`, CONTRIBUTING.md's map): its own
    layer and the ones below; lazy imports inside functions count like the others."""
    from uwm.build import imports

    g = imports.graph()
    assert g.cycles() == []
    assert g.upward() == [], "\n".join(f"{a} -> {b}" for a, b in g.upward())


def test_every_module_stands_on_a_declared_layer():
    from uwm.build import imports

    for name in imports.modules():
        imports.layer_of(name)  # raises, naming the module, when it is on no layer


def test_no_experiment_uses_another_modules_private_names():
    """The helpers experiments share have public names (uwm.plots, uwm.prose, the audit's
    vocabulary, the engine): an underscore means 'this module only'."""
    from uwm.build import imports

    used = [p for p in imports.graph().private if p[0].startswith("uwm.experiments.")]
    assert used == [], "\n".join(f"{a}:{line} uses {b}.{n}" for a, line, b, n in used)


def test_the_training_loop_stands_alone():
    """nanoGPT's train.py is the loop: the run cache and the planner stand above the loop and
    the engine, and import them; neither imports them back."""
    from uwm.build import imports

    g = imports.graph()
    assert "uwm.runs" not in g.edges["uwm.train"] | g.edges["uwm.ensemble"]
    assert "uwm.ensemble" not in g.edges["uwm.train"]
    assert {"uwm.train", "uwm.ensemble"} <= g.edges["uwm.runs"]


def _tree(tmp_path, files: dict):
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    return tmp_path


def test_the_graph_sees_a_lazy_cycle_an_upward_import_and_a_private_name(tmp_path):
    from uwm.build import imports

    root = _tree(tmp_path, {
        "uwm/__init__.py": "",
        "uwm/train.py": "def f():\n    from . import ensemble\n",  # lazy: still an arrow
        "uwm/ensemble.py": "from . import train\nx = train._secret\n",
        "uwm/paths.py": "from .experiments import plots\n",  # ground -> experiments: up
        "uwm/experiments/__init__.py": "",
        "uwm/experiments/plots.py": "from ..train import _helper\n",
    })
    (root / "uwm/train.py").write_text("_secret = 1\ndef _helper():\n    pass\ndef f():\n    from . import ensemble\n")
    g = imports.graph(root)
    assert g.cycles() == [["uwm.ensemble", "uwm.train"]]
    assert ("uwm.paths", "uwm.experiments.plots") in g.upward()
    assert {(a, b, n) for a, _, b, n in g.private} == {("uwm.ensemble", "uwm.train", "_secret"),
                                                       ("uwm.experiments.plots", "uwm.train", "_helper")}
