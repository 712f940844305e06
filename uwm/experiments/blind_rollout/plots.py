"""Experiment 04 · blind rollout (Fig. 3, Table 3): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ... import schemas, style
from ...plots import best_cells  # noqa: F401  (the notebook's shared cells)
from ...plots import (_clip_linear, _figure, _get, _groups, _horizon_axis, _line_band, _offsets,
    _order, _panel, _pm, color, label, paper_vs_all)


EXTRAPOLATION_K = 10
"""Fig. 3B shades k ≥ 10: the paper's high-variance weak-teacher regime."""


# ============================================================================ 04 blind rollout

BLIND_ORDER = ("uwm", "lstm_mlp", "lstm_residual")


def _blind_color(m) -> str:
    return style.COLORS["lstm"] if m == "lstm_mlp" else color(m)


def _per_seed(rows, key, ks):
    return [[_get(r, key, k) for k in ks] for r in rows]


def _horizons(data, key, metric):
    ks = data.get(key)
    if not ks:
        ks = sorted({int(k) for r in data["rows"] for k in (r.get(metric) or {})})
    return [int(k) for k in ks]


def trained_horizon(data: dict):
    return _get(data, "config", "train", "horizon")


def fig3_blind_rollout(data: dict) -> Figure:
    """Fig. 3: A, top-1 retrieval vs k per model with each model's no-predictor baseline
    (dashed) and chance 1/n_candidates; B, ΔR² = teacher − blind vs k, the trained horizon
    dashed and k ≥ 10 shaded."""
    groups = _groups(data["rows"], "model")
    models = _order(groups, BLIND_ORDER)
    fig, (a, b) = _figure(style.TEXT_WIDTH, 2.4, 1, 2)
    rk = _horizons(data, "retrieval_horizons", "retrieval")
    offs = _offsets(len(models), 0.5)
    for m, off in zip(models, offs):
        col = _blind_color(m)
        _line_band(a, rk, _per_seed(groups[m], "retrieval", rk), col, label(m), offset=off)
        _line_band(a, rk, _per_seed(groups[m], "retrieval_no_predictor", rk), col, ls="--",
                   marker="s", offset=off, points=False)
    n = _get(data, "config", "n_candidates")
    chance = _get(data, "config", "chance", default=(1 / n if n else None))
    if chance is not None:
        a.axhline(chance, color=style.COLORS["baseline"], ls=":", lw=0.9)
    _horizon_axis(a, rk)
    a.set_ylabel("top-1 retrieval accuracy")
    _panel(a, "A", "future-latent retrieval")
    handles, labels = a.get_legend_handles_labels()
    handles += [Line2D([], [], color="black", ls="--", marker="s", ms=3),
                Line2D([], [], color=style.COLORS["baseline"], ls=":")]
    labels += ["no predictor (context latent)", f"chance 1/{n}" if n else "chance"]
    a.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncols=2)

    hk = _horizons(data, "horizons", "delta_r2")
    drawn = [_line_band(b, hk, _per_seed(groups[m], "delta_r2", hk), _blind_color(m), label(m), offset=off)
             for m, off in zip(models, offs)]
    b.axhline(0, color="black", lw=0.5)
    k_train = trained_horizon(data)
    if k_train is not None:
        b.axvline(k_train, color="black", ls="--", lw=0.8, label=f"trained horizon k = {k_train}")
    if hk and max(hk) >= EXTRAPOLATION_K:
        b.axvspan(EXTRAPOLATION_K - 0.5, max(hk) + 1, color=style.COLORS["baseline"], alpha=0.15,
                  lw=0, label=f"k ≥ {EXTRAPOLATION_K}: weak-teacher regime")
        b.set_xlim(min(hk) - 1, max(hk) + 1)
    _horizon_axis(b, hk)
    clipped = _clip_linear(b, np.concatenate([d.ravel() for d in drawn]) if drawn else [], hi_min=1.0)
    b.set_ylabel("ΔR² = R²(teacher) − R²(blind)" + (f"\n(▲▼: {clipped} seed values beyond the axis)" if clipped else ""))
    _panel(b, "B", "ΔR² under blind rollout (lower is better)")
    b.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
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
