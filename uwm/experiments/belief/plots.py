"""Experiment 09 · belief (ours): its figure and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import numbers, style
from ...plots import (categorical_axis, figure_legend, group_by, lookup, model_entries, offsets, points,
    PREDICTOR_COLORS as COLORS, PREDICTOR_LABELS, reference_handle, series, subplots, summary_entries,
    symlog_axis)  # noqa: F401  (COLORS: the predictors' colours, named as in their plots)
from ...plots import interval_cell as cell
from ...plots import predictor_label as label

THIRDS = ("narrow", "middle", "wide")
NOT_DEFINED = "n/a (vector latent)"
"""The entropy cells of a vector latent: it has no entropy, and the table says so."""


def models(data: dict) -> list:
    return _models(data)


def _models(data: dict) -> list:
    return [m for m in data["config"].get("models", []) if any(r.get("model") == m for r in data["rows"])]


def horizons(data: dict) -> list:
    return _horizons(data)


def _horizons(data: dict) -> list:
    return [str(k) for k in data["config"].get("horizons", [])]


def _vals(rows, key, k, *sub):
    return [lookup(r, key, k, *sub) for r in rows]


def fig_belief(data: dict) -> Figure:
    """A, held-out R² of the linear probe from each latent to the posterior mean and to the
    posterior std of v, at the end of the context (mean, 95 % bootstrap interval, every seed); B,
    the posterior-std R² along the blind rollout (an R² of blind rollouts: median, interquartile
    range, symlog axis, `style.UNBOUNDED_RULE`); C, coverage of the latent readout's 90 % interval
    for v, overall and by third of the posterior's std, against the nominal rate and the exact
    posterior's own coverage."""
    fig, (a, b, c) = subplots(style.TEXT_WIDTH, 2.9, 1, 3, width_ratios=[1.0, 1.0, 1.25])
    ms, groups = _models(data), group_by(data["rows"], "model")
    offs = offsets(len(ms), 0.84)
    for j, key in enumerate(("mean_v_r2", "std_v_r2")):
        for m, off in zip(ms, offs):
            points(a, j + off, _vals(groups[m], key, "0"), m, width=0.09, size=3.5)
    a.axhline(0, **style.REFERENCE["zero"])
    categorical_axis(a, ["posterior mean\nof $v$", "posterior std\nof $v$"])
    a.set_ylabel("held-out $R^2$ of the linear probe")
    style.panel(a, "A", "the posterior of $v$, decoded")
    ks = [int(k) for k in _horizons(data)]
    offs_k = dict(zip(ms, offsets(len(ms), 0.6)))
    drawn = [series(b, ks, [[lookup(r, "std_v_r2", str(k)) for k in ks] for r in groups[m]], m, how="median",
                    offset=offs_k[m]) for m in ms]
    b.axhline(0, **style.REFERENCE["zero"])
    symlog_axis(b, np.concatenate([d.ravel() for d in drawn]) if drawn else [0.0])
    b.set_xticks(ks)
    b.set_xlabel("rollout step $k$ (0: context end)")
    b.set_ylabel("$R^2$ of the posterior std of $v$")
    style.panel(b, "B", "std along the rollout")
    cols = ("all", *THIRDS)
    offs = offsets(len(ms), 0.84)
    for m, off in zip(ms, offs):
        for j, t in enumerate(cols):
            points(c, j + off, _vals(groups[m], "coverage", "0", t), m, width=0.09, size=3.0)
    post = lookup(data, "posterior", "0", "coverage_90") or {}
    c.plot(range(len(cols)), [post.get(t) for t in cols], ls="none", marker="_", ms=22, mew=1.2,
           color=style.GREYS["ink"], zorder=5)
    c.axhline(data["config"].get("nominal", 0.9), **style.REFERENCE["nominal"])
    categorical_axis(c, list(cols))
    c.set_xlabel("third of the posterior std")
    c.set_ylabel("coverage of the 90 % interval for $v$")
    style.panel(c, "C", "readout calibration")
    entries = model_entries(ms, PREDICTOR_LABELS) + [(_posterior_handle(), "exact posterior"),
                                                      (reference_handle("nominal"), "nominal coverage")]
    figure_legend(fig, entries + summary_entries("mean", "median"), ncols=4)
    return fig


def _posterior_handle():
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="_", ms=9, mew=1.2, color=style.GREYS["ink"])


def table_belief(data: dict):
    """Per model, at the end of the context: R² of the posterior mean, the posterior std and v
    itself; Spearman of the latent's entropy (joint, reduced) against the posterior's; coverage
    of the readout's 90 % interval overall and in the narrowest and widest third; mean [95 %
    interval] over seeds."""
    header = ["latent", "R² mean(v)", "R² std(v)", "R² v", "Spearman S(ρ)", "Spearman S(ρ_S)",
              "coverage, all", "coverage, narrow", "coverage, wide"]
    groups = group_by(data["rows"], "model")
    out = []
    for m in models(data):
        g = groups[m]
        vector = all(r.get("latent") == "vector" for r in g)
        ent = [NOT_DEFINED] * 2 if vector else [cell(_vals(g, key, "0")) for key in
                                                ("entropy_spearman_joint", "entropy_spearman_reduced")]
        out.append([label(m), *(cell(_vals(g, key, "0")) for key in ("mean_v_r2", "std_v_r2", "v_r2")), *ent,
                    *(cell(_vals(g, "coverage", "0", t)) for t in ("all", "narrow", "wide"))])
    return header, out


def table_posterior(data: dict):
    """The exact posterior on the held-out set, per step k: its own 90 % interval's coverage of
    v (overall and by third of its std), its mean std of v, its mean entropy, and the R² of its
    mean as a predictor of v. The filter's check on real data: coverage near 0.90."""
    header = ["k", "coverage, all", "narrow", "middle", "wide", "mean std(v)", "mean entropy (nats)",
              "R² of the posterior mean"]
    out = []
    for k in horizons(data):
        p = lookup(data, "posterior", k) or {}
        cov = p.get("coverage_90") or {}
        out.append([k, *(numbers.fmt(cov.get(t)) for t in ("all", *THIRDS)), numbers.fmt(p.get("mean_std_v")),
                    numbers.fmt(p.get("mean_entropy")), numbers.fmt(p.get("posterior_mean_v_r2"))])
    return header, out
