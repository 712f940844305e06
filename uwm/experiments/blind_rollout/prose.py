"""Experiment 04 · blind rollout: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

import math

from ... import numbers, schemas, style
from ... import plots as P
from ... import prose as shared
from ...prose import bullets, join_and, mean, pm, profile_note
from ...prose import probe_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots


# ============================================================================ 04 blind rollout

CAPTIONS = {
    "table3_delta_r2": "Blind-rollout information loss ΔR² = R²(teacher) − R²(blind), mean ± std over "
                       "{seeds}; lower is better.",
    "table_blind_diagnostics": "Why the blind R² is low, mean ± std over {seeds}: the target-fitted probe on blind "
                               "latents; a probe fitted on the blind latents themselves; for UWM-JEPA a probe fitted on "
                               "orbit-projected targets (σ's eigenvectors, ρ̂'s spectrum) on orbit targets and on blind "
                               "states, and the share of ‖ρ̂ − σ‖² that no unitary can remove (Theorem S1).",
    "table_blind_r2": "Teacher and blind R² of frozen (x, v) probes, ΔR², top-1 retrieval with its "
                      "no-predictor baseline and the mean blind↔target latent distance, mean ± std "
                      "over {seeds}.",
    "fig3_blind_rollout": "Blind-rollout evidence. A: top-1 retrieval of the future latent per horizon k "
                          "(dashed: each model's no-predictor baseline; dotted: chance). B: ΔR² = R²(teacher) − "
                          "R²(blind) of frozen probes, lower is better; dash-dotted: the trained horizon; shaded: "
                          "the weak-teacher regime k ≥ 10. " + style.CAPTION_MEAN + " " + style.CAPTION_MEDIAN
                          + " " + style.CAPTION_PAPER,
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)


def _blind(data, key, m, k):
    rs = [r for r in data["rows"] if r.get("model") == m]
    return [P.lookup(r, key, k) for r in rs]


@schemas.guarded
def blind_retrieval(data: dict) -> str:
    groups = P.group_by(data["rows"], "model")
    ks = plots.horizons(data, "retrieval_horizons", "retrieval")
    n = P.lookup(data, "config", "n_candidates")
    chance = P.lookup(data, "config", "chance", default=(1 / n if n else math.nan))
    out = []
    for m in P.preferred_order(groups, plots.BLIND_ORDER):
        cells = [f"k = {k}: {pm(_blind(data, 'retrieval', m, k))} (no predictor "
                 f"{pm(_blind(data, 'retrieval_no_predictor', m, k))})" for k in ks]
        out.append(f"{P.label(m)}: " + "; ".join(cells) + ".")
    out.append(f"Chance is 1/{n} = {chance:.3f}." if n else "")
    return bullets(out)


@schemas.guarded
def blind_delta(data: dict) -> str:
    groups = P.group_by(data["rows"], "model")
    models = P.preferred_order(groups, plots.BLIND_ORDER)
    ks = plots.horizons(data, "horizons", "delta_r2")
    out = [f"{P.label(m)}: ΔR² " + ", ".join(f"{pm(_blind(data, 'delta_r2', m, k))} (k = {k})" for k in ks)
           + "." for m in models]
    early = [k for k in ks if k in (1, 3)]
    if "uwm" in models and early:
        for other in (m for m in models if m != "uwm"):
            smaller = [k for k in early if mean(_blind(data, "delta_r2", "uwm", k))
                       < mean(_blind(data, "delta_r2", other, k))]
            out.append(f"UWM loses less than {P.label(other)} at k = {join_and(str(k) for k in early)}: "
                       + ("yes at every one." if len(smaller) == len(early) else
                          f"only at k = {join_and(str(k) for k in smaller)}." if smaller else "at none."))
    far = [k for k in ks if k >= plots.EXTRAPOLATION_K]
    if far:
        out.append("Teacher R² at k ≥ " + str(plots.EXTRAPOLATION_K) + ": " + "; ".join(
            f"{P.label(m)} " + ", ".join(f"{pm(_blind(data, 'teacher_r2', m, k))} (k = {k})" for k in far)
            for m in models) + ".")
    return bullets(out)


@schemas.guarded
def blind_diagnostics(data: dict) -> str:
    """Per model, at the first and the trained horizon: target-fitted vs blind-fitted blind R²,
    and for UWM-JEPA the orbit-projected probe and the spectrum's share of the HS distance."""
    groups = P.group_by(data["rows"], "model")
    ks = [k for k in plots.horizons(data, "horizons", "delta_r2") if k in (1, 5)]
    out = []
    for m in P.preferred_order(groups, plots.BLIND_ORDER):
        cells = []
        for k in ks:
            cell = (f"k = {k}: blind R² {pm(_blind(data, 'blind_r2', m, k))} with the target-fitted probe, "
                    f"{pm(_blind(data, 'blind_fit_r2', m, k))} with a probe fitted on blind latents")
            orbit = _blind(data, "orbit_blind_r2", m, k)
            if any(v is not None for v in orbit):
                share = [plots.spectrum_share(r, k) for r in data["rows"] if r.get("model") == m]
                cell += (f", {pm(orbit)} with the orbit-projected probe (which scores "
                         f"{pm(_blind(data, 'orbit_teacher_r2', m, k))} on orbit targets); the spectrum is "
                         f"{pm(share)} of ‖ρ̂ − σ‖²")
            cells.append(cell)
        if any(P.lookup(r, "blind_fit_r2") is not None for r in groups[m]):
            out.append(f"{P.label(m)}: " + "; ".join(cells) + ".")
    return bullets(out) or "The data hold no blind-rollout diagnostics (re-run `make data-blind_rollout`)."


