"""Experiment 04 · blind rollout (Fig. 3, Table 3): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import schemas, style
from ...plots import best_cells  # noqa: F401  (the notebook's shared cells)
from ...plots import (_figure, _get, _groups, _horizon_axis, _offsets, _order, _panel, _pm, band_handle, color,
    committed_paper, condition_handle, figure_legend, label, model_entries, paper_point, paper_handle, paper_vs_all,
    reference_handle, series, summary_entries, symlog_axis)


EXTRAPOLATION_K = 10
"""Fig. 3B shades k ≥ 10: the paper's high-variance weak-teacher regime."""


# ============================================================================ 04 blind rollout

BLIND_ORDER = ("uwm", "lstm_mlp", "lstm_residual")
PAPER_IDS = {"uwm": "uwm", "lstm_mlp": "lstm"}
"""Our model key -> the paper's (delta_r2.MODEL.kK): its LSTM-JEPA is the plain MLP predictor."""


def _blind_color(m) -> str:
    return color(m)


def _per_seed(rows, key, ks):
    return [[_get(r, key, k) for k in ks] for r in rows]


def _horizons(data, key, metric):
    ks = data.get(key)
    if not ks:
        ks = sorted({int(k) for r in data["rows"] for k in (r.get(metric) or {})})
    return [int(k) for k in ks]


def trained_horizon(data: dict):
    return _get(data, "config", "train", "horizon")


def fig3_blind_rollout(data: dict, paper: dict | None = None) -> Figure:
    """Fig. 3: A, top-1 retrieval vs k per model (mean, 95 % bootstrap interval, every seed) with
    each model's no-predictor baseline (dashed) and chance 1/n_candidates; B, ΔR² = teacher − blind
    vs k under the rule of unbounded quantities (median, interquartile range, every seed, symlog
    axis: `style.UNBOUNDED_RULE`), the paper's mean ± sd beside ours (`paper` defaults to the
    committed numbers), the trained horizon dash-dotted and k ≥ 10 shaded."""
    paper = committed_paper(paper)
    groups = _groups(data["rows"], "model")
    models = _order(groups, BLIND_ORDER)
    fig, (a, b) = _figure(style.TEXT_WIDTH, 2.75, 1, 2)
    rk = _horizons(data, "retrieval_horizons", "retrieval")
    offs = dict(zip(models, _offsets(len(models), 0.6)))
    for m in models:
        series(a, rk, _per_seed(groups[m], "retrieval", rk), m, offset=offs[m])
        series(a, rk, _per_seed(groups[m], "retrieval_no_predictor", rk), m, ls="--", offset=offs[m],
               summary_bars=False)
    n = _get(data, "config", "n_candidates")
    chance = _get(data, "config", "chance", default=(1 / n if n else None))
    entries = model_entries(models) + [(condition_handle("--"), "no predictor (context latent)")]
    if chance is not None:
        a.axhline(chance, **style.REFERENCE["chance"])
        entries.append((reference_handle("chance"), f"chance 1/{n}" if n else "chance"))
    _horizon_axis(a, rk)
    a.set_xlim(min(rk) - 0.8, max(rk) + 0.8)
    a.set_ylabel("top-1 retrieval accuracy")
    _panel(a, "A", "future-latent retrieval")

    hk = _horizons(data, "horizons", "delta_r2")
    offs = dict(zip(models, _offsets(len(models), 0.9)))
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
    _horizon_axis(b, hk)
    b.set_xlim(min(hk) - 1, max(hk) + 1)
    refs = [p[0] + (p[1] or 0) * s for m in models for k in hk
            if (p := paper.get(f"delta_r2.{PAPER_IDS.get(m, m)}.k{k}")) for s in (-1, 1)]
    symlog_axis(b, np.concatenate([d.ravel() for d in drawn] + [np.asarray(refs, float)]) if drawn else [0.0])
    b.set_ylabel("$\\Delta R^2 = R^2_{\\mathrm{teacher}} - R^2_{\\mathrm{blind}}$")
    _panel(b, "B", "$\\Delta R^2$ under blind rollout (lower is better)")
    entries += ([(paper_handle(), style.PAPER_LABEL)] if drew_paper else []) + summary_entries("mean", "median")
    figure_legend(fig, entries, ncols=4)
    return fig


@paper_vs_all()
def table3_delta_r2(data: dict):
    """ΔR² mean ± std per model (rows) and horizon k (columns)."""
    groups = _groups(data["rows"], "model")
    ks = _horizons(data, "horizons", "delta_r2")
    header = ["model"] + [f"k = {k}" for k in ks]
    rows = [[label(m)] + [_pm([_get(r, "delta_r2", k) for r in groups[m]]) for k in ks]
            for m in _order(groups, BLIND_ORDER)]
    return header, rows


def table_blind_r2(data: dict):
    """Teacher R², blind R², ΔR², retrieval (with the no-predictor baseline) and the mean
    blind↔target latent distance, per model and k."""
    groups = _groups(data["rows"], "model")
    ks = _horizons(data, "horizons", "delta_r2")
    header = ["model", "k", "teacher R²", "blind R²", "ΔR²", "top-1 retrieval",
              "no-predictor retrieval", "blind↔target distance"]
    rows = []
    for m in _order(groups, BLIND_ORDER):
        rs = groups[m]
        for k in ks:
            rows.append([label(m), str(k)] + [_pm([_get(r, key, k) for r in rs]) for key in
                        ("teacher_r2", "blind_r2", "delta_r2", "retrieval", "retrieval_no_predictor",
                         "blind_target_distance")])
    return header, rows


def spectrum_share(row: dict, k):
    """Theorem S1's share of ‖ρ̂ − σ‖² at horizon k that no unitary can remove (None if absent)."""
    gap, hs = _get(row, "spectrum_gap", k), _get(row, "hs_sq", k)
    return gap / hs if gap is not None and hs else None


def table_blind_diagnostics(data: dict):
    """Why the blind R² is low, per model and k: the target-fitted blind R²; a probe fitted on
    the blind latents themselves; for UWM-JEPA the orbit-projected probe (teacher and blind) and
    the share of the squared HS distance to the target that no unitary can remove (Theorem S1)."""
    groups = _groups(data["rows"], "model")
    ks = _horizons(data, "horizons", "delta_r2")
    header = ["model", "k", "blind R²", "blind-fitted R²", "orbit teacher R²", "orbit blind R²",
              "spectrum share of ‖ρ̂ − σ‖²"]
    rows = []
    for m in _order(groups, BLIND_ORDER):
        rs = groups[m]
        for k in ks:
            rows.append([label(m), str(k)] + [_pm([_get(r, key, k) for r in rs]) for key in
                        ("blind_r2", "blind_fit_r2", "orbit_teacher_r2", "orbit_blind_r2")]
                        + [_pm([spectrum_share(r, k) for r in rs])])
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
