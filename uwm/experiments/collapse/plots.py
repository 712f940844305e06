"""Experiment 02 · collapse dashboard and anti-collapse sweep (Fig. S2, Table S1): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import re

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ... import numbers, schemas, style
from ...plots import (_count_cell, _figure, _finite, _get, _groups, _log_axis, _num, _order,
    _params, _pm, color, label, MISSING, paper_vs_all)


# ============================================================================ 02 collapse

def collapse_thresholds(data: dict) -> tuple[float, float]:
    """(R² threshold, rank threshold) parsed from data["rule"] (0.05, 2 if absent)."""
    rule = str(data.get("rule", ""))
    r2 = re.search(r"R²\s*<\s*([\d.]+)", rule)
    rank = re.search(r"rank\s*<\s*([\d.]+)", rule)
    return float(r2.group(1)) if r2 else 0.05, float(rank.group(1)) if rank else 2.0


def _collapsed(row, r2_min, rank_min) -> bool:
    if "collapsed" in row:
        return bool(row["collapsed"])
    return _num(row.get("probe_r2")) < r2_min or _num(row.get("effective_rank")) < rank_min


def fig_s2_collapse(data: dict) -> Figure:
    """Fig. S2: covariance effective rank vs held-out probe R², one small point per seed,
    a large marker per model mean, the failure region (R² < 0.05 or rank < 2) shaded."""
    r2_min, rank_min = collapse_thresholds(data)
    rows = data["rows"]
    fig, (ax,) = _figure(style.COLUMN_WIDTH, 2.6)
    ranks = _finite([r.get("effective_rank") for r in rows])
    r2s = _finite([r.get("probe_r2") for r in rows])
    # A fully collapsed run has effective rank 0, which a log axis cannot show: the axis starts
    # below the smallest positive rank and such runs sit on its left edge (and say so).
    pos = ranks[ranks > 0]
    x_lo = min(1.0, pos.min() * 0.8) if pos.size else 1.0
    n_zero = int((ranks <= 0).sum())
    x_hi = max(2 * rank_min, ranks.max() * 1.4) if ranks.size else 100.0
    y_lo = min(-0.05, r2s.min() - 0.05) if r2s.size else -0.05
    y_hi = max(1.02, r2s.max() + 0.05) if r2s.size else 1.02
    # Log scale and limits before anything is drawn: a linear autoscale first would put the
    # left limit at or below 0, which matplotlib then warns about when switching to log.
    _log_axis(ax, "x", x_lo, x_hi)
    shade = dict(color=style.COLORS["baseline"], alpha=0.2, lw=0)
    # the failure region {R² < r2_min} ∪ {rank < rank_min}: one L-shaped patch
    ax.fill([x_lo, x_hi, x_hi, rank_min, rank_min, x_lo],
            [y_lo, y_lo, r2_min, r2_min, y_hi, y_hi], zorder=0, **shade)
    groups = _groups(rows, "model")
    for m in _order(groups):
        rs, col = groups[m], color(m)
        x = np.clip(_finite([r.get("effective_rank") for r in rs]), x_lo, None)
        y = _finite([r.get("probe_r2") for r in rs])
        k = sum(_collapsed(r, r2_min, rank_min) for r in rs)
        ax.scatter(x, y, s=9, color=col, alpha=0.6, linewidths=0, zorder=2)
        ax.scatter([x.mean()], [y.mean()], s=45, color=col, edgecolors="black", linewidths=0.6,
                   zorder=3, label=f"{label(m)} ({k}/{len(rs)} collapsed)")
    ax.set_ylim(y_lo, y_hi)
    ax.set_xlabel("covariance effective rank (held-out latents)"
                  + (f"; {n_zero} run(s) of rank 0 on the left edge" if n_zero else ""))
    ax.set_ylabel("held-out probe R² (v_t)")
    handles, labels = ax.get_legend_handles_labels()
    handles.append(Patch(**shade))
    labels.append(f"failure: R² < {r2_min:g} or rank < {rank_min:g}")
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=5.5)
    return fig


def table_collapse(data: dict):
    """Per model: probe R², effective rank, pairwise distance, collapsed seeds, parameters."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["model", "probe R²", "effective rank", "pairwise distance", "latent dim",
              "collapsed seeds", "parameters"]
    groups = _groups(data["rows"], "model")
    rows = []
    for m in _order(groups):
        rs = groups[m]
        k = sum(_collapsed(r, r2_min, rank_min) for r in rs)
        rows.append([label(m), _pm([r.get("probe_r2") for r in rs]),
                     _pm([r.get("effective_rank") for r in rs], 2),
                     _pm([r.get("pairwise_distance") for r in rs]),
                     _count_cell([r.get("latent_dim") for r in rs]), f"{k}/{len(rs)}",
                     _count_cell([_params(r.get("parameters")) for r in rs])])
    return header, rows


@paper_vs_all()
def table_s1_anticollapse(data: dict):
    """Per regulariser of the UWM sweep: probe R² mean ± std, min over seeds, collapsed seeds."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["regulariser", "probe R²", "min probe R²", "effective rank", "collapsed seeds"]
    sweep = data.get("sweep") or []
    groups = _groups(sweep, "regulariser")
    order = _order(groups, tuple(_get(data, "config", "regularisers", default=()) or ()))
    rows = []
    for g in order:
        rs = groups[g]
        r2 = _finite([r.get("probe_r2") for r in rs])
        k = sum(_collapsed(r, r2_min, rank_min) for r in rs)
        rows.append([str(g), _pm(r2), f"{r2.min():.3f}" if r2.size else MISSING,
                     _pm([r.get("effective_rank") for r in rs], 2), f"{k}/{len(rs)}"])
    return header, rows


def table_lstm_protocols(data: dict):
    """The LSTM-JEPA collapse investigation: each protocol tried (first seed), beside the
    default run of the same seed; the default's settings are the ones that differ from
    `TrainConfig`'s, and a protocol the default recipe already includes is marked as such."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["protocol", "overrides", "seed", "probe R²", "effective rank", "final loss", "collapsed"]
    seed0 = (data.get("seeds") or [None])[0]
    base = [r for r in data["rows"] if r.get("model") == "lstm" and r.get("seed") == seed0]
    default = dict(_get(data, "config", "lstm_default", default=None) or {})
    name = default.pop("vector_protocol", None)
    label = f"default ({name} protocol)" if name else "default"
    settings = ", ".join(f"{k}={numbers.fmt(v) if isinstance(v, float) else v}" for k, v in default.items())

    def row(r, protocol, over):
        return [protocol, over or "—", str(r["seed"]), numbers.fmt(r["probe_r2"]),
                numbers.fmt(r["effective_rank"]), numbers.fmt(r["final_loss"]),
                "yes" if _collapsed(r, r2_min, rank_min) else "no"]

    rows = [row(r, label, settings) for r in base]
    for r in data.get("lstm_protocols") or []:
        over = ", ".join(f"{k}={v}" for k, v in (r.get("overrides") or {}).items())
        rows.append(row(r, r["protocol"] + (" (= default: the recipe has it)" if r.get("same_as_default") else ""),
                        "default + " + over))
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