@schemas.guarded
def blind_reading(data: dict) -> str:
    """What the diagnostics say together, per model: the range over horizons of the blind R² with
    the target-fitted probe and with a blind-fitted probe, the horizon where the blind latents
    come closest to their targets, and for UWM-JEPA the largest spectrum share (Theorem S1)."""
    groups = P.group_by(data["rows"], "model")
    ks = plots.horizons(data, "horizons", "delta_r2")
    trained = P.lookup(data, "config", "train", "horizon")
    out = []
    for m in P.preferred_order(groups, plots.BLIND_ORDER):
        fit = {k: mean(_blind(data, "blind_fit_r2", m, k)) for k in ks
               if all(v is not None for v in _blind(data, "blind_fit_r2", m, k))}
        if not fit:
            continue
        target = {k: mean(_blind(data, "blind_r2", m, k)) for k in fit}
        dist = {k: mean(_blind(data, "blind_target_distance", m, k)) for k in fit}
        near = min(dist, key=dist.get)
        text = (f"{P.label(m)}: over k = {join_and(str(k) for k in fit)}, the probe fitted on the blind latents "
                f"scores R² {numbers.fmt(min(fit.values()))} to {numbers.fmt(max(fit.values()))}, the "
                f"target-fitted probe {numbers.fmt(min(target.values()))} to {numbers.fmt(max(target.values()))}; "
                f"the blind latents come closest to their targets at k = {near}"
                + (" (the trained horizon)" if near == trained else f" (trained at k = {trained})")
                + f", mean distance {numbers.fmt(dist[near])} against up to {numbers.fmt(max(dist.values()))}")
        shares = [plots.spectrum_share(r, k) for r in groups[m] for k in fit]
        if shares and all(v is not None for v in shares):
            text += (f"; the spectrum, which no unitary changes, is at most {numbers.fmt(max(shares))} of "
                     "‖ρ̂ − σ‖² on any seed and horizon")
        out.append(text + ".")
    return bullets(out)


@schemas.guarded
def blind_rollout_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**Retrieval.**", blind_retrieval(data),
                        "**Information loss.**", blind_delta(data),
                        "**Why the blind R² is low.**", blind_diagnostics(data), blind_reading(data)])
