"""Experiment 01 · spectral invariants (Fig. S1): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ... import schemas, style
from ...plots import (committed_paper, condition_handle, decade_axis, figure_legend, finite_values, line_handle,
    LOG_FLOOR, lookup, MISSING, paper_handle, paper_numbers, paper_point, preferred_order, reference_handle, sci)


INVARIANTS = {"spectrum_drift": "spectrum", "purity_drift": "purity", "entropy_drift": "entropy"}
MACHINE_EPS = {"complex64": float(np.finfo(np.float32).eps), "complex128": float(np.finfo(np.float64).eps)}
"""The machine epsilon of each dtype of the rollout."""
PAPER_DRIFT_ID = "invariants.max_drift"
"""The paper's largest invariant drift over 30 steps in float32 (§3, Fig. S1 caption), in
`data/paper_reported.json`."""


def _paper_drift_bound() -> float:
    return paper_numbers()[PAPER_DRIFT_ID][0]


def __getattr__(name):  # PAPER_DRIFT_BOUND: read from the committed paper numbers, never typed
    if name == "PAPER_DRIFT_BOUND":
        return _paper_drift_bound()
    raise AttributeError(name)


# ============================================================================ 01 invariants

def _dtype_rows(data, dtype):
    return [r for r in data["rows"] if r.get("dtype") == dtype]


def _steps(data, rows):
    n = max((len(lookup(r, "per_step", "spectrum_drift", default=[])) for r in rows), default=0)
    steps = data.get("steps") or list(range(n))
    return np.asarray(steps[:n], float)


def _state_panel(ax, data, rows, keys, ylabel, refs=()):
    """Per-seed lines of per-step joint / reduced quantities (+ reference lines labelled in place:
    right of the axes, the lower one below its level and the upper one above, never on a line)."""
    steps = _steps(data, rows)
    for key, model, col in keys:
        for r in rows:
            y = lookup(r, "per_step", key)
            if y:
                line = ax.plot(steps[: len(y)], y, color=col, lw=0.8, alpha=0.85)
                if model:
                    style.tag(line, model)
    for i, (value, name) in enumerate(sorted(refs)):
        lower = i == 0 and len(refs) > 1
        ax.axhline(value, **style.REFERENCE["level"])
        ax.annotate(name, (1, value), xycoords=("axes fraction", "data"), xytext=(2, -0.5 if lower else 0.5),
                    textcoords="offset points", ha="left", va="top" if lower else "bottom",
                    fontsize=style.FONT["note"], color=style.GREYS["dark"], annotation_clip=False)
    ax.set_xlabel("blind step $k$")
    ax.set_ylabel(ylabel)


def _rounding_bound(data, dtype, steps):
    """k · d · ε of the dtype at each step k: the rounding the verdict allows (n_steps · d · ε,
    d = d_total: each step multiplies d × d matrices, and the steps' errors add up)."""
    uwm = lookup(data, "config", "train", "uwm", default={}) or {}
    d = (uwm.get("d_sys") or 0) * (uwm.get("d_env") or 0)
    return None if not d or dtype not in MACHINE_EPS else np.asarray(steps, float) * d * MACHINE_EPS[dtype]


@schemas.guarded
def fig_s1_invariants(data: dict, paper: dict | None = None) -> Figure:
    """Fig. S1: per-step drift of spectrum, purity and entropy (max over seeds; complex64 |
    complex128, log axis) against the rounding bound k·d·ε the verdict uses and, in float32, the
    paper's largest drift at its last step; joint vs reduced purity and entropy, and the HS
    distance from the start state (one line per seed). `paper` defaults to the committed numbers."""
    paper = committed_paper(paper)
    dtypes = preferred_order([r.get("dtype") for r in data["rows"]], ("complex64", "complex128"))
    fig = Figure(figsize=(style.S1_WIDTH, 3.9), layout="constrained")
    gs = fig.add_gridspec(2, 6)
    top = [fig.add_subplot(gs[0, 0:3])]
    top.append(fig.add_subplot(gs[0, 3:6], sharey=top[0]))
    bottom = [fig.add_subplot(gs[1, 2 * i: 2 * i + 2]) for i in range(3)]
    invariant_ls = dict(zip(INVARIANTS, style.CONDITION_LINES))
    uwm_col = style.model_style("uwm")["color"]
    entries = [(line_handle("uwm", marker=False), "UWM-JEPA, joint state $\\rho$")]
    entries += [(condition_handle(invariant_ls[k]), f"{name} drift (max over seeds)") for k, name in INVARIANTS.items()]
    drew_paper = False
    for j, (ax, dtype) in enumerate(zip(top, dtypes)):
        rows = _dtype_rows(data, dtype)
        steps = _steps(data, rows)
        for key in INVARIANTS:
            per = np.asarray([lookup(r, "per_step", key, default=[]) for r in rows], float)
            if per.ndim != 2 or per.shape[1] == 0:
                continue
            worst = np.clip(per.max(0), LOG_FLOOR, None)  # max over seeds, per step
            style.tag(ax.plot(steps[1:], worst[1:], color=uwm_col, ls=invariant_ls[key], lw=1.0), "uwm")
        bound = _rounding_bound(data, dtype, steps)
        if bound is not None:
            ax.plot(steps[1:], bound[1:], **style.REFERENCE["bound"])
        if dtype == "complex64" and len(steps):  # the paper's rollout ran in float32
            drew_paper |= paper_point(ax, float(steps[-1]), paper.get(PAPER_DRIFT_ID), offset=0.6)
        ax.set_xlabel("blind step $k$")
        style.panel(ax, "AB"[j], dtype)
        if j == 0:
            ax.set_ylabel(r"$|\,\mathrm{invariant}(k) - \mathrm{invariant}(0)\,|$")
        else:
            ax.tick_params(labelleft=False)
    for ax in top:  # one decade axis for both dtypes (sharey)
        decade_axis(ax, "y", every=3, anchor="bottom")
    entries.append((reference_handle("bound"), r"rounding bound $k\,d\,\varepsilon$ (verdict at the last $k$)"))
    if drew_paper:
        entries.append((paper_handle(), style.PAPER_LABEL + " (largest drift, float32)"))
    ref = preferred_order(dtypes, ("complex128", "complex64"))[0] if dtypes else None
    rows = _dtype_rows(data, ref)
    uwm = lookup(data, "config", "train", "uwm", default={}) or {}
    d_sys, d_env = uwm.get("d_sys"), uwm.get("d_env")
    reduced = style.GREYS["mid"]
    keys = lambda a, b: [(a, "uwm", uwm_col), (b, None, reduced)]  # noqa: E731
    refs = [(1 / (d_sys * d_env), f"$1/{d_sys * d_env}$"), (1 / d_sys, f"$1/{d_sys}$")] if d_sys and d_env else []
    _state_panel(bottom[0], data, rows, keys("purity", "reduced_purity"), "purity", refs)
    bottom[0].set_ylim(0, None)
    refs = ([(math.log(d_sys * d_env), f"$\\log {d_sys * d_env}$"), (math.log(d_sys), f"$\\log {d_sys}$")]
            if d_sys and d_env else [])
    _state_panel(bottom[1], data, rows, keys("entropy", "reduced_entropy"), "von Neumann entropy", refs)
    _state_panel(bottom[2], data, rows, keys("hs_from_start", "reduced_hs_from_start"), "HS distance from step 0")
    for ax, letter, title in zip(bottom, "CDE", ("purity", "entropy", "distance")):
        style.panel(ax, letter, title)
    entries.append((condition_handle("-", reduced), f"reduced state $\\rho_S$ ({ref}, C–E)"))
    figure_legend(fig, entries, ncols=2)
    return fig


@schemas.guarded
def table_s1_invariants(data: dict):
    """Max drift of each invariant over seeds, states and 30 steps, per dtype."""
    header = ["dtype", "seeds", "max spectrum drift", "max purity drift", "max entropy drift",
              "max trace error", "min eigenvalue", f"spectrum drift < {_paper_drift_bound():.1e}"]
    rows = []
    for dtype in preferred_order([r.get("dtype") for r in data["rows"]], ("complex64", "complex128")):
        rs = _dtype_rows(data, dtype)
        mx = {k: max(finite_values([r.get(k) for r in rs]), default=math.nan)
              for k in ("max_spectrum_drift", "max_purity_drift", "max_entropy_drift")}
        trace = max((max(finite_values(lookup(r, "per_step", "trace_error", default=[])), default=math.nan)
                     for r in rs), default=math.nan)
        mins = finite_values([min(v) if (v := lookup(r, "per_step", "min_eigenvalue")) else None for r in rs])
        below = MISSING if math.isnan(mx["max_spectrum_drift"]) else (
            "yes" if mx["max_spectrum_drift"] < _paper_drift_bound() else "no")
        rows.append([dtype, str(len({r.get("seed") for r in rs})), sci(mx["max_spectrum_drift"]),
                     sci(mx["max_purity_drift"]), sci(mx["max_entropy_drift"]), sci(trace),
                     sci(mins.min() if mins.size else math.nan), below])
    return header, rows
