"""Experiment 03 · context probe (Fig. 4): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

from matplotlib.figure import Figure

from ... import profiles, schemas, style
from ...plots import paper_numbers  # noqa: F401  (the notebook's shared cells)
from ...plots import (categorical_axis, committed_paper, count_cell, figure_legend, finite_values, fmt_p, group_by,
    label, lookup, MISSING, paper_handle, paper_point, paper_vs_all, parameter_count, pm_cell, points,
    preferred_order, subplots, summary_entries)


# ============================================================================ 03 context probe

CONTEXT_ORDER = ("uwm", "lstm", "ortho", "gru", "mlp")


@schemas.guarded
def welch_p(data: dict):
    """(t, p) of the UWM-vs-LSTM Welch test stored in the data (None when absent)."""
    w = lookup(data, "welch", "uwm_vs_lstm", default={}) or {}
    return w.get("t"), w.get("p")


@schemas.guarded
def fig4_context_probe(data: dict, paper: dict | None = None) -> Figure:
    """Fig. 4: held-out probe R² per model: every seed, the mean with its 95 % bootstrap interval
    and, beside it, the paper's mean ± sd (id context_probe.MODEL; `paper` defaults to the
    committed `paper_numbers()`, {} draws none); Welch p of UWM vs LSTM (from the data) over a
    bracket."""
    paper = committed_paper(paper)
    drew_paper = False
    groups = group_by(data["rows"], "model")
    models = preferred_order(groups, CONTEXT_ORDER)
    fig, (ax,) = subplots(style.COLUMN_WIDTH, 2.45)
    for i, m in enumerate(models):
        points(ax, i - 0.08, [r.get("probe_r2") for r in groups[m]], m, width=0.45)
        drew_paper |= paper_point(ax, i, paper.get(f"context_probe.{m}"), offset=0.28)
    ax.axhline(0, **style.REFERENCE["zero"])
    categorical_axis(ax, [label(m) for m in models])
    ax.set_xlim(-0.6, len(models) - 0.4)
    ax.set_ylabel("held-out probe $R^2$ on $v_{t+1}$")
    _, p = welch_p(data)
    if "uwm" in models and "lstm" in models:
        i, j = models.index("uwm"), models.index("lstm")
        tops = [0.0]
        for m in ("uwm", "lstm"):
            tops += [finite_values([r.get("probe_r2") for r in groups[m]]).max()]
            ref = paper.get(f"context_probe.{m}")
            if ref:
                tops.append(ref[0] + (ref[1] or 0.0))
        lo, hi = ax.get_ylim()
        y = max(tops) + 0.05 * (hi - lo)
        ax.plot([i, i, j, j], [y - 0.02 * (hi - lo), y, y, y - 0.02 * (hi - lo)], color=style.GREYS["ink"], lw=0.6)
        ax.text((i + j) / 2, y + 0.01 * (hi - lo), f"Welch p = {fmt_p(p)}", ha="center", va="bottom",
                fontsize=style.FONT["tick"])
        ax.set_ylim(lo, max(hi, y + 0.14 * (hi - lo)))
    entries = summary_entries("mean") + ([(paper_handle(), style.PAPER_LABEL)] if drew_paper else [])
    figure_legend(fig, entries, ncols=2)
    return fig


@schemas.guarded
@paper_vs_all(profiles.PAPER_SEEDS_5)
def table_context_probe(data: dict):
    """Per model: probe R² mean ± std, seeds, parameter counts (total and per component)."""
    groups = group_by(data["rows"], "model")
    models = preferred_order(groups, CONTEXT_ORDER)
    parts = preferred_order([k for r in data["rows"] if isinstance(r.get("parameters"), dict)
                    for k in r["parameters"] if k != "total"], ())
    header = ["model", "probe R²", "seeds", "parameters"] + [f"{p} params" for p in parts]
    rows = []
    for m in models:
        rs = groups[m]
        rows.append([label(m), pm_cell([r.get("probe_r2") for r in rs]), str(len(rs)),
                     count_cell([parameter_count(r.get("parameters")) for r in rs])]
                    + [count_cell([lookup(r, "parameters", p) for r in rs]) for p in parts])
    return header, rows


@schemas.guarded
def table_context_diagnostics(data: dict):
    """Why a context probe is low, per model: the trained and the untrained encoder's probe R² on
    v of the next step, probes of the current x and v, then the encoder-free token baselines."""
    groups = group_by(data["rows"], "model")
    header = ["encoder", "v next: trained", "v next: untrained", "x now", "v now"]
    rows = [[label(m)] + [pm_cell([r.get(k) for r in groups[m]]) for k in
                          ("probe_r2", "untrained_probe_r2", "probe_r2_x_now", "probe_r2_v_now")]
            for m in preferred_order(groups, CONTEXT_ORDER)]
    names = {"last_1_tokens": "last observed token (one-hot)", "last_2_tokens": "last two observed tokens (one-hot)"}
    for key, value in (data.get("token_baselines") or {}).items():
        rows.append([f"no encoder: {names.get(key, key)}", pm_cell([value]), MISSING, MISSING, MISSING])
    return header, rows
