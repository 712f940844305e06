"""Experiment 01 · spectral invariants (Fig. S1): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ... import schemas, style
from ...plots import _finite, _get, _LOG_FLOOR, _order, _panel, _sci, MISSING


PAPER_DRIFT_BOUND = 2.4e-7
"""The paper's largest invariant drift over 30 steps in float32 (Fig. S1 caption)."""
INVARIANTS = {"spectrum_drift": "spectrum", "purity_drift": "purity", "entropy_drift": "entropy"}
_INVARIANT_COLORS = ("#000000", "#E69F00", "#56B4E9")
_EPS = {"complex64": float(np.finfo(np.float32).eps), "complex128": float(np.finfo(np.float64).eps)}


# ============================================================================ 01 invariants

def _dtype_rows(data, dtype):
    return [r for r in data["rows"] if r.get("dtype") == dtype]


def _steps(data, rows):
    n = max((len(_get(r, "per_step", "spectrum_drift", default=[])) for r in rows), default=0)
    steps = data.get("steps") or list(range(n))
    return np.asarray(steps[:n], float)


def _state_panel(ax, data, rows, keys, ylabel, refs=()):
    """Per-seed lines of per-step joint / reduced quantities (+ dotted reference lines)."""
    steps = _steps(data, rows)
    for key, name, col, ls in keys:
        for i, r in enumerate(rows):
            y = _get(r, "per_step", key)
            if y:
                ax.plot(steps[: len(y)], y, color=col, ls=ls, lw=0.9, alpha=0.85,
                        label=name if i == 0 else None)
    for value, name in refs:  # labelled in place: several reference lines share a style
        ax.axhline(value, color=style.COLORS["baseline"], ls=":", lw=0.8)
        ax.annotate(name, (1, value), xycoords=("axes fraction", "data"), xytext=(-2, 1.5),
                    textcoords="offset points", ha="right", va="bottom", fontsize=5,
                    color="#555555")
    ax.set_xlabel("blind step")
    ax.set_ylabel(ylabel)


def fig_s1_invariants(data: dict) -> Figure:
    """Fig. S1: per-step drift of spectrum, purity and entropy (complex64 | complex128, log
    axis, the paper's 2.4e-7 line and each dtype's machine ε), joint vs reduced purity and
    entropy, and the HS distance from the start state."""
    dtypes = _order([r.get("dtype") for r in data["rows"]], ("complex64", "complex128"))
    fig = Figure(figsize=(5.4, 3.8), layout="constrained")
    gs = fig.add_gridspec(2, 6)
    top = [fig.add_subplot(gs[0, 0:3])]
    top.append(fig.add_subplot(gs[0, 3:6], sharey=top[0]))
    bottom = [fig.add_subplot(gs[1, 2 * i: 2 * i + 2]) for i in range(3)]
    for j, (ax, dtype) in enumerate(zip(top, dtypes)):
        rows = _dtype_rows(data, dtype)
        steps = _steps(data, rows)
        for (key, name), col in zip(INVARIANTS.items(), _INVARIANT_COLORS):
            per = np.asarray([_get(r, "per_step", key, default=[]) for r in rows], float)
            if per.ndim != 2 or per.shape[1] == 0:
                continue
            worst = np.clip(per.max(0), _LOG_FLOOR, None)  # max over seeds, per step
            ax.plot(steps[1:], worst[1:], color=col, lw=1.0, label=f"{name} (max over seeds)")
        ax.axhline(PAPER_DRIFT_BOUND, color=style.COLORS["lstm"], ls="--", lw=0.8,
                   label="paper's bound 2.4e-7")
        if dtype in _EPS:
            ax.axhline(_EPS[dtype], color=style.COLORS["baseline"], ls=":", lw=0.8, label="machine ε")
        ax.set_yscale("log")
        ax.set_xlabel("blind step")
        _panel(ax, "AB"[j], dtype)
        if j == 0:
            ax.set_ylabel("|invariant(k) − invariant(0)|")
        else:
            ax.tick_params(labelleft=False)
    top[0].legend(loc="lower right", ncols=1, handlelength=1.8)
    ref = _order(dtypes, ("complex128", "complex64"))[0] if dtypes else None
    rows = _dtype_rows(data, ref)
    uwm = _get(data, "config", "train", "uwm", default={}) or {}
    d_sys, d_env = uwm.get("d_sys"), uwm.get("d_env")
    joint, red = style.COLORS["uwm"], style.COLORS["lstm_residual"]
    refs = [(1 / (d_sys * d_env), f"1/{d_sys * d_env}"), (1 / d_sys, f"1/{d_sys}")] if d_sys and d_env else []
    _state_panel(bottom[0], data, rows, [("purity", "joint ρ", joint, "-"),
                                         ("reduced_purity", "reduced ρ_S", red, "--")], "purity", refs)
    refs = [(math.log(d_sys * d_env), f"log {d_sys * d_env}"), (math.log(d_sys), f"log {d_sys}")] if d_sys and d_env else []
    _state_panel(bottom[1], data, rows, [("entropy", "joint ρ", joint, "-"),
                                         ("reduced_entropy", "reduced ρ_S", red, "--")],
                 "von Neumann entropy", refs)
    _state_panel(bottom[2], data, rows, [("hs_from_start", "joint ρ", joint, "-"),
                                         ("reduced_hs_from_start", "reduced ρ_S", red, "--")],
                 "HS distance from step 0")
    for ax, letter, title in zip(bottom, "CDE", ("purity", "entropy", "distance")):
        _panel(ax, letter, title)
        ax.set_title(ref, loc="right", fontsize=5.5, color="#555555")
    bottom[2].legend(loc="lower right", fontsize=5)  # one legend for C–E (same line styles)
    return fig


def table_s1_invariants(data: dict):
    """Max drift of each invariant over seeds, states and 30 steps, per dtype."""
    header = ["dtype", "seeds", "max spectrum drift", "max purity drift", "max entropy drift",
              "max trace error", "min eigenvalue", f"spectrum drift < {PAPER_DRIFT_BOUND:.1e}"]
    rows = []
    for dtype in _order([r.get("dtype") for r in data["rows"]], ("complex64", "complex128")):
        rs = _dtype_rows(data, dtype)
        mx = {k: max(_finite([r.get(k) for r in rs]), default=math.nan)
              for k in ("max_spectrum_drift", "max_purity_drift", "max_entropy_drift")}
        trace = max((max(_finite(_get(r, "per_step", "trace_error", default=[])), default=math.nan)
                     for r in rs), default=math.nan)
        mins = _finite([min(v) if (v := _get(r, "per_step", "min_eigenvalue")) else None for r in rs])
        below = MISSING if math.isnan(mx["max_spectrum_drift"]) else (
            "yes" if mx["max_spectrum_drift"] < PAPER_DRIFT_BOUND else "no")
        rows.append([dtype, str(len({r.get("seed") for r in rs})), _sci(mx["max_spectrum_drift"]),
                     _sci(mx["max_purity_drift"]), _sci(mx["max_entropy_drift"]), _sci(trace),
                     _sci(mins.min() if mins.size else math.nan), below])
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
