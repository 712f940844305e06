"""Experiment 02 · the vector-protocol search (lstm_tuning): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import numbers, schemas, style
from ...plots import figure_legend, label, model_handle, sci, subplots


# ============================================================================ 02 LSTM tuning (Optuna)

def trial_label(t: dict) -> str:
    """A trial's anti-collapse setting in words: "none", or the regulariser, what it acts on and its weight."""
    r = t["recipe"]
    reg = {"ema_only": "none", "ema_vicreg": "VICReg", "ema_barlow": "Barlow"}.get(r["regulariser"], r["regulariser"])
    if r["regulariser"] != "ema_only":
        reg += f" on {r['reg_on']} ×{numbers.fmt(r['reg_weight'], 2)}"
    return reg


PARAMETER_NAMES = {"regulariser": "anti-collapse regulariser", "reg_on": "regularised output",
                   "reg_weight": "regulariser weight", "lr": "learning rate", "warmup": "warm-up steps",
                   "tau": r"EMA rate $\tau$", "tau_schedule": r"$\tau$ schedule", "loss_norm": "loss normalisation",
                   "head_norm": "head LayerNorm", "head_act": "head activation", "weight_decay": "weight decay",
                   "grad_clip": "gradient clipping"}
"""The searched parameters by their names in prose, not in code (an unknown one: its key, spaced)."""


def parameter_name(key) -> str:
    return PARAMETER_NAMES.get(key, str(key).replace("_", " "))


@schemas.guarded
def fig_lstm_tuning(data: dict) -> Figure:
    """The vector-protocol search: A, every trial's objective in trial order with the running
    best (trial 0 is the authors' recipe); B, the fANOVA importance of each searched parameter."""
    fig, (a, b) = subplots(style.TEXT_WIDTH, 2.6, 1, 2, width_ratios=[1.35, 1])
    trials = sorted(data["trials"], key=lambda t: t["number"])
    n = [t["number"] for t in trials]
    v = np.array([t["value"] for t in trials], float)
    st = style.model_style("lstm")
    style.tag(a.plot(n, v, ls="none", marker=st["marker"], ms=3.5, color=st["color"], zorder=3), "lstm")
    a.step(n, np.maximum.accumulate(v), where="post", color=style.GREYS["ink"], lw=0.8)
    a.plot([n[0]], [v[0]], ls="none", marker="o", ms=8, mfc="none", mec=style.GREYS["ink"], mew=0.9, zorder=4)
    best = data["chosen"]["trial"]
    a.annotate(f"chosen: trial {best}", (best, data["chosen"]["objective"]), xytext=(4, -10),
               textcoords="offset points", fontsize=style.FONT["tick"])
    a.set_xlabel("trial")
    a.set_ylabel("objective: probe $R^2$ (collapsed = 0)")
    a.set_ylim(min(-0.05, float(v.min()) - 0.05), 1.02)
    style.panel(a, "A", f"search history, validation seeds {', '.join(map(str, data['validation_seeds']))}")
    imp = data.get("importances") or {}
    if "unavailable" in imp or not imp:
        b.text(0.5, 0.5, "importances unavailable\n(too few trials)", ha="center", va="center",
               transform=b.transAxes, fontsize=style.FONT["tick"])
        b.set_axis_off()
    else:
        names = sorted(imp, key=imp.get)
        b.barh(range(len(names)), [imp[k] for k in names], color=style.GREYS["light"], height=0.7)
        b.set_yticks(range(len(names)))
        b.set_yticklabels([parameter_name(k) for k in names], fontsize=style.FONT["tick"])
        b.set_xlabel("fANOVA importance")
    style.panel(b, "B", "what the objective depends on")
    handles = [(model_handle("lstm"), f"{label('lstm')}: one trial of the search"),
               (line_handle_grey(), "best so far"), (ring_handle(), "authors' recipe (trial 0)")]
    figure_legend(fig, handles, ncols=3)
    return fig


def line_handle_grey():
    from matplotlib.lines import Line2D

    return Line2D([], [], color=style.GREYS["ink"], lw=0.8, drawstyle="steps-post")


def ring_handle():
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="o", ms=7, mfc="none", mec=style.GREYS["ink"], mew=0.9)


@schemas.guarded
def table_lstm_tuning(data: dict):
    """Every trial of the search: its recipe, objective and collapsed validation seeds."""
    header = ["trial", "lr", "warm-up", "τ", "τ schedule", "loss", "anti-collapse", "LayerNorm",
              "act.", "weight decay", "clip", "objective", "collapsed seeds"]
    rows = []
    for t in sorted(data["trials"], key=lambda t: -t["value"]):
        r = t["recipe"]
        chosen = " (chosen)" if t["number"] == data["chosen"]["trial"] else ""
        authors = " (authors')" if t["number"] == 0 else ""
        rows.append([f"{t['number']}{chosen}{authors}", sci(r["lr"], 2), str(r["warmup"]), str(r["tau"]),
                     r["tau_schedule"], "L2-normalised" if r["loss_norm"] == "l2" else "raw", trial_label(t),
                     "yes" if r["head_norm"] == "layernorm" else "no", r["head_act"].upper(),
                     sci(r["weight_decay"], 0) if r["weight_decay"] else "0",
                     str(r["grad_clip"]) if r["grad_clip"] else "none", numbers.fmt(t["value"]),
                     f"{sum(bool(q['collapsed']) for q in t['per_seed'])} of {len(t['per_seed'])}"])
    return header, rows
