"""Experiment 02 · collapse dashboard and anti-collapse sweep (Fig. S2, Table S1): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import re

from matplotlib.figure import Figure

from ... import numbers, schemas, style
from ...plots import (band_handle, count_cell, figure_legend, finite_values, group_by, label, lookup, MISSING,
    model_entries, paper_vs_all, parameter_count, pm_cell, preferred_order, seed_handle, subplots)


# ============================================================================ 02 collapse

@schemas.guarded
def collapse_thresholds(data: dict) -> tuple[float, float]:
    """(R² threshold, rank threshold) parsed from data["rule"] (0.05, 2 if absent)."""
    rule = str(data.get("rule", ""))
    r2 = re.search(r"R²\s*<\s*([\d.]+)", rule)
    rank = re.search(r"rank\s*<\s*([\d.]+)", rule)
    return float(r2.group(1)) if r2 else 0.05, float(rank.group(1)) if rank else 2.0


def is_collapsed(row, r2_min, rank_min) -> bool:
    """Whether a run collapsed: as recorded, else by the rule (R² below r2_min or rank below rank_min)."""
    if "collapsed" in row:
        return bool(row["collapsed"])
    return numbers.number(row.get("probe_r2")) < r2_min or numbers.number(row.get("effective_rank")) < rank_min


@schemas.guarded
def fig_s2_collapse(data: dict) -> Figure:
    """Fig. S2: covariance effective rank vs held-out probe R², one small point per seed, a
    large marker per model mean, the failure region (R² < 0.05 or rank < 2) shaded; both axes
    linear (the ranks span 0 to a few, a rank-0 run sits at 0)."""
    r2_min, rank_min = collapse_thresholds(data)
    rows = data["rows"]
    fig, (ax,) = subplots(style.TEXT_WIDTH, 2.7)
    ranks = finite_values([r.get("effective_rank") for r in rows])
    r2s = finite_values([r.get("probe_r2") for r in rows])
    x_hi = max(1.5 * rank_min, ranks.max() * 1.08) if ranks.size else 2 * rank_min
    y_lo = min(-0.05, r2s.min() - 0.05) if r2s.size else -0.05
    y_hi = max(1.02, r2s.max() + 0.04) if r2s.size else 1.02
    # the failure region {R² < r2_min} ∪ {rank < rank_min}: one L-shaped patch
    ax.fill([0, x_hi, x_hi, rank_min, rank_min, 0], [y_lo, y_lo, r2_min, r2_min, y_hi, y_hi], **style.BAND)
    groups = group_by(rows, "model")
    models = preferred_order(groups)
    entries = []
    for m in models:
        rs = groups[m]
        x = finite_values([r.get("effective_rank") for r in rs])
        y = finite_values([r.get("probe_r2") for r in rs])
        k = sum(is_collapsed(r, r2_min, rank_min) for r in rs)
        st = style.model_style(m)
        style.tag(ax.scatter(x, y, s=12, marker=st["marker"], color=st["color"], alpha=0.55, linewidths=0,
                             zorder=2), m)
        style.tag(ax.plot([x.mean()], [y.mean()], ls="none", marker=st["marker"], ms=8, color=st["color"],
                          mfc=st["face"], mec=style.GREYS["ink"], mew=0.7, zorder=3), m)
        entries.append((m, f"{label(m)} ({k}/{len(rs)} collapsed)"))
    ax.set_xlim(0, x_hi)
    ax.set_ylim(y_lo, y_hi)
    ax.set_xlabel("covariance effective rank (held-out latents)")
    ax.set_ylabel("held-out probe $R^2$ on $v_t$")
    legend = model_entries(models, dict(entries))
    legend += [(band_handle(), f"failure: $R^2 < {r2_min:g}$ or rank $< {rank_min:g}$"),
               (seed_handle(), style.SEED_LABEL), (model_handle_mean(), "model mean")]
    figure_legend(fig, legend, ncols=4)
    return fig


def model_handle_mean():
    """The large marker of a model mean (grey in the legend: its colour is the model's)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="o", ms=6, color=style.GREYS["mid"], mec=style.GREYS["ink"], mew=0.7)


@schemas.guarded
def table_collapse(data: dict):
    """Per model: probe R², effective rank, pairwise distance, collapsed seeds, parameters."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["model", "probe R²", "effective rank", "pairwise distance", "latent dim",
              "collapsed seeds", "parameters"]
    groups = group_by(data["rows"], "model")
    rows = []
    for m in preferred_order(groups):
        rs = groups[m]
        k = sum(is_collapsed(r, r2_min, rank_min) for r in rs)
        rows.append([label(m), pm_cell([r.get("probe_r2") for r in rs]),
                     pm_cell([r.get("effective_rank") for r in rs], 2),
                     pm_cell([r.get("pairwise_distance") for r in rs]),
                     count_cell([r.get("latent_dim") for r in rs]), f"{k}/{len(rs)}",
                     count_cell([parameter_count(r.get("parameters")) for r in rs])])
    return header, rows


@schemas.guarded
@paper_vs_all()
def table_s1_anticollapse(data: dict):
    """Per regulariser of the UWM sweep: probe R² mean ± std, min over seeds, collapsed seeds."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["regulariser", "probe R²", "min probe R²", "effective rank", "collapsed seeds"]
    sweep = data.get("sweep") or []
    groups = group_by(sweep, "regulariser")
    order = preferred_order(groups, tuple(lookup(data, "config", "regularisers", default=()) or ()))
    rows = []
    for g in order:
        rs = groups[g]
        r2 = finite_values([r.get("probe_r2") for r in rs])
        k = sum(is_collapsed(r, r2_min, rank_min) for r in rs)
        rows.append([str(g), pm_cell(r2), f"{r2.min():.3f}" if r2.size else MISSING,
                     pm_cell([r.get("effective_rank") for r in rs], 2), f"{k}/{len(rs)}"])
    return header, rows


@schemas.guarded
def table_lstm_protocols(data: dict):
    """The LSTM-JEPA collapse investigation: each protocol tried (first seed), beside the
    default run of the same seed; the default's settings are the ones that differ from
    `TrainConfig`'s, and a protocol the default recipe already includes is marked as such."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["protocol", "overrides", "seed", "probe R²", "effective rank", "final loss", "collapsed"]
    seed0 = (data.get("seeds") or [None])[0]
    base = [r for r in data["rows"] if r.get("model") == "lstm" and r.get("seed") == seed0]
    default = dict(lookup(data, "config", "lstm_default", default=None) or {})
    name = default.pop("vector_protocol", None)
    label = f"default ({name} protocol)" if name else "default"
    settings = ", ".join(f"{k}={numbers.fmt(v) if isinstance(v, float) else v}" for k, v in default.items())

    def row(r, protocol, over):
        return [protocol, over or "—", str(r["seed"]), numbers.fmt(r["probe_r2"]),
                numbers.fmt(r["effective_rank"]), numbers.fmt(r["final_loss"]),
                "yes" if is_collapsed(r, r2_min, rank_min) else "no"]

    rows = [row(r, label, settings) for r in base]
    for r in data.get("lstm_protocols") or []:
        over = ", ".join(f"{k}={v}" for k, v in (r.get("overrides") or {}).items())
        rows.append(row(r, r["protocol"] + (" (= default: the recipe has it)" if r.get("same_as_default") else ""),
                        "default + " + over))
    return header, rows
