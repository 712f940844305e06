"""Experiment 04 · blind rollout (Fig. 3, Table 3): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import schemas, style
from ...plots import (band_handle, color, committed_paper, condition_handle, figure_legend, group_by, horizon_axis,
    label, lookup, model_entries, offsets, paper_handle, paper_point, paper_vs_all, pm_cell, preferred_order,
    reference_handle, series, subplots, summary_entries, symlog_axis)


EXTRAPOLATION_K = 10
"""Fig. 3B shades k ≥ 10: the paper's high-variance weak-teacher regime."""


# ============================================================================ 04 blind rollout

BLIND_ORDER = ("uwm", "lstm_mlp", "lstm_residual")
PAPER_IDS = {"uwm": "uwm", "lstm_mlp": "lstm"}
"""Our model key -> the paper's (delta_r2.MODEL.kK): its LSTM-JEPA is the plain MLP predictor."""


def _blind_color(m) -> str:
    return color(m)


def _per_seed(rows, key, ks):
    return [[lookup(r, key, k) for k in ks] for r in rows]


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def horizons(data, key, metric):
    """The horizons k of `metric`: the file's list `key`, else every k its rows hold, as ints."""
    ks = data.get(key)
    if not ks:
        ks = sorted({int(k) for r in data["rows"] for k in (r.get(metric) or {})})
    return [int(k) for k in ks]


@schemas.guarded
def trained_horizon(data: dict):
    return lookup(data, "config", "train", "horizon")


@schemas.guarded
def fig3_blind_rollout(data: dict, paper: dict | None = None) -> Figure:
    """Fig. 3: A, top-1 retrieval vs k per model (mean, 95 % bootstrap interval, every seed) with
    each model's no-predictor baseline (dashed) and chance 1/n_candidates; B, ΔR² = teacher − blind
    vs k under the rule of unbounded quantities (median, interquartile range, every seed, symlog
    axis: `style.UNBOUNDED_RULE`), the paper's mean ± sd beside ours (`paper` defaults to the
    committed numbers), the trained horizon dash-dotted and k ≥ 10 shaded."""
    paper = committed_paper(paper)
    groups = group_by(data["rows"], "model")
    models = preferred_order(groups, BLIND_ORDER)
    fig, (a, b) = subplots(style.TEXT_WIDTH, 2.75, 1, 2)
    rk = horizons(data, "retrieval_horizons", "retrieval")
    offs = dict(zip(models, offsets(len(models), 0.6)))
    for m in models:
        series(a, rk, _per_seed(groups[m], "retrieval", rk), m, offset=offs[m])
        series(a, rk, _per_seed(groups[m], "retrieval_no_predictor", rk), m, ls="--", offset=offs[m],
               summary_bars=False)
    n = lookup(data, "config", "n_candidates")
    chance = lookup(data, "config", "chance", default=(1 / n if n else None))
    entries = model_entries(models) + [(condition_handle("--"), "no predictor (context latent)")]
    if chance is not None:
        a.axhline(chance, **style.REFERENCE["chance"])
        entries.append((reference_handle("chance"), f"chance 1/{n}" if n else "chance"))
    horizon_axis(a, rk)
    a.set_xlim(min(rk) - 0.8, max(rk) + 0.8)
    a.set_ylabel("top-1 retrieval accuracy")
    style.panel(a, "A", "future-latent retrieval")

    hk = horizons(data, "horizons", "delta_r2")
    offs = dict(zip(models, offsets(len(models), 0.9)))
    drawn, drew_paper = [], False
    for m in models:
        drawn.append(series(b, hk, _per_seed(groups[m], "delta_r2", hk), m, how="median", offset=offs[m]))
        for k in hk:
            drew_paper |= paper_point(b, k, paper.get(f"delta_r2.{PAPER_IDS.get(m, m)}.k{k}"), offset=offs[m] + 0.28)
    b.axhline(0, **style.REFERENCE["zero"])
    k_train = trained_horizon(data)
    if k_train is not None:
        b.axvline(k_train, **style.REFERENCE["horizon"])
        entries.append((reference_handle("horizon"), f"trained horizon $k={k_train}$"))
    if hk and max(hk) >= EXTRAPOLATION_K:
        b.axvspan(EXTRAPOLATION_K - 0.5, max(hk) + 1, **style.BAND)
        entries.append((band_handle(), f"$k \\geq {EXTRAPOLATION_K}$: weak-teacher regime"))
    horizon_axis(b, hk)
    b.set_xlim(min(hk) - 1, max(hk) + 1)
    refs = [p[0] + (p[1] or 0) * s for m in models for k in hk
            if (p := paper.get(f"delta_r2.{PAPER_IDS.get(m, m)}.k{k}")) for s in (-1, 1)]
    symlog_axis(b, np.concatenate([d.ravel() for d in drawn] + [np.asarray(refs, float)]) if drawn else [0.0])
    b.set_ylabel("$\\Delta R^2 = R^2_{\\mathrm{teacher}} - R^2_{\\mathrm{blind}}$")
    style.panel(b, "B", "$\\Delta R^2$ under blind rollout (lower is better)")
    entries += ([(paper_handle(), style.PAPER_LABEL)] if drew_paper else []) + summary_entries("mean", "median")
    figure_legend(fig, entries, ncols=4)
    return fig


