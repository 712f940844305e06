"""Experiment 00 · Theorem S1 / Corollary S2: its claims' rules, registered into the audit (`uwm.audit`)."""
from __future__ import annotations

from ...audit.rules import Data, Finding, fmt, Missing, MissingKey, Paper, register_claim, verdict_all_some


# =============================================================================== the rules
# ----------------------------------------------------------------------------- 00 theorem

@register_claim("theorem", "Theorem S1 (min over U(d) of ‖UρU† − σ‖² is the sorted-spectrum distance) and "
                "Corollary S2 (orbit-projected targets reach zero) hold numerically", "00_theorem_check",
                evidence=("theorem",), note="proved in Supplement S1; the paper reports no numerical check")
def _theorem(D: Data, P: Paper) -> Finding:
    """Reproduced when, for every matrix size d in the data, the best numerical minimum over U(d)
    equals the closed form within the experiment's tolerance (fixed in its compute.py before any
    run), no optimiser start or Haar-random unitary goes below it, the aligning U* attains it, and
    orbit-projected targets have zero mismatch. Partly when this holds for some d but not all.
    Not reproduced when it holds for no d."""
    tol = D.get("theorem", "config.tolerances")
    rows = D.rows("theorem")
    if not rows:
        raise Missing("theorem.json has no pair rows")
    need = ("d", "abs_err", "gap", "aligned_abs_err", "s2_closed_form", "s2_aligned_loss", "s2_numerical_min")
    if not all(all(k in r for k in need) for r in rows):
        raise MissingKey(f"theorem.json rows lack one of {', '.join(need)}")
    held, worst = {}, {}
    for d in sorted({r["d"] for r in rows}):
        rs = [r for r in rows if r["d"] == d]
        haar = [r["haar_loss_min"] - r["closed_form"] for r in rs if "haar_loss_min" in r and "closed_form" in r]
        worst[d] = max(r["abs_err"] for r in rs)
        held[d] = bool(
            worst[d] < tol["numerical_abs"]
            and max(r["aligned_abs_err"] for r in rs) < tol["aligned_abs"]
            and min(r["gap"] for r in rs) > -tol["gap_neg"]
            and (min(haar) > -tol["gap_neg"] if haar else True)
            and max(max(r["s2_closed_form"], r["s2_aligned_loss"]) for r in rs) < tol["s2"]
            and max(r["s2_numerical_min"] for r in rs) < tol["numerical_abs"])
    n_ok = sum(held.values())
    seeds = sorted({r.get("seed") for r in rows if r.get("seed") is not None})
    ours = (f"held for d = {', '.join(str(d) for d, h in held.items() if h) or 'none'} of "
            f"{', '.join(str(d) for d in held)} ({len(rows)} pairs); largest |numerical − closed| "
            f"{fmt(max(worst.values()))} (tolerance {fmt(tol['numerical_abs'])})")
    failed = [str(d) for d, h in held.items() if not h]
    reason = "every d passes" if not failed else f"fails for d = {', '.join(failed)}"
    return Finding(verdict_all_some(n_ok, len(held)), ours, reason,
                   {"held": {str(d): h for d, h in held.items()}, "max_abs_err": {str(d): v for d, v in worst.items()},
                    "n_pairs": len(rows)}, seeds)
