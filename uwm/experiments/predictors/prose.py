"""Experiment 08 · predictors (ours): its generated prose and table captions (every number from the data)."""
from __future__ import annotations

from ... import numbers, schemas
from ... import prose as shared
from ... import style
from ...prose import bullets, probe_note, profile_note, show_table  # noqa: F401  (the notebook's shared cells)
from ...plots import group_by
from . import plots

CAPTIONS = {
    "ours_table_predictors": "Every predictor on the matched LSTM-JEPA encoder (MLP width 12), against UWM-JEPA: "
                             "trainable parameters, ΔR² = R²(teacher) − R²(blind) at k = 1, 3, 5 (action-free runs; "
                             "lower is better), top-1 retrieval at k = 1, and indicator accuracy with the correct, no "
                             "and wrong actions (counterfactual runs); mean [95 % bootstrap interval] over {seeds}.",
    "ours_table_orbit": "UWM-JEPA trained on the paper's target h⁺ and on Corollary S2's orbit-projected target; "
                        "mean [95 % bootstrap interval] over {seeds}. The no-unitary share is the part of "
                        "‖ρ̂ − σ‖² that no unitary can remove (Theorem S1), over the whole distance.",
    "ours_fig_predictors": "Every predictor on the matched LSTM-JEPA encoder, against UWM-JEPA. A: ΔR² = "
                           "R²(teacher) − R²(blind) at k = 1, 3, 5 (action-free runs); B: indicator accuracy on "
                           "v(t+K) > 0 with the correct, no and wrong actions (counterfactual runs), dashed: the "
                           "majority class. " + style.CAPTION_MEAN + " " + style.CAPTION_MEDIAN + " "
                           + style.CAPTION_MODELS,
}


caption = shared.captioner(CAPTIONS, plots)


def _mean(values) -> float:
    return numbers.mean_std(values)[0]


@schemas.guarded
def predictors_reading(data: dict) -> str:
    """Which predictor loses least, and which binds the actions, in numbers."""
    groups, ind = group_by(data["rows"], "model"), group_by(data.get("indicator", []), "model")
    ms = plots.models(data)
    out = []
    for k in plots.DELTA_K:
        means = {m: _mean(plots.delta(groups[m], k)) for m in ms}
        best = min(means, key=means.get)
        out.append(f"ΔR² at k = {k}: lowest for {plots.label(best)} ({numbers.fmt(means[best])}); "
                   + ", ".join(f"{plots.label(m)} {numbers.fmt(v)}" for m, v in means.items() if m != best) + ".")
    for m in ms:
        acc = {c: _mean(plots.accuracy(ind.get(m, []), c)) for c in plots.INDICATOR_CONDITIONS}
        order = " > ".join(c for c in sorted(acc, key=acc.get, reverse=True))
        out.append(f"{plots.label(m)}: indicator {', '.join(f'{c} {numbers.fmt(v)}' for c, v in acc.items())} "
                   f"(order: {order}).")
    return bullets(out)


@schemas.guarded
def predictors_summary(data: dict) -> str:
    groups = group_by(data["rows"], "model")
    params = {m: sorted({r["parameters"] for r in groups[m]}) for m in plots.models(data)}
    uwm = params.get("uwm", [None])[0]
    spread = ", ".join(f"{plots.label(m)} {p[0]}" + (f" ({100 * (p[0] / uwm - 1):+.0f} %)" if uwm else "")
                       for m, p in params.items() if p)
    return (f"**Parameters.** {spread}. Seeds: {', '.join(str(s) for s in data.get('seeds', []))}. "
            "The verdicts of our claims on these data follow.")
