"""Experiment 02 · collapse: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

import numpy as np

from ... import numbers, schemas, style
from ... import plots as P
from ... import prose as shared
from ...prose import bullets, pm, profile_note
from ...prose import probe_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots


# ============================================================================ 02 collapse

CAPTIONS = {
    "table_collapse": "Collapse dashboard: held-out probe R² on v_t, covariance effective rank and mean "
                      "pairwise latent distance, mean ± std over {seeds}; {rule}.",
    "table_s1_anticollapse": "Anti-collapse sweep on UWM-JEPA: held-out probe R² on v_t, mean ± std and "
                             "minimum over {seeds} per regulariser; {rule}.",
    "fig_s2_collapse": "Collapse diagnostic on held-out data: covariance effective rank against held-out probe "
                       "R² on v_t, one small marker per seed and a large one per model mean, both axes linear; "
                       "shaded: the failure region, {rule}. " + style.CAPTION_MODELS,
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)


@schemas.guarded
def collapse_dashboard(data: dict) -> str:
    r2_min, rank_min = plots.collapse_thresholds(data)
    groups = P.group_by(data["rows"], "model")
    out = []
    for m in P.preferred_order(groups):
        rs = groups[m]
        by_r2 = sum(numbers.number(r.get("probe_r2")) < r2_min for r in rs)
        by_rank = sum(numbers.number(r.get("effective_rank")) < rank_min for r in rs)
        k = sum(plots.is_collapsed(r, r2_min, rank_min) for r in rs)
        out.append(f"{P.label(m)}: probe R² {pm([r.get('probe_r2') for r in rs])}, effective rank "
                   f"{pm([r.get('effective_rank') for r in rs], 2)}; {k}/{len(rs)} seeds fail the "
                   f"rule ({by_r2} by R² < {r2_min:g}, {by_rank} by rank < {rank_min:g}).")
    return bullets(out)


@schemas.guarded
def collapse_sweep(data: dict) -> str:
    r2_min, rank_min = plots.collapse_thresholds(data)
    sweep = data.get("sweep") or []
    if not sweep:
        return "The data hold no anti-collapse sweep."
    groups = P.group_by(sweep, "regulariser")
    clean = [g for g, rs in groups.items() if not any(plots.is_collapsed(r, r2_min, rank_min) for r in rs)]
    worst = sweep[int(np.nanargmin([numbers.number(r.get("probe_r2")) for r in sweep]))]
    return bullets([
        f"{len(clean)} of {len(groups)} regularisers keep every seed non-collapsed"
        + (f" ({', '.join(f'`{g}`' for g in clean)})." if clean else "."),
        f"Lowest seed: `{worst.get('regulariser')}` seed {worst.get('seed')}, probe R² "
        f"{numbers.number(worst.get('probe_r2')):.3f}.",
    ])


@schemas.guarded
def tuning_transfer(data: dict, tuning: dict) -> str:
    """The search's objective of the chosen vector recipe on the validation seeds, beside the
    same objective on the dashboard's (reporting) seeds: how much of the search's best score
    was the luck of being the best of many trials."""
    r2_min, rank_min = plots.collapse_thresholds(data)
    chosen = tuning.get("chosen") or {}
    rs = [r for r in data["rows"] if r.get("model") == "lstm"]
    if not rs or chosen.get("objective") is None:
        return ""
    scores = [0.0 if plots.is_collapsed(r, r2_min, rank_min) else numbers.number(r.get("probe_r2")) for r in rs]
    k = sum(plots.is_collapsed(r, r2_min, rank_min) for r in rs)
    val = numbers.number(chosen["objective"])
    rep = float(np.mean(scores))
    text = (f"The search's objective (probe R², a collapsed seed counting 0) of the `{chosen.get('protocol')}` "
            f"vector recipe: {numbers.fmt(val)} on the {len(tuning.get('seeds') or [])} validation seeds; "
            f"on the dashboard's {len(rs)} reporting seeds the same objective of LSTM-JEPA is "
            f"{pm(scores)}, {k} of {len(rs)} seeds collapsed.")
    if rep < val:
        text += (" The search's best score is optimistic, as the best of many noisy trials is; "
                 "the reporting seeds, which the search never saw, give the number to quote.")
    return text


@schemas.guarded
def collapse_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**Dashboard.**", collapse_dashboard(data),
                        "**Anti-collapse sweep.**", collapse_sweep(data)])
