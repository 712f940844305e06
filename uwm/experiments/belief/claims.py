"""Experiment 09 · belief (ours): its claims' rules, registered into the audit. The rules are
those of docs/protocol.md §10, committed before the experiment's runs."""
from __future__ import annotations

from ...audit.rules import Data, Finding, NOT_REPRODUCED, Paper, PARTLY, register_claim, REPRODUCED
from ...audit.rules_ours import by_seed, entropy_tracking, OURS_NOTE, paired, seed_interval, side, text

NOTEBOOK = "09_belief"
NOMINAL = 0.90


def _at0(D: Data, model: str, key: str, *sub) -> dict:
    def get(r):
        v = (r.get(key) or {}).get("0")
        for s in sub:
            v = v.get(s) if isinstance(v, dict) else None
        return v
    return by_seed(D.rows("belief"), model, get, f"belief.json {key} {' '.join(sub)} at k = 0".strip())


@register_claim("ours-belief-mean", "UWM-JEPA's latent carries the posterior mean of v better than the matched "
                "LSTM-JEPA's", NOTEBOOK, evidence=("belief",), note=OURS_NOTE)
def _belief_mean(D: Data, P: Paper) -> Finding:
    """Held-out R² of the linear probe from the context latent to the exact posterior mean of v;
    paired interval UWM-JEPA − matched LSTM-JEPA. Holds above 0, does not hold below 0, partly
    when it contains 0."""
    iv = paired(_at0(D, "uwm", "mean_v_r2"), _at0(D, "lstm_matched", "mean_v_r2"), "posterior-mean R²")
    where = side(iv)
    verdict = {"above": REPRODUCED, "below": NOT_REPRODUCED, "contains": PARTLY}[where]
    reason = {"above": "UWM-JEPA decodes it better", "below": "the LSTM-JEPA decodes it better",
              "contains": "no clear difference"}[where]
    return Finding(verdict, f"R²(UWM) − R²(LSTM): {text(iv)}", reason, {"difference": iv}, iv["seeds"])


@register_claim("ours-belief-std", "UWM-JEPA's latent carries the posterior's uncertainty, not only its mean",
                NOTEBOOK, evidence=("belief",), note=OURS_NOTE)
def _belief_std(D: Data, P: Paper) -> Finding:
    """Held-out R² of the linear probe from the context latent to the posterior standard deviation
    of v. Holds when the interval's lower end is above 0.5; does not hold when its upper end is
    below 0.1; partly otherwise."""
    iv = seed_interval(_at0(D, "uwm", "std_v_r2"))
    verdict = REPRODUCED if iv["low"] > 0.5 else NOT_REPRODUCED if iv["high"] < 0.1 else PARTLY
    reason = {REPRODUCED: "decodable (R² interval above 0.5)", NOT_REPRODUCED: "not decodable (below 0.1)",
              PARTLY: "between the two bounds"}[verdict]
    return Finding(verdict, f"R² of the posterior std: {text(iv)}", reason, {"r2": iv}, iv["seeds"])


@register_claim("ours-belief-entropy", "the entropy of UWM-JEPA's reduced state rises and falls with the posterior's "
                "entropy", NOTEBOOK, evidence=("belief",), note=OURS_NOTE)
def _belief_entropy(D: Data, P: Paper) -> Finding:
    """Spearman correlation between S(ρ_S) and the entropy of the posterior's covariance, per
    seed. Holds when the interval's lower end is above 0.3; does not hold when it contains 0 or
    lies below it; partly otherwise."""
    return entropy_tracking(seed_interval(_at0(D, "uwm", "entropy_spearman_reduced")))


@register_claim("ours-belief-calibration", "a Gaussian readout of ρ_S gives calibrated 90 % intervals for v, where "
                "the posterior is narrow and where it is wide", NOTEBOOK, evidence=("belief",), note=OURS_NOTE)
def _belief_calibration(D: Data, P: Paper) -> Finding:
    """Coverage of the readout's nominal 90 % interval on held-out data, mean over seeds, overall
    and within each third of the posterior's std. Holds when overall is within 0.05 of 0.90 and
    every third within 0.10; does not hold when overall is more than 0.05 off; partly otherwise."""
    cov = {t: seed_interval(_at0(D, "uwm", "coverage", t)) for t in ("all", "narrow", "middle", "wide")}
    off_all = abs(cov["all"]["mean"] - NOMINAL)
    off_thirds = {t: abs(cov[t]["mean"] - NOMINAL) for t in ("narrow", "middle", "wide")}
    verdict = (NOT_REPRODUCED if off_all > 0.05 else
               REPRODUCED if all(v <= 0.10 for v in off_thirds.values()) else PARTLY)
    bad = [t for t, v in off_thirds.items() if v > 0.10]
    reason = {NOT_REPRODUCED: "miscalibrated overall",
              REPRODUCED: "calibrated overall and in every third",
              PARTLY: f"calibrated overall, not in the {' and '.join(bad)} third"}[verdict]
    ours = "; ".join(f"{t} {text(iv)}" for t, iv in cov.items())
    return Finding(verdict, f"coverage: {ours}", reason, {"coverage": cov}, cov["all"]["seeds"])
