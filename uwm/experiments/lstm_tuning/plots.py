"""Experiment 02 · the vector-protocol search (lstm_tuning): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import numbers, schemas
from ...plots import _figure, _panel, _sci, color


# ============================================================================ 02 LSTM tuning (Optuna)

def _trial_label(t: dict) -> str:
    r = t["recipe"]
    reg = {"ema_only": "none", "ema_vicreg": "VICReg", "ema_barlow": "Barlow"}.get(r["regulariser"], r["regulariser"])
    if r["regulariser"] != "ema_only":
        reg += f" on {r['reg_on']} ×{numbers.fmt(r['reg_weight'], 2)}"
    return reg


def fig_lstm_tuning(data: dict) -> Figure:
    """The vector-protocol search: A, every trial's objective in trial order with the running
    best (trial 0 is the authors' recipe); B, the fANOVA importance of each searched parameter."""
    fig, (a, b) = _figure(6.6, 2.4, 1, 2, width_ratios=[1.5, 1])
    trials = sorted(data["trials"], key=lambda t: t["number"])
    n = [t["number"] for t in trials]
    v = np.array([t["value"] for t in trials], float)
    a.scatter(n, v, s=10, color=color("lstm"), zorder=3, label="trial")
    a.step(n, np.maximum.accumulate(v), where="post", color="black", lw=0.8, label="best so far")
    a.scatter([n[0]], [v[0]], s=30, facecolors="none", edgecolors="#B2182B", lw=0.9, zorder=4,
              label="authors' recipe (trial 0)")
    best = data["chosen"]["trial"]
    a.annotate(f"chosen: trial {best}", (best, data["chosen"]["objective"]), xytext=(4, -10),
               textcoords="offset points", fontsize=6)
    a.set_xlabel("trial")
    a.set_ylabel("objective: probe R² (collapsed = 0)")
    a.set_ylim(min(-0.05, float(v.min()) - 0.05), 1.02)
    a.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=5.5)
    _panel(a, "A", f"optimisation history, validation seeds {', '.join(map(str, data['validation_seeds']))}")
    imp = data.get("importances") or {}
    if "unavailable" in imp or not imp:
        b.text(0.5, 0.5, "importances unavailable\n(too few trials)", ha="center", va="center",
               transform=b.transAxes, fontsize=6)
        b.set_axis_off()
    else:
        names = sorted(imp, key=imp.get)
        b.barh(range(len(names)), [imp[k] for k in names], color=color("lstm"), alpha=0.6)
        b.set_yticks(range(len(names)))
        b.set_yticklabels(names, fontsize=5.5)
        b.set_xlabel("fANOVA importance")
    _panel(b, "B", "what the objective depends on")
    return fig


def table_lstm_tuning(data: dict):
    """Every trial of the search: its recipe, objective and collapsed validation seeds."""
    header = ["trial", "lr", "warm-up", "τ", "τ schedule", "loss", "anti-collapse", "LayerNorm",
              "act.", "weight decay", "clip", "objective", "collapsed seeds"]
    rows = []
    for t in sorted(data["trials"], key=lambda t: -t["value"]):
        r = t["recipe"]
        chosen = " (chosen)" if t["number"] == data["chosen"]["trial"] else ""
        authors = " (authors')" if t["number"] == 0 else ""
        rows.append([f"{t['number']}{chosen}{authors}", _sci(r["lr"], 2), str(r["warmup"]), str(r["tau"]),
                     r["tau_schedule"], "L2-normalised" if r["loss_norm"] == "l2" else "raw", _trial_label(t),
                     "yes" if r["head_norm"] == "layernorm" else "no", r["head_act"].upper(),
                     _sci(r["weight_decay"], 0) if r["weight_decay"] else "0",
                     str(r["grad_clip"]) if r["grad_clip"] else "none", numbers.fmt(t["value"]),
                     f"{sum(bool(q['collapsed']) for q in t['per_seed'])} of {len(t['per_seed'])}"])
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
