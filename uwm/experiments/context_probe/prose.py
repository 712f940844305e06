"""Experiment 03 · context probe: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

import math

from ... import numbers, schemas, style
from ... import plots as P
from ... import prose as shared
from ...prose import bullets, mean, pm, profile_note
from ...prose import probe_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots


# ============================================================================ 03 context probe

CAPTIONS = {
    "table_context_probe": "Held-out linear probe R² on the next-step hidden velocity, frozen encoders, "
                           "mean ± std over {seeds}, and parameter counts.",
    "table_context_diagnostics": "Context-probe diagnostics, mean ± std over {seeds}: linear-probe R² of the "
                                 "trained and of the untrained (same seed, step 0) encoder on the next step's "
                                 "velocity, of the trained encoder on the current position and velocity, and of "
                                 "encoder-free one-hot codes of the last observed tokens (same examples).",
    "fig4_context_probe": "Held-out linear-probe R² on the next-step hidden velocity, frozen encoders. "
                          + style.CAPTION_MEAN + " " + style.CAPTION_PAPER + " Bracket: Welch's p of UWM-JEPA "
                          "against LSTM-JEPA.",
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)


@schemas.guarded
def context_probe_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), context_probe_reading(data)])


@schemas.guarded
def context_probe_reading(data: dict) -> str:
    groups = P.group_by(data["rows"], "model")
    models = P.preferred_order(groups, plots.CONTEXT_ORDER)
    means = {m: mean([r.get("probe_r2") for r in groups[m]]) for m in models}
    ranking = sorted((m for m in models if not math.isnan(means[m])), key=means.get, reverse=True)
    t, p = plots.welch_p(data)
    out = [f"{P.label(m)}: {pm([r.get('probe_r2') for r in groups[m]])}" for m in models]
    if p is None:
        welch = "Welch test UWM vs LSTM: not computed (fewer than two seeds)."
    else:
        verdict = "not significant at 0.05" if p >= 0.05 else "significant at 0.05"
        welch = f"Welch test UWM vs LSTM: t = {t:.2f}, p = {numbers.fmt(p)} ({verdict})."  # as the audit prints it
    out += [welch, "Ranking by mean R²: " + " > ".join(P.label(m) for m in ranking) + "."]
    return bullets(out)


@schemas.guarded
def context_probe_protocols(data: dict, multiverse: dict | None = None) -> str:
    """The context probe under both vector protocols, on the multiverse's seeds: the default
    universe (this notebook's data) against the universe with the other vector protocol."""
    if not multiverse:
        return "The multiverse (`data/multiverse.json`) is not there yet: notebook 07 computes it."
    other = next((u for u in multiverse["universes"] if set(u["differs"]) == {"vector_protocol"}), None)
    if other is None or "context_probe" not in other["data"]:
        return "The multiverse maps no other vector protocol."
    seeds = multiverse["seeds"]
    here = multiverse["default"]["vector_protocol"]
    there = other["choices"]["vector_protocol"]
    lines = []
    for m in P.preferred_order(P.group_by(data["rows"], "model")):
        a = [r["probe_r2"] for r in data["rows"] if r["model"] == m and r["seed"] in seeds]
        b = [r["probe_r2"] for r in other["data"]["context_probe"]["rows"] if r["model"] == m]
        lines.append(f"{P.label(m)}: {here} {pm(a)}, {there} {pm(b)}")
    return (f"Held-out probe R² on the seeds {', '.join(map(str, seeds))} under the **{here}** vector protocol "
            f"(the default) and the **{there}** one (UWM-JEPA's runs are the same in both):\n\n" + bullets(lines))
