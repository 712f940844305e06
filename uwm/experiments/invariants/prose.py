"""Experiment 01 · spectral invariants: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

import math

from ... import plots as P
from ... import prose as shared
from ... import schemas
from ...prose import bullets, pm, profile_note
from ...prose import show_table  # noqa: F401  (the notebook's shared cells)
from . import plots


# ============================================================================ 01 invariants

CAPTIONS = {
    "table_s1_invariants": "Invariant drift of a trained UWM-JEPA-CF predictor over {steps} blind steps: "
                           "max over {seeds}, all states and steps, per dtype.",
    "fig_s1_invariants": "Joint-state invariant check of a trained UWM-JEPA-CF predictor over {steps} blind steps. "
                         "A, B: the largest drift over {seeds} of the spectrum, purity and entropy per step (line "
                         "styles), against the rounding bound k·d·ε of the dtype that the verdict uses (dotted) and, "
                         "in float32, the paper's largest drift (grey diamond, data/paper_reported.json). C–E: "
                         "purity, entropy and HS distance from step 0 of the joint state ρ (blue) and the reduced "
                         "state ρ_S (grey), one line per seed; dotted levels: the maximally mixed values.",
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)


@schemas.guarded
def invariants_drift(data: dict) -> str:
    _, rows = plots.table_s1_invariants(data)
    out = []
    n_states = (data.get("config") or {}).get("n_states", "?")
    n_steps = (data.get("config") or {}).get("n_steps", "?")
    for dtype, n, spec, pur, ent, trace, mineig, below in rows:
        out.append(f"`{dtype}`: largest drift over {n} seeds × {n_states} states × {n_steps} steps "
                   f"{spec} (spectrum), {pur} (purity), {ent} (entropy); trace error ≤ {trace}, "
                   f"smallest eigenvalue {mineig}; spectrum drift below the paper's "
                   f"{plots.PAPER_DRIFT_BOUND:.1e}: {below}.")
    c64 = [r for r in data["rows"] if r.get("dtype") == "complex64"]
    if c64:
        worst = P.finite_values([r.get(k) for r in c64 for k in ("max_spectrum_drift", "max_purity_drift")]).max()
        ent = P.finite_values([r.get("max_entropy_drift") for r in c64]).max()
        eps = plots.MACHINE_EPS["complex64"]
        out.append(f"In units of float32 machine ε ({eps:.1e}): the worst complex64 spectrum or purity "
                   f"drift is {worst / eps:.0f} ε, the worst entropy drift {ent / eps:.0f} ε (−λ log λ "
                   f"amplifies the round-off of eigenvalues near zero). The complex128 rows show how "
                   f"much of the drift is round-off rather than a non-unitary predictor.")
    return bullets(out)


def _per_step(rows, key) -> list:
    return [v for r in rows for v in (P.lookup(r, "per_step", key) or [])]


@schemas.guarded
def invariants_states(data: dict) -> str:
    ref = [r for r in data["rows"] if r.get("dtype") == "complex128"] or data["rows"]
    uwm = P.lookup(data, "config", "train", "uwm", default={}) or {}
    d = (uwm.get("d_sys") or 0) * (uwm.get("d_env") or 0)
    red_change = [max(abs(x - r["per_step"]["reduced_purity"][0]) for x in r["per_step"]["reduced_purity"])
                  for r in ref if P.lookup(r, "per_step", "reduced_purity")]
    hs_end = [r["per_step"]["hs_from_start"][-1] for r in ref if P.lookup(r, "per_step", "hs_from_start")]
    out = [f"Joint purity {pm(_per_step(ref, 'purity'))} and entropy {pm(_per_step(ref, 'entropy'))} (mean ± std over "
           f"seeds and steps of the per-step state means)"
           + (f"; the maximally mixed state has purity 1/{d} = {1 / d:.4f} and entropy "
              f"log {d} = {math.log(d):.3f}." if d else "."),
           f"The reduced state is not conserved: its purity moves by up to {pm(red_change)} from "
           f"step 0 (per seed, max over steps), while the joint state ends {pm(hs_end)} (HS) away "
           f"from where it started."]
    return bullets(out)


@schemas.guarded
def invariants_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), invariants_drift(data), invariants_states(data)])
