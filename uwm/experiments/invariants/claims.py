"""Experiment 01 · spectral invariants: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

import numpy as np

from ...audit.rules import (all_or_none, compare, Data, dig, Finding, fmt, Missing, MissingKey, NOT_REPRODUCED,
    optional_value, Paper, PARTLY, pm, register_claim, REPRODUCED, seeds_text, verdict_all_some)


# ----------------------------------------------------------------------------- 01 invariants

def _eps(dtype: str) -> float:
    return float(np.finfo(np.float32 if "64" in dtype and "128" not in dtype else np.float64).eps)


def _rounding_bound(D: Data, dtype: str) -> float:
    """n_steps · d · eps: each rollout step is a product of d × d matrices, whose entries carry up to
    d roundings each (the standard γ_d bound), and the errors of the steps add up."""
    n_steps = D.get("invariants", "config.n_steps")
    uwm = dig(D.get("invariants"), "config.train.uwm") or {}
    d = uwm.get("d_sys", 0) * uwm.get("d_env", 0)
    if not isinstance(n_steps, int) or not d:
        raise MissingKey("invariants.json has no config.n_steps or config.train.uwm d_sys / d_env")
    return n_steps * d * _eps(dtype)


@register_claim("invariants", "the unitary predictor preserves the joint-state spectrum, purity and entropy "
                "under a 30-step blind rollout to numerical precision", "01_invariants",
                evidence=("invariants",), paper=(("§3: drift", "invariants.max_drift"),
                                         ("claim map:", "invariants.max_drift_claim_map")))
def _invariants(D: Data, P: Paper) -> Finding:
    """Reproduced when, on every seed, the largest drift of the joint spectrum and purity over
    the rollout stays within rounding (n_steps × d × machine epsilon of the dtype, d = d_total)
    in complex64 and complex128, and the complex64 drift is below the paper's float32 bound.
    Partly when the drift is within rounding but above the paper's bound. Not reproduced when it
    exceeds rounding (the predictor dissipates). Entropy drift is reported, not judged: −log λ
    amplifies the rounding of near-zero eigenvalues without bound."""
    rows = D.rows("invariants")
    by = {}
    for r in rows:
        if "dtype" in r and "max_spectrum_drift" in r and "max_purity_drift" in r:
            by.setdefault(r["dtype"], []).append(r)
    if "complex64" not in by:
        raise Missing("invariants.json has no complex64 rows with spectrum and purity drift")
    within, parts, numbers = True, [], {}
    for dtype, rs in sorted(by.items()):
        drift = max(max(r["max_spectrum_drift"], r["max_purity_drift"]) for r in rs)
        ents = all_or_none([optional_value(r.get("max_entropy_drift"), "max_entropy_drift") for r in rs],
                           "max_entropy_drift")
        ent = max(ents) if ents and ents[0] is not None else float("nan")
        bound = _rounding_bound(D, dtype)
        within &= drift <= bound
        numbers[dtype] = {"max_drift": drift, "rounding_bound": bound, "max_entropy_drift": ent}
        parts.append(f"{dtype}: max spectrum/purity drift {fmt(drift)} (rounding bound {fmt(bound)}), "
                     f"entropy {fmt(ent)}")
    paper_bound = P.num("invariants.max_drift")
    below_paper = numbers["complex64"]["max_drift"] < paper_bound
    seeds = sorted({r.get("seed") for r in rows})
    verdict = NOT_REPRODUCED if not within else REPRODUCED if below_paper else PARTLY
    reason = ("drift exceeds n_steps × d × eps: not rounding" if not within else
              "within rounding and below the paper's float32 bound" if below_paper else
              "within rounding, but the complex64 drift is above the paper's float32 bound")
    return Finding(verdict, "; ".join(parts) + f" ({seeds_text(seeds)})", reason, numbers, seeds,
                   [compare(P, "invariants.max_drift", [numbers["complex64"]["max_drift"]], "max drift, complex64")])


@register_claim("reduced-state", "the exact guarantee is joint-state only: under the same rollout the reduced "
                "state Tr_env ρ is not conserved", "01_invariants", evidence=("invariants",),
                note="§3 and claim ladder rung 3: partial trace is not unitary; no number given")
def _reduced_state(D: Data, P: Paper) -> Finding:
    """Reproduced when, on every seed, the reduced state's purity moves by more than the rounding
    bound (n_steps × d × machine epsilon) during the rollout while the joint spectrum stays within
    it. Partly when this holds on some seeds. Not reproduced when the reduced purity is conserved
    too (then the guarantee would transfer)."""
    rows = [r for r in D.rows("invariants") if isinstance(dig(r, "per_step.reduced_purity"), list)]
    if not rows:
        raise MissingKey("invariants.json rows have no `per_step.reduced_purity`")
    best = {}  # one row per seed, the most precise dtype available
    for r in rows:
        s = r.get("seed")
        if s not in best or r.get("dtype") == "complex128":
            best[s] = r
    ok, moves = 0, {}
    for s, r in best.items():
        bound = _rounding_bound(D, r.get("dtype", "complex64"))
        rp = r["per_step"]["reduced_purity"]
        move = max(abs(v - rp[0]) for v in rp)
        joint = max(r.get("max_spectrum_drift", 0.0), r.get("max_purity_drift", 0.0))
        moves[s] = move
        ok += move > bound and joint <= bound
    ours = f"largest change of the reduced purity {pm(moves.values())} ({seeds_text(best)})"
    return Finding(verdict_all_some(ok, len(best)), ours,
                   f"reduced state moves beyond rounding with the joint state within it on {ok} of {len(best)} seeds",
                   {"reduced_purity_change": moves}, sorted(best))
