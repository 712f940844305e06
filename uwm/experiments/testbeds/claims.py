"""Experiment 12 · testbeds (ours): its claims' rules, registered into the audit. The rules are
those of docs/protocol.md §13, committed before the testbeds' paper-profile runs; this module
states them in code, unchanged, before any of those runs finished."""
from __future__ import annotations

from ...audit.rules import Data, Finding, NOT_REPRODUCED, Paper, PARTLY, register_claim, REPRODUCED
from ...audit.rules_ours import by_seed, entropy_tracking, OURS_NOTE, paired, seed_interval, side, text

NOTEBOOK = "12_testbeds"
TESTBEDS = ("ring", "cartpole", "pendulum")
"""The testbeds with claims, as `compute.TESTBEDS` (not imported: compute needs torch)."""
HORIZONS = ("1", "3", "5")
CONTEXT_MARGIN = -0.05
"""ours-X-context: "no worse" allows the UWM − LSTM difference of R² down to this."""
NAMES = {"ring": "the ring walker", "cartpole": "position-only CartPole", "pendulum": "position-only Pendulum"}


def _values(D: Data, testbed: str, model: str, get, what: str) -> dict:
    return by_seed(D.rows("testbeds", testbed=testbed), model, get, f"testbeds.json {testbed} {what}")


def _blind(testbed: str):
    def rule(D: Data, P: Paper) -> Finding:
        """Paired interval of ΔR²(LSTM-JEPA) − ΔR²(UWM-JEPA) at k = 1, 3 and 5. Holds when every
        interval lies above 0; does not hold when none does; partly otherwise."""
        ivs = {k: paired(_values(D, testbed, "lstm", lambda r, k=k: (r.get("delta_r2") or {}).get(k), f"ΔR² k={k}"),
                         _values(D, testbed, "uwm", lambda r, k=k: (r.get("delta_r2") or {}).get(k), f"ΔR² k={k}"),
                         f"ΔR² k={k}") for k in HORIZONS}
        above = [k for k, iv in ivs.items() if side(iv) == "above"]
        verdict = (REPRODUCED if len(above) == len(HORIZONS) else NOT_REPRODUCED if not above else PARTLY)
        reason = {REPRODUCED: "UWM-JEPA's blind gap is smaller at every horizon",
                  NOT_REPRODUCED: "at no horizon is UWM-JEPA's blind gap clearly smaller",
                  PARTLY: f"clearly smaller at k = {', '.join(above)} only"}[verdict]
        ours = "; ".join(f"k={k}: {text(iv)}" for k, iv in ivs.items())
        return Finding(verdict, f"ΔR²(LSTM) − ΔR²(UWM): {ours}", reason, {f"k{k}": iv for k, iv in ivs.items()},
                       ivs[HORIZONS[0]]["seeds"])
    return rule


def _context(testbed: str):
    def rule(D: Data, P: Paper) -> Finding:
        """Paired interval of the context probe's R², UWM-JEPA − LSTM-JEPA. Holds when its lower
        end is above −0.05; does not hold when its upper end is below −0.05; partly otherwise."""
        iv = paired(_values(D, testbed, "uwm", lambda r: r.get("context_r2"), "context R²"),
                    _values(D, testbed, "lstm", lambda r: r.get("context_r2"), "context R²"), "context R²")
        verdict = (REPRODUCED if iv["low"] > CONTEXT_MARGIN else
                   NOT_REPRODUCED if iv["high"] < CONTEXT_MARGIN else PARTLY)
        reason = {REPRODUCED: "no worse than the LSTM-JEPA's (lower end above the margin)",
                  NOT_REPRODUCED: "worse than the LSTM-JEPA's (upper end below the margin)",
                  PARTLY: "the interval straddles the margin"}[verdict]
        return Finding(verdict, f"R²(UWM) − R²(LSTM): {text(iv)}", reason, {"difference": iv}, iv["seeds"])
    return rule