@schemas.guarded
@paper_vs_all()
def table3_delta_r2(data: dict):
    """ΔR² mean ± std per model (rows) and horizon k (columns)."""
    groups = group_by(data["rows"], "model")
    ks = horizons(data, "horizons", "delta_r2")
    header = ["model"] + [f"k = {k}" for k in ks]
    rows = [[label(m)] + [pm_cell([lookup(r, "delta_r2", k) for r in groups[m]]) for k in ks]
            for m in preferred_order(groups, BLIND_ORDER)]
    return header, rows


@schemas.guarded
def table_blind_r2(data: dict):
    """Teacher R², blind R², ΔR², retrieval (with the no-predictor baseline) and the mean
    blind↔target latent distance, per model and k."""
    groups = group_by(data["rows"], "model")
    ks = horizons(data, "horizons", "delta_r2")
    header = ["model", "k", "teacher R²", "blind R²", "ΔR²", "top-1 retrieval",
              "no-predictor retrieval", "blind↔target distance"]
    rows = []
    for m in preferred_order(groups, BLIND_ORDER):
        rs = groups[m]
        for k in ks:
            rows.append([label(m), str(k)] + [pm_cell([lookup(r, key, k) for r in rs]) for key in
                        ("teacher_r2", "blind_r2", "delta_r2", "retrieval", "retrieval_no_predictor",
                         "blind_target_distance")])
    return header, rows


def spectrum_share(row: dict, k):
    """Theorem S1's share of ‖ρ̂ − σ‖² at horizon k that no unitary can remove (None if absent)."""
    gap, hs = lookup(row, "spectrum_gap", k), lookup(row, "hs_sq", k)
    return gap / hs if gap is not None and hs else None


@schemas.guarded
def table_blind_diagnostics(data: dict):
    """Why the blind R² is low, per model and k: the target-fitted blind R²; a probe fitted on
    the blind latents themselves; for UWM-JEPA the orbit-projected probe (teacher and blind) and
    the share of the squared HS distance to the target that no unitary can remove (Theorem S1)."""
    groups = group_by(data["rows"], "model")
    ks = horizons(data, "horizons", "delta_r2")
    header = ["model", "k", "blind R²", "blind-fitted R²", "orbit teacher R²", "orbit blind R²",
              "spectrum share of ‖ρ̂ − σ‖²"]
    rows = []
    for m in preferred_order(groups, BLIND_ORDER):
        rs = groups[m]
        for k in ks:
            rows.append([label(m), str(k)] + [pm_cell([lookup(r, key, k) for r in rs]) for key in
                        ("blind_r2", "blind_fit_r2", "orbit_teacher_r2", "orbit_blind_r2")]
                        + [pm_cell([spectrum_share(r, k) for r in rs])])
    return header, rows
