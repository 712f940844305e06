"""The bad-value guard of the presentation layer (`uwm.schemas.guarded`).

Every public function of a guarded plots or prose module whose first parameter is `data` is
decorated `@schemas.guarded`: it raises `schemas.BadValue` instead of drawing, tabulating or
writing around a NaN, a string or a key one seed lacks. A helper that guarded builders call on
data they have already checked says so with `@schemas.unguarded(reason)`, and only then goes
without the guard.
"""
from __future__ import annotations

import copy
import importlib
import inspect

import pytest

from uwm import paths, schemas
from synthetic import collapse

UNGUARDED_MODULES = {"uwm.experiments.theorem.plots", "uwm.experiments.theorem.prose",
                     "uwm.experiments.predictors.plots", "uwm.experiments.belief.plots",
                     "uwm.experiments.regime.plots"}
"""Modules whose builders have never had the guard (giving it to them changes what they accept,
not how they are written); the test holds every other module to it."""


def _modules() -> list[str]:
    out = ["uwm.plots", "uwm.prose"]
    for folder in sorted((paths.ROOT / "uwm" / "experiments").iterdir()):
        out += [f"uwm.experiments.{folder.name}.{part}" for part in ("plots", "prose")
                if (folder / f"{part}.py").exists()]
    return [m for m in out if m not in UNGUARDED_MODULES]


GUARD = schemas.guarded(lambda data: data).__code__


def _is_guarded(fn) -> bool:
    return getattr(fn, "__code__", None) is GUARD


@pytest.mark.parametrize("name", _modules())
def test_every_public_function_taking_data_is_guarded_or_says_why_not(name):
    module = importlib.import_module(name)
    bare = []
    for attr, fn in vars(module).items():
        if attr.startswith("_") or not inspect.isfunction(fn) or fn.__module__ != name:
            continue
        if next(iter(inspect.signature(fn).parameters), None) != "data":
            continue
        if not _is_guarded(fn) and not getattr(fn, "unguarded", ""):
            bare.append(attr)
    assert not bare, f"{name}: {bare} take `data` but have neither @schemas.guarded nor @schemas.unguarded(reason)"


def test_the_guard_is_the_outermost_decorator_and_keeps_what_it_wraps():
    """A paper-matched table is guarded outside `paper_vs_all`, which its caption still sees."""
    plots = importlib.import_module("uwm.experiments.collapse.plots")
    table = plots.table_s1_anticollapse
    assert _is_guarded(table) and table.paper_vs_all
    assert inspect.unwrap(table).__name__ == "table_s1_anticollapse"


def test_a_guarded_builder_refuses_a_bad_value_and_a_helper_does_not_check():
    plots = importlib.import_module("uwm.experiments.collapse.plots")
    data = collapse()
    bad = copy.deepcopy(data)
    bad["rows"][0]["probe_r2"] = float("nan")
    with pytest.raises(schemas.BadValue, match="table_collapse"):
        plots.table_collapse(bad)
    helper = importlib.import_module("uwm.plots").row_seeds
    assert helper.unguarded and helper(bad) == helper(data)
