"""The claim audit: each claim of the paper beside our data, with a rule written as code and a verdict.

`claims(data_dir)` evaluates every claim in `REGISTRY` against the data files in `data_dir`
(any subset of `data/EXP.json`; missing or malformed files give `no data` rows with the
`DataFileError` sentence as the reason) and against the paper's numbers, which are always read
from the committed `data/paper_reported.json` (transcribed from the paper's LaTeX source; this
module types none of them).

**Rules.** One small function per claim; its docstring is the rule in words and is printed
beside the verdict. The rules were written from the paper's claims and the protocol (docs/protocol.md) before any
paper-profile data existed, and decide the *finding* (direction, ordering, rough magnitude,
significance where the paper claims it), never closeness to the paper's digits. Conventions
shared by all rules:

- seeds: mean ± sample std (ddof = 1) over the seeds in the data file, with the seed list;
- "significant": p < `ALPHA` (0.05); Welch's t-test between models, a one-sided binomial test
  of an accuracy against the evaluation set's majority-class rate ("above chance");
- "same order of magnitude" (rough magnitude): |log10(ours / paper)| < `HALF_DECADE`;
- the paper's "shuffled" is our `shuffled_batch` (sequences shuffled across the batch, protocol §8;
  `shuffled_time` is reported, not judged).

**Verdicts.** `reproduced`: every part of the rule holds. `not reproduced`: the rule's main
relation fails. `partly`: the main relation holds but a secondary part fails (or the main
relation holds on some seeds / horizons / configurations only). What "partly" means for each
claim is the middle sentence of its rule:

- theorem: the closed form is matched for some matrix sizes d, not all;
- invariants: the drift is at rounding level (≤ n_steps · d · machine epsilon) but above the
  paper's float32 bound;
- reduced-state: the reduced state moves beyond rounding on some seeds only;
- long-horizon: only one of "ΔR² grows" / "blind R² falls" from k = 1 to the longest horizon;
- collapse-rule: no UWM seed collapses, but an LSTM seed does or UWM/LSTM are not above the
  weaker encoders;
- anti-collapse: some runs collapse, but no protocol collapses on every seed (or a protocol of
  the paper is absent from the data);
- context-probe: only one of "UWM and LSTM tie (Welch p ≥ 0.05)" / "both above GRU, orthogonal
  RNN and MLP";
- delta-r2: UWM loses less than LSTM at k = 1 and 3, but not below the paper's bound or not
  below the residual-MLP LSTM;
- retrieval: UWM beats both LSTM variants at half the horizons or more but not at all, or not
  its own no-predictor baseline;
- action-term: only one of "counterfactual ratio significantly above teacher-forced" / "the
  counterfactual ratio has the paper's order of magnitude";
- teacher-forced-inert: the faithful teacher-forced protocol is not an order of magnitude
  below counterfactual training but a teacher-forced protocol variant is (or the faithful one
  is, without significance);
- commutator: clearly non-zero (above a tenth of the paper's value) but not of its order;
- action-controls: correct actions beat wrong, shuffled and negated in the mean, but not
  reversed / base dynamics too, or not on every seed;
- indicator-uwm-cf: above chance on some seeds, or above chance without the action ordering;
- indicator-lstm-cf: LSTM-CF fails on some seeds only, or fails without the one-class collapse;
- lstm-cf-tuning: no configuration solves the task blind, but none shows the "decodable target,
  failing blind rollout" pattern (or a configuration of the paper is absent);
- supervised-control: some hidden sizes solve the task action-sensitively, not all (or a hidden
  size of the paper is absent);
- full-state-probe: UWM-CF's blind velocity sign beats LSTM-CF, but its blind R² is not
  positive or LSTM-CF does not lose more than UWM-CF under blind rollout;
- ladder rungs: some supporting claims reproduced (or partly), not all.

A ladder rung is derived from the number claims that support it (`supports`): `reproduced`
when all are reproduced, `not reproduced` when all are not reproduced, otherwise `partly`;
`no data` until every supporting claim has data. The definitional rungs add a check of the
implementation read from the data files: rung 1 (JEPA-family membership: EMA target,
stop-gradient, latent loss, density-matrix latent, frozen probes; the stop-gradient is the
check that the experiments made on their trained models and recorded, `checks.stop_gradient`)
and rung 8 (the testbed: the partially observed spring of the paper).

**Smoke data.** A claim whose evidence includes a smoke-profile file gets the verdict
`no data (smoke)`; what the rule would say on those numbers is kept apart in `rule_says` and
never shown as a verdict. Smoke numbers are therefore never reported as a reproduction, and
`--strict` never fails on them. Files of any other non-paper profile give `no data`.

**Where things are.** `uwm.audit.rules` holds the vocabulary (`Claim`, `Finding`, the verdicts,
`Paper`, `Data`) and the helpers the rules share, `uwm.audit.rules_ours` that of our own claims;
each experiment's rules live in its own folder (`uwm/experiments/<name>/claims.py`, registered on
import through `rules.register_claim`); `uwm.audit.ladder` holds the rungs; `uwm.audit.evaluation`
runs the rules (`claims`, `Universes`, `SeedSubsets`); `uwm.audit.report` writes claims.md /
claims.json and the README blocks, and is `python -m uwm audit` (`main`). This package reads data
files only: it imports neither torch nor the model, the simulator or the training code
(tests/test_layout.py).
"""
from __future__ import annotations

# This file imports none of the package's modules: each name below loads on its first use
# (`__getattr__`). Every claims module imports `uwm.audit.rules`, and importing a module of the
# package runs this file first. Were this file to import the evaluation, which imports every
# experiment's claims module, a claims module imported before the audit would still be half-done
# when the evaluation fixes the claims' order, and its claims would be left out. Loaded on first
# use instead, the evaluation finds that module complete. A name of the vocabulary (`REGISTRY`)
# waits for the evaluation too, so that the registry read through the package holds every claim.
_EXPORTS = {
    "rules": ("ALPHA", "HALF_DECADE", "MARKERS", "NO_DATA", "NOT_REPRODUCED", "ORDER", "PARTLY", "REGISTRY",
              "REPRODUCED", "SHUFFLED", "SMOKE", "VERDICTS", "Claim", "Data", "Finding", "Missing", "Paper",
              "Validated"),
    "evaluation": ("LADDER", "NOTEBOOK_CLAIMS", "NUMBER_CLAIMS", "ORDERED", "SeedSubsets", "Universes", "claims",
                   "ledger", "paper_checks", "paper_seeds"),
    "report": ("COST_MARKERS", "cost_markdown", "is_committed", "ledger_markdown", "main", "markdown", "profiles",
               "published", "regime_markdown", "replace_readme_block", "results_markdown", "robustness_markdown",
               "rung_markdown", "section", "seed_columns", "summary_line", "update_readme", "write_outputs"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:  # also how `from uwm.audit import ladder` finds that it names a module
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from . import evaluation, report, rules  # the evaluation first: importing it registers every claim

    value = getattr({"rules": rules, "evaluation": evaluation, "report": report}[module], name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_MODULE_OF))
