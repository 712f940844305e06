"""No figure, table, report or audit function drops a value it cannot use.

Each function is fed the committed data with the first row of every per-seed list poisoned
(NaN, infinity, a numeric string, or the value deleted). It must raise, or (when it never reads
those values) return exactly what it returns on the clean data. Before, `plots._finite` and
the audit's `isinstance(..., (int, float))` filters dropped such values and averaged the rest.
"""
from __future__ import annotations

import copy
import functools
import importlib
import io
import json
import math
import pickle
import re

import pytest

from uwm import audit, paths, schemas, style
from uwm.experiments.action_binding import claims as action_binding_claims
from uwm.experiments.action_binding import plots as action_binding_plots

EXPERIMENTS = ("invariants", "collapse", "context_probe", "blind_rollout", "action_binding", "ablations",
               "testbeds")
NOTEBOOK = {"invariants": "01", "collapse": "02", "context_probe": "03", "blind_rollout": "04",
            "action_binding": "05", "ablations": "06", "testbeds": "12"}


def _raw(name):
    return json.loads((paths.DATA / f"{name}.json").read_text(encoding="utf-8"))


def _identity(name) -> set:
    return {k for _, by, _, unique in schemas.GROUPS.get(name, ()) for k in (*by, *unique)}


def _poison_leaves(x, how):
    if isinstance(x, dict):
        for k in list(x):
            v = x[k]
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if how == "missing":
                    del x[k]
                else:
                    x[k] = {"nan": math.nan, "inf": math.inf, "string": str(v)}[how]
            else:
                _poison_leaves(v, how)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            if isinstance(v, (int, float)) and not isinstance(v, bool) and how != "missing":
                x[i] = {"nan": math.nan, "inf": math.inf, "string": str(v)}[how]
            else:
                _poison_leaves(v, how)


def poison(name, data, how):
    """The first row of every per-seed list with each number (but the row's identity) broken."""
    data = pickle.loads(pickle.dumps(data))  # a deep copy of JSON data, at C speed (deepcopy: most of this file's time)
    keep = _identity(name) | {"seed"}
    for key, rows in data.items():
        if isinstance(rows, list) and rows and isinstance(rows[0], dict) and "seed" in rows[0]:
            row = rows[0]
            saved = {k: row[k] for k in keep if k in row}
            _poison_leaves(row, how)
            row.update(saved)
    return data


def _calls(name):
    nb = next(paths.NOTEBOOKS.glob(f"{NOTEBOOK[name]}_*.ipynb"))
    text = "".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code")
    return sorted(set(re.findall(r"\b(plots|prose)\.([a-z0-9_]+)\(data[,)]", text)))


OTHER_DATA = {"tuning": "lstm_tuning", "spring": ("context_probe", "blind_rollout", "action_binding")}
"""A notebook function's further data arguments, by parameter name: the notebooks pass the
data file of this experiment, or a dict of several (clean; only `data` is poisoned); `claims`
is the audit's verdicts on the clean files."""


@functools.lru_cache(maxsize=None)
def _committed_claims() -> tuple:
    from uwm.experiments.testbeds import prose as testbeds_prose

    return tuple(audit.claims(paths.DATA, ids=testbeds_prose.TRANSFER_CLAIMS))


def _other(p):
    if p == "claims":  # computed once per process; each use gets its own copy
        return copy.deepcopy(list(_committed_claims()))
    name = OTHER_DATA[p]
    return {n: _raw(n) for n in name} if isinstance(name, tuple) else _raw(name)


def _with_others(fn):
    import functools
    import inspect

    extra = [p for p in list(inspect.signature(fn).parameters)[1:]
             if inspect.signature(fn).parameters[p].default is inspect.Parameter.empty]
    return functools.partial(fn, **{p: _other(p) for p in extra})


CASES = [pytest.param(n, m, f, id=f"{n}-{m}.{f}") for n in EXPERIMENTS for m, f in _calls(n)]
HOW = ("nan", "inf", "string", "missing")


def _output(fn, data):
    out = fn(data)
    if hasattr(out, "savefig"):
        buf = io.BytesIO()
        out.savefig(buf, format="png", dpi=20)
        return buf.getvalue()
    return out


@pytest.fixture(scope="module", autouse=True)
def _style():
    style.apply()


def test_every_notebook_function_is_covered():
    assert len(CASES) >= 40  # notebooks 01-06 call this many figure/table/report functions on data


@pytest.mark.parametrize("name, module, fn", CASES)
def test_poisoned_values_raise_or_are_unused(name, module, fn):
    f = _with_others(getattr(importlib.import_module(f"uwm.experiments.{name}.{module}"), fn))
    clean = _raw(name)
    expected = _output(f, clean)
    for how in HOW:
        try:
            got = _output(f, poison(name, clean, how))
        except (TypeError, ValueError, KeyError, IndexError, ArithmeticError):
            continue
        assert got == expected, f"{module}.{fn} silently used {how} values"


def test_figure_functions_do_raise():
    """Not only "unused": every fig_* function reads per-seed numbers and must refuse NaN."""
    figs = [(n, f) for n in EXPERIMENTS for m, f in _calls(n) if f.startswith("fig")]
    assert len(figs) >= 6
    for name, fn in figs:
        with pytest.raises((TypeError, ValueError)):
            _with_others(getattr(importlib.import_module(f"uwm.experiments.{name}.plots"), fn))(
                poison(name, _raw(name), "nan"))


@pytest.mark.parametrize("how", HOW)
def test_audit_rules_raise_or_are_unchanged(how):
    P = audit.Paper(_raw("paper_reported"))
    raised = 0
    for c in audit.REGISTRY.values():
        if c.rule is None or not c.evidence:
            continue
        clean = {n: _raw(n) for n in c.evidence}
        try:
            expected = c.rule(audit.Data(clean), P)
        except audit.Missing:
            continue
        try:  # Data() refuses bad values itself; the rules below it refuse them too
            got = c.rule(audit.Data({n: poison(n, d, how) for n, d in clean.items()}), P)
        except (TypeError, ValueError, KeyError, IndexError, ArithmeticError, audit.Missing):
            raised += 1
            continue
        assert (got.verdict, got.ours, got.seeds) == (expected.verdict, expected.ours, expected.seeds), \
            f"rule {c.id} silently used {how} values"
    assert raised >= 10


def test_issue_cases_raise_in_figures_and_audit():
    """The cases of the issue, on the functions that averaged around them."""
    ab = _raw("action_binding")
    deleted = copy.deepcopy(ab)
    del deleted["rows"][0]["h1_h0_ratio"]
    as_string = copy.deepcopy(ab)
    as_string["rows"][0]["h1_h0_ratio"] = str(ab["rows"][0]["h1_h0_ratio"])
    infinite = copy.deepcopy(ab)
    infinite["battery"][0]["hs_distance"]["correct"] = math.inf
    subtree = copy.deepcopy(ab)
    subtree["indicator"][0]["conditions"] = "oops"
    for bad in (deleted, as_string):
        with pytest.raises((TypeError, ValueError)):
            action_binding_plots.fig2_action_binding(bad)
        with pytest.raises((TypeError, ValueError)):
            action_binding_claims._ratios(audit.Data({"action_binding": bad}))
    with pytest.raises(ValueError):
        action_binding_plots.table1_action_controls(infinite)
    with pytest.raises((TypeError, ValueError)):
        action_binding_plots.table2_indicator(subtree)
