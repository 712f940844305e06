"""Experiment 08 · predictors (ours): its claims' rules, registered into the audit. The rules
are those of docs/protocol.md §10, committed before the experiment's runs."""
from __future__ import annotations

from ...audit.rules import Data, Finding, NOT_REPRODUCED, Paper, PARTLY, register_claim, REPRODUCED
from ...audit.rules_ours import by_seed, cond_acc, OURS_NOTE, paired, side, text

NOTEBOOK = "08_predictors"
KS = ("1", "3", "5")


def _delta(D: Data, model: str, k: str) -> dict:
    return by_seed(D.rows("predictors"), model, lambda r: (r.get("delta_r2") or {}).get(k),
                   f"predictors.json ΔR² at k = {k}")


def _binding(D: Data, model: str) -> Finding:
    """correct − none and correct − wrong indicator accuracy, paired over seeds."""
    correct = cond_acc(D, "predictors", model, "correct")
    ivs = {c: paired(correct, cond_acc(D, "predictors", model, c), f"{model} correct − {c}")
           for c in ("none", "wrong")}
    above = [c for c, iv in ivs.items() if side(iv) == "above"]
    verdict = REPRODUCED if len(above) == 2 else NOT_REPRODUCED if not above else PARTLY
    ours = "; ".join(f"correct − {c}: {text(iv)}" for c, iv in ivs.items())
    reason = (f"correct actions beat {' and '.join(above)} actions" if above
              else "correct actions beat neither no nor wrong actions")
    return Finding(verdict, ours, reason, {c: iv for c, iv in ivs.items()}, ivs["none"]["seeds"])


@register_claim("ours-lie-blind", "a norm-preserving (Lie-algebra) vector predictor loses no more probe R² under "
                "blind rollout than UWM-JEPA", NOTEBOOK, evidence=("predictors",), note=OURS_NOTE)
def _lie_blind(D: Data, P: Paper) -> Finding:
    """Holds when no paired interval of ΔR²(Lie) − ΔR²(UWM-JEPA) at k = 1, 3, 5 lies above 0.
    Does not hold when every one lies above 0. Partly otherwise."""
    ivs = {k: paired(_delta(D, "lie", k), _delta(D, "uwm", k), f"ΔR² k = {k}") for k in KS}
    worse = [k for k, iv in ivs.items() if side(iv) == "above"]
    verdict = REPRODUCED if not worse else NOT_REPRODUCED if len(worse) == len(KS) else PARTLY
    reason = ("the Lie predictor is nowhere worse" if not worse
              else f"the Lie predictor loses more at k = {', '.join(worse)}")
    ours = "ΔR²(Lie) − ΔR²(UWM): " + "; ".join(f"k={k} {text(iv)}" for k, iv in ivs.items())
    return Finding(verdict, ours, reason, ivs, ivs["1"]["seeds"])


@register_claim("ours-lie-indicator", "the Lie-algebra predictor binds the actions: its indicator accuracy with the "
                "correct actions is above that with no and with wrong actions", NOTEBOOK,
                evidence=("predictors",), note=OURS_NOTE)
def _lie_indicator(D: Data, P: Paper) -> Finding:
    """Holds when the paired intervals of accuracy(correct) − accuracy(none) and accuracy(correct)
    − accuracy(wrong) both lie above 0. Does not hold when neither does. Partly otherwise."""
    return _binding(D, "lie")


@register_claim("ours-orbit-blind", "training UWM-JEPA on the orbit-projected target (Corollary S2) lowers its "
                "blind-rollout ΔR²", NOTEBOOK, evidence=("predictors",), note=OURS_NOTE)
def _orbit_blind(D: Data, P: Paper) -> Finding:
    """Holds when every paired interval of ΔR²(orbit) − ΔR²(default) at k = 1, 3, 5 lies below 0.
    Does not hold when none does. Partly otherwise."""
    ivs = {k: paired(_delta(D, "uwm_orbit", k), _delta(D, "uwm", k), f"ΔR² k = {k}") for k in KS}
    lower = [k for k, iv in ivs.items() if side(iv) == "below"]
    verdict = REPRODUCED if len(lower) == len(KS) else NOT_REPRODUCED if not lower else PARTLY
    reason = (f"lower at k = {', '.join(lower)}" if lower else "lower at no horizon")
    ours = "ΔR²(orbit) − ΔR²(default): " + "; ".join(f"k={k} {text(iv)}" for k, iv in ivs.items())
    return Finding(verdict, ours, reason, ivs, ivs["1"]["seeds"])


@register_claim("ours-orbit-floor", "the orbit-projected target lowers the share of the prediction's squared HS "
                "distance to its target that no unitary can remove", NOTEBOOK, evidence=("predictors",),
                note=OURS_NOTE)
def _orbit_floor(D: Data, P: Paper) -> Finding:
    """The spectrum-gap share (spectrum gap / ‖ρ̂ − σ‖²) at k = 5, paired interval orbit −
    default. Holds when it lies below 0; does not hold when it lies above 0; partly when it
    contains 0."""
    def share(r):
        gap, hs = (r.get("spectrum_gap") or {}).get("5"), (r.get("hs_sq") or {}).get("5")
        return gap / hs if isinstance(gap, (int, float)) and isinstance(hs, (int, float)) and hs else None
    rows = D.rows("predictors")
    iv = paired(by_seed(rows, "uwm_orbit", share, "spectrum-gap share at k = 5"),
                by_seed(rows, "uwm", share, "spectrum-gap share at k = 5"), "spectrum-gap share")
    where = side(iv)
    verdict = {"below": REPRODUCED, "above": NOT_REPRODUCED, "contains": PARTLY}[where]
    reason = {"below": "the share is lower", "above": "the share is higher",
              "contains": "no clear change of the share"}[where]
    return Finding(verdict, f"share(orbit) − share(default), k=5: {text(iv)}", reason, {"share": iv}, iv["seeds"])


@register_claim("ours-orbit-indicator", "the orbit-projected target keeps action binding: indicator accuracy with "
                "the correct actions above that with no and with wrong actions", NOTEBOOK,
                evidence=("predictors",), note=OURS_NOTE)
def _orbit_indicator(D: Data, P: Paper) -> Finding:
    """The rule of ours-lie-indicator, for UWM-JEPA trained on the orbit-projected target."""
    return _binding(D, "uwm_orbit")