def _binding(testbed: str):
    def rule(D: Data, P: Paper) -> Finding:
        """Paired intervals of UWM-JEPA's indicator accuracy, correct − wrong and correct −
        shuffled (within the batch). Holds when both lie above 0; does not hold when neither
        does; partly otherwise."""
        acc = {c: _values(D, testbed, "uwm", lambda r, c=c: ((r.get("indicator") or {}).get("conditions") or {}).get(c),
                          f"indicator accuracy ({c})") for c in ("correct", "wrong", "shuffled_batch")}
        ivs = {c: paired(acc["correct"], acc[c], f"correct − {c}") for c in ("wrong", "shuffled_batch")}
        above = [c for c, iv in ivs.items() if side(iv) == "above"]
        verdict = REPRODUCED if len(above) == 2 else NOT_REPRODUCED if not above else PARTLY
        reason = {REPRODUCED: "the true actions beat both replacements",
                  NOT_REPRODUCED: "the true actions beat neither replacement",
                  PARTLY: f"the true actions beat only the {above[0].replace('_batch', '')} ones" if above else ""}[verdict]
        return Finding(verdict, "; ".join(f"correct − {c.replace('_batch', '')}: {text(iv)}" for c, iv in ivs.items()),
                       reason, ivs, ivs["wrong"]["seeds"])
    return rule


for _tb in TESTBEDS:
    register_claim(f"ours-{_tb}-blind", f"UWM-JEPA's blind-rollout advantage over the tuned LSTM-JEPA holds on "
                   f"{NAMES[_tb]}", NOTEBOOK, evidence=("testbeds",), note=OURS_NOTE)(_blind(_tb))
    register_claim(f"ours-{_tb}-context", f"UWM-JEPA's context latent carries the hidden state no worse than the "
                   f"tuned LSTM-JEPA's on {NAMES[_tb]}", NOTEBOOK, evidence=("testbeds",), note=OURS_NOTE)(_context(_tb))
    register_claim(f"ours-{_tb}-binding", f"UWM-JEPA binds the actions on {NAMES[_tb]}", NOTEBOOK,
                   evidence=("testbeds",), note=OURS_NOTE)(_binding(_tb))


@register_claim("ours-ring-entropy", "the entropy of UWM-JEPA's reduced state rises and falls with the exact "
                "posterior's entropy on the ring walker", NOTEBOOK, evidence=("testbeds",), note=OURS_NOTE)
def _ring_entropy(D: Data, P: Paper) -> Finding:
    """Spearman correlation of S(ρ_S) with the forward filter's Shannon entropy, per seed. Holds
    when the interval's lower end is above 0.3; does not hold when it contains 0 or lies below
    it; partly otherwise."""
    return entropy_tracking(seed_interval(_values(
        D, "ring", "uwm", lambda r: (r.get("belief") or {}).get("entropy_spearman"), "entropy Spearman")))


@register_claim("ours-ring-mean", "UWM-JEPA's latent carries the exact posterior better than the matched "
                "LSTM-JEPA's on the ring walker", NOTEBOOK, evidence=("testbeds",), note=OURS_NOTE)
def _ring_mean(D: Data, P: Paper) -> Finding:
    """Held-out R² of the linear probe from the latent to the forward filter's posterior over the
    cells; paired interval UWM-JEPA − LSTM-JEPA. Holds above 0, does not hold below 0, partly when
    it contains 0."""
    get = lambda r: (r.get("belief") or {}).get("posterior_r2")
    iv = paired(_values(D, "ring", "uwm", get, "posterior R²"), _values(D, "ring", "lstm", get, "posterior R²"),
                "posterior R²")
    where = side(iv)
    verdict = {"above": REPRODUCED, "below": NOT_REPRODUCED, "contains": PARTLY}[where]
    reason = {"above": "UWM-JEPA decodes it better", "below": "the LSTM-JEPA decodes it better",
              "contains": "no clear difference"}[where]
    return Finding(verdict, f"R²(UWM) − R²(LSTM): {text(iv)}", reason, {"difference": iv}, iv["seeds"])
