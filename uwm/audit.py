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
implementation read from the data files' configs: rung 1 (JEPA-family membership: EMA target,
stop-gradient, latent loss, density-matrix latent, frozen probes; the stop-gradient is checked
on a model built from the recorded config) and rung 8 (the testbed: the partially observed
spring of the paper).

**Smoke data.** A claim whose evidence includes a smoke-profile file gets the verdict
`no data (smoke)`; what the rule would say on those numbers is kept apart in `rule_says` and
never shown as a verdict. Smoke numbers are therefore never reported as a reproduction, and
`--strict` never fails on them. Files of any other non-paper profile give `no data`.
"""
from __future__ import annotations

import inspect
import json
import logging
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import stats

from . import datafile, experiments, numbers, paths, provenance, schemas
from . import stats as ustats

ALPHA = 0.05
"""Significance level of every test in the rules (a convention, not a number of the paper)."""
HALF_DECADE = 0.5
"""Rough magnitude: ours and the paper's are of the same order when |log10(ours/paper)| < this."""
ORDER = 10.0
""""An order of magnitude below": at most 1/ORDER of the reference."""

REPRODUCED, PARTLY, NOT_REPRODUCED, NO_DATA = "reproduced", "partly", "not reproduced", "no data"
SMOKE = "no data (smoke)"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED, NO_DATA, SMOKE)
MARKERS = ("<!-- results:start -->", "<!-- results:end -->")
"""The README's generated results section lies between these two lines."""

SHUFFLED = ("shuffled_batch", "shuffled")
"""Our key(s) for the paper's "shuffled" condition, in order of preference."""


class Missing(Exception):
    """A file, key or model the rule needs is absent: the claim gets `no data`, with this reason."""


@dataclass
class Finding:
    """What a rule returns."""

    verdict: str
    ours: str
    reason: str
    numbers: dict = field(default_factory=dict)
    seeds: list = field(default_factory=list)
    comparison: list = field(default_factory=list)


@dataclass(frozen=True)
class Claim:
    id: str
    """stable id (never renamed)"""
    claim: str
    """the claim, one line, in words"""
    notebook: str
    """the notebook that shows the evidence"""
    evidence: tuple
    """data files (stems) the rule reads"""
    paper: tuple
    """(label, paper_reported id) pairs quoted as the paper's value"""
    rule: Callable | None
    """the rule (docstring = the rule in words); None for a rung derived from `supports` only"""
    supports: tuple = ()
    """number claims a ladder rung is derived from"""
    paper_note: str = ""
    """words for the paper's value when it has no number"""

    @property
    def is_rung(self) -> bool:
        return self.id.startswith("ladder-")


REGISTRY: dict[str, Claim] = {}


def _claim(id, claim, notebook, evidence=(), paper=(), supports=(), note=""):
    def register(fn):
        REGISTRY[id] = Claim(id, claim, notebook, tuple(evidence), tuple(paper), fn, tuple(supports), note)
        return fn
    return register


def _rung(id, claim, supports, paper=(), evidence=(), check=None, note=""):
    REGISTRY[id] = Claim(id, claim, "08_claim_audit", tuple(evidence), tuple(paper), check,
                         tuple(supports), note)


# =============================================================================== the paper

class Paper:
    """The paper's numbers, from `data/paper_reported.json` (one row per number, by `id`)."""

    def __init__(self, obj: dict):
        rows = obj.get("rows")
        if not isinstance(rows, list):
            raise datafile.DataFileError("data/paper_reported.json has no `rows` list; restore it from "
                                         "the repository (it is committed, not generated).")
        self.rows = {r["id"]: r for r in rows if isinstance(r, dict) and "id" in r}
        self.provenance = obj.get("provenance", {})

    @classmethod
    def load(cls, ref_dir=None) -> "Paper":
        return cls(datafile.load("paper_reported", paths.DATA if ref_dir is None else ref_dir))

    def row(self, pid: str) -> dict:
        if pid not in self.rows:
            raise Missing(f"data/paper_reported.json has no entry `{pid}`")
        return self.rows[pid]

    def num(self, pid: str) -> float:
        """The mean (or value) of an entry."""
        r = self.row(pid)
        v = r.get("mean", r.get("value"))
        if not isinstance(v, (int, float)):
            raise Missing(f"data/paper_reported.json entry `{pid}` has no number")
        return float(v)

    def text(self, pid: str) -> str:
        r = self.rows.get(pid)
        return "—" if r is None else str(r.get("text", r.get("mean", r.get("value", "—"))))

    def block(self, spec: tuple, note: str = "") -> dict:
        """The `paper` field of a claim: text and numbers of the entries in `spec`."""
        parts, numbers = [], {}
        for label, pid in spec:
            r = self.rows.get(pid)
            if r is None:
                parts.append(f"{label} (missing from paper_reported.json)")
                continue
            if label.startswith("/") and parts:  # "/": same item as the previous one
                parts[-1] += f" / {self.text(pid)}"
            else:
                parts.append(f"{label} {self.text(pid)}".strip())
            numbers[pid] = {k: r[k] for k in ("mean", "std", "value", "range", "relation", "n_seeds") if k in r}
            numbers[pid]["where"] = r.get("where", "")
        text = "; ".join(p for p in parts if p)
        if note:
            text = f"{note}; {text}" if text else note
        return {"text": text or "—", "numbers": numbers}


# =============================================================================== data access

class Validated(dict):
    """A data file that `datafile.load` validated (schema, finite values, seed consistency), or
    a seed subset / universe cut from one: restricting rows never adds a bad value, so the rules
    re-applied on 120 subsets and 10 universes need not check the same values again."""


class Data:
    """The loaded evidence files of one claim; lookups raise `Missing` (→ `no data`)."""

    def __init__(self, files: dict):
        for name, obj in files.items():  # never judge around a NaN, a string or a seed's missing key
            if isinstance(obj, Validated):  # loaded through datafile.load, or cut from such a file
                continue
            problem = schemas.value_problem(obj)
            if problem:
                raise schemas.BadValue(f"{name}.json {problem}")
        self.files = files

    def get(self, name: str, path: str | None = None):
        if name not in self.files:
            raise Missing(f"{name}.json is not among this claim's evidence")
        node = self.files[name]
        if path is None:
            return node
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                raise Missing(f"{name}.json has no `{path}`")
            node = node[part]
        return node

    def rows(self, name: str, key: str = "rows", **match) -> list[dict]:
        rows = self.get(name, key)
        if not isinstance(rows, list):
            raise Missing(f"{name}.json: `{key}` is not a list")
        return [r for r in rows if isinstance(r, dict) and all(r.get(k) == v for k, v in match.items())]


def _dig(obj, path: str):
    for part in path.split("."):
        if not isinstance(obj, dict) or part not in obj:
            return None
        obj = obj[part]
    return obj


def _value(v, what: str) -> float:
    """`v` as a float; ValueError for a missing, non-numeric or non-finite value, which a rule
    must never skip (the verdict and its seed list would silently cover fewer seeds)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{what} is {'missing' if v is None else repr(v)}, not a finite number")
    return float(v)


def _opt(v, what: str) -> float | None:
    """None for an absent value, else `_value`."""
    return None if v is None else _value(v, what)


def _all_or_none(values: list, what: str) -> list:
    """`values` unchanged when all or none are None; ValueError when only some are."""
    if any(v is None for v in values) and not all(v is None for v in values):
        raise ValueError(f"{what} is missing on some seeds only")
    return values


def _per_seed(rows: list[dict], path: str, what: str) -> dict:
    """{seed: float} of `path` in each row; Missing when no row has it, ValueError when a row
    lacks it or holds something other than a finite number."""
    vals = [(r.get("seed"), _dig(r, path)) for r in rows]
    if all(v is None for _, v in vals):
        raise Missing(f"no {what} with `{path}` in the data")
    return {seed: _value(v, f"`{path}` of {what} (seed {seed})") for seed, v in vals}


def _first_key(d: dict, keys) -> str | None:
    return next((k for k in keys if isinstance(d, dict) and k in d), None)


# =============================================================================== statistics

def _ms(values) -> tuple[float, float | None]:
    """Mean and sample std (ddof = 1; None for one value; a non-finite seed is kept, not skipped)."""
    return numbers.mean_std(list(values), skip_missing=False)


def _welch_p(a, b, alternative: str = "two-sided") -> float | None:
    """Welch's t-test p of a vs b (None with fewer than two values on a side)."""
    a, b = np.asarray(list(a), float), np.asarray(list(b), float)
    if len(a) < 2 or len(b) < 2:
        return None
    if a.std(ddof=1) == 0 and b.std(ddof=1) == 0:  # no spread at all: the test is undefined
        diff = a.mean() - b.mean()
        hit = {"two-sided": diff != 0, "greater": diff > 0, "less": diff < 0}[alternative]
        return 0.0 if hit else 1.0
    with warnings.catch_warnings():  # near-identical seeds: scipy warns, the p-value is still right
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False, alternative=alternative).pvalue)


def _above_rate(acc: float, n: int, rate: float) -> bool:
    """Accuracy `acc` on `n` examples significantly above `rate` (one-sided binomial test)."""
    if not 0 < rate < 1:
        return acc > rate
    k = int(round(acc * n))
    return bool(stats.binomtest(k, n, rate, alternative="greater").pvalue < ALPHA)


def _same_order(ours: float, paper: float) -> bool:
    if ours <= 0 or paper <= 0:
        return False
    return abs(math.log10(ours / paper)) < HALF_DECADE


def _f(x) -> str:
    """A number as text, by the one rule of tables and prose (`uwm.numbers.fmt`)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return numbers.MISSING
    return numbers.fmt(x)


def _pm(values) -> str:
    return numbers.fmt_pm(*_ms(values))


def _seeds_text(seeds) -> str:
    seeds = sorted({s for s in seeds if s is not None}, key=lambda s: (str(type(s)), s))
    if not seeds:
        return ""
    return f"seed{'s' if len(seeds) > 1 else ''} {', '.join(str(s) for s in seeds)}"


def _cmp(P: Paper, pid: str, values, quantity: str | None = None) -> dict:
    """One paper-vs-ours comparison: the paper's entry and our per-seed values."""
    vals = list(values.values()) if isinstance(values, dict) else list(values)
    m, s = _ms(vals) if vals else (None, None)
    r = P.rows.get(pid, {})
    pm = r.get("mean", r.get("value"))
    return {"paper_id": pid, "quantity": quantity or r.get("quantity", pid), "paper": P.text(pid),
            "paper_mean": pm if isinstance(pm, (int, float)) else None,
            "ours_mean": m, "ours_std": s, "n_seeds": len(vals),
            "difference": (m - pm) if isinstance(pm, (int, float)) and m is not None else None,
            "values": vals}


def _verdict_all_some(n_ok: int, n: int) -> str:
    return REPRODUCED if n_ok == n and n > 0 else PARTLY if n_ok > 0 else NOT_REPRODUCED


# =============================================================================== the rules
# ----------------------------------------------------------------------------- 00 theorem

@_claim("theorem", "Theorem S1 (min over U(d) of ‖UρU† − σ‖² is the sorted-spectrum distance) and "
        "Corollary S2 (orbit-projected targets reach zero) hold numerically", "00_theorem_check",
        evidence=("theorem",), note="proved in Supplement S1; the paper reports no numerical check")
def _theorem(D: Data, P: Paper) -> Finding:
    """Reproduced when, for every matrix size d in the data, the best numerical minimum over U(d)
    equals the closed form within the experiment's tolerance (fixed in uwm/theorem.py before any
    run), no optimiser start or Haar-random unitary goes below it, the aligning U* attains it, and
    orbit-projected targets have zero mismatch. Partly when this holds for some d but not all.
    Not reproduced when it holds for no d."""
    tol = D.get("theorem", "config.tolerances")
    rows = D.rows("theorem")
    if not rows:
        raise Missing("theorem.json has no pair rows")
    need = ("d", "abs_err", "gap", "aligned_abs_err", "s2_closed_form", "s2_aligned_loss", "s2_numerical_min")
    if not all(all(k in r for k in need) for r in rows):
        raise Missing(f"theorem.json rows lack one of {', '.join(need)}")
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
            f"{_f(max(worst.values()))} (tolerance {_f(tol['numerical_abs'])})")
    failed = [str(d) for d, h in held.items() if not h]
    reason = "every d passes" if not failed else f"fails for d = {', '.join(failed)}"
    return Finding(_verdict_all_some(n_ok, len(held)), ours, reason,
                   {"held": {str(d): h for d, h in held.items()}, "max_abs_err": {str(d): v for d, v in worst.items()},
                    "n_pairs": len(rows)}, seeds)


# ----------------------------------------------------------------------------- 01 invariants

def _eps(dtype: str) -> float:
    return float(np.finfo(np.float32 if "64" in dtype and "128" not in dtype else np.float64).eps)


def _rounding_bound(D: Data, dtype: str) -> float:
    """n_steps · d · eps: each rollout step is a product of d × d matrices, whose entries carry up to
    d roundings each (the standard γ_d bound), and the errors of the steps add up."""
    n_steps = D.get("invariants", "config.n_steps")
    uwm = _dig(D.get("invariants"), "config.train.uwm") or {}
    d = uwm.get("d_sys", 0) * uwm.get("d_env", 0)
    if not isinstance(n_steps, int) or not d:
        raise Missing("invariants.json has no config.n_steps or config.train.uwm d_sys / d_env")
    return n_steps * d * _eps(dtype)


@_claim("invariants", "the unitary predictor preserves the joint-state spectrum, purity and entropy "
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
        ents = _all_or_none([_opt(r.get("max_entropy_drift"), "max_entropy_drift") for r in rs], "max_entropy_drift")
        ent = max(ents) if ents and ents[0] is not None else float("nan")
        bound = _rounding_bound(D, dtype)
        within &= drift <= bound
        numbers[dtype] = {"max_drift": drift, "rounding_bound": bound, "max_entropy_drift": ent}
        parts.append(f"{dtype}: max spectrum/purity drift {_f(drift)} (rounding bound {_f(bound)}), entropy {_f(ent)}")
    paper_bound = P.num("invariants.max_drift")
    below_paper = numbers["complex64"]["max_drift"] < paper_bound
    seeds = sorted({r.get("seed") for r in rows})
    verdict = NOT_REPRODUCED if not within else REPRODUCED if below_paper else PARTLY
    reason = ("drift exceeds n_steps × d × eps: not rounding" if not within else
              "within rounding and below the paper's float32 bound" if below_paper else
              "within rounding, but the complex64 drift is above the paper's float32 bound")
    return Finding(verdict, "; ".join(parts) + f" ({_seeds_text(seeds)})", reason, numbers, seeds,
                   [_cmp(P, "invariants.max_drift", [numbers["complex64"]["max_drift"]], "max drift, complex64")])


@_claim("reduced-state", "the exact guarantee is joint-state only: under the same rollout the reduced "
        "state Tr_env ρ is not conserved", "01_invariants", evidence=("invariants",),
        note="§3 and claim ladder rung 3: partial trace is not unitary; no number given")
def _reduced_state(D: Data, P: Paper) -> Finding:
    """Reproduced when, on every seed, the reduced state's purity moves by more than the rounding
    bound (n_steps × d × machine epsilon) during the rollout while the joint spectrum stays within
    it. Partly when this holds on some seeds. Not reproduced when the reduced purity is conserved
    too (then the guarantee would transfer)."""
    rows = [r for r in D.rows("invariants") if isinstance(_dig(r, "per_step.reduced_purity"), list)]
    if not rows:
        raise Missing("invariants.json rows have no `per_step.reduced_purity`")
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
    ours = f"largest change of the reduced purity {_pm(moves.values())} ({_seeds_text(best)})"
    return Finding(_verdict_all_some(ok, len(best)), ours,
                   f"reduced state moves beyond rounding with the joint state within it on {ok} of {len(best)} seeds",
                   {"reduced_purity_change": moves}, sorted(best))


# ----------------------------------------------------------------------------- 02 collapse

def _collapsed(r: dict, r2_min: float, rank_min: float) -> bool:
    return r["probe_r2"] < r2_min or r["effective_rank"] < rank_min


@_claim("collapse-rule", "under the paper's failure rule UWM-JEPA and LSTM-JEPA do not collapse and "
        "sit above the GRU, orthogonal-RNN and MLP encoders", "02_collapse", evidence=("collapse",),
        paper=(("rule:", "collapse.r2_threshold"), ("or", "collapse.rank_threshold")),
        note="Fig. S2: UWM and LSTM both non-collapsed and high-probe, GRU fails by rank, MLP by probe")
def _collapse_rule(D: Data, P: Paper) -> Finding:
    """Applies the paper's rule (collapsed when probe R² or effective rank is below the paper's
    thresholds) to every seed. Reproduced when no UWM and no LSTM seed collapses and both models'
    mean R² exceed the mean of each weaker encoder (GRU, orthogonal RNN, MLP). Partly when no UWM
    seed collapses but the rest does not hold. Not reproduced when a UWM seed collapses."""
    r2_min, rank_min = P.num("collapse.r2_threshold"), P.num("collapse.rank_threshold")
    rows = [r for r in D.rows("collapse") if "probe_r2" in r and "effective_rank" in r and "model" in r]
    models = {}
    for r in rows:
        models.setdefault(r["model"], []).append(r)
    if "uwm" not in models or "lstm" not in models:
        raise Missing("collapse.json has no UWM or no LSTM rows with probe_r2 and effective_rank")
    n_coll = {m: sum(_collapsed(r, r2_min, rank_min) for r in rs) for m, rs in models.items()}
    mean = {m: _ms(r["probe_r2"] for r in rs)[0] for m, rs in models.items()}
    weaker = [m for m in ("gru", "ortho", "mlp") if m in models]
    top = bool(weaker) and min(mean["uwm"], mean["lstm"]) > max(mean[m] for m in weaker)
    parts = [f"{m} R² {_pm(r['probe_r2'] for r in rs)}, rank {_f(_ms(r['effective_rank'] for r in rs)[0])}, "
             f"{n_coll[m]}/{len(rs)} collapsed" for m, rs in models.items()]
    seeds = sorted({r.get("seed") for r in rows})
    if n_coll["uwm"]:
        verdict, reason = NOT_REPRODUCED, f"{n_coll['uwm']} UWM seed(s) collapse"
    elif n_coll["lstm"] == 0 and top:
        verdict, reason = REPRODUCED, "no UWM/LSTM seed collapses; both above " + ", ".join(weaker)
    else:
        verdict = PARTLY
        reason = "; ".join(x for x in [f"{n_coll['lstm']} LSTM seed(s) collapse" if n_coll["lstm"] else "",
                                       "" if top else "UWM/LSTM not above every weaker encoder"
                                       + ("" if weaker else " (none in the data)")] if x)
    return Finding(verdict, "; ".join(parts) + f" ({_seeds_text(seeds)})", reason,
                   {"mean_r2": mean, "collapsed": n_coll}, seeds)


@_claim("anti-collapse", "UWM-JEPA stays non-collapsed under all six anti-collapse protocols", "02_collapse",
        evidence=("collapse",),
        paper=tuple((reg, f"anti_collapse.{reg}") for reg in
                    ("none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow", "ema_logdet")))
def _anti_collapse(D: Data, P: Paper) -> Finding:
    """Applies the paper's collapse rule to every seed of every protocol of Table S1. Reproduced
    when no run collapses and every protocol of the paper is in the data. Partly when some runs
    collapse but no protocol collapses on every seed, or a protocol is absent. Not reproduced when
    some protocol collapses on every seed."""
    r2_min, rank_min = P.num("collapse.r2_threshold"), P.num("collapse.rank_threshold")
    rows = [r for r in D.rows("collapse", "sweep") if "probe_r2" in r and "effective_rank" in r and "regulariser" in r]
    if not rows:
        raise Missing("collapse.json has no `sweep` rows with probe_r2 and effective_rank")
    by = {}
    for r in rows:
        by.setdefault(r["regulariser"], []).append(r)
    wanted = [pid.split(".", 1)[1] for _, pid in REGISTRY["anti-collapse"].paper]
    absent = [w for w in wanted if w not in by]
    coll = {g: sum(_collapsed(r, r2_min, rank_min) for r in rs) for g, rs in by.items()}
    all_coll = [g for g, rs in by.items() if coll[g] == len(rs)]
    total = sum(coll.values())
    if all_coll:
        verdict, reason = NOT_REPRODUCED, f"{', '.join(all_coll)} collapse(s) on every seed"
    elif total == 0 and not absent:
        verdict, reason = REPRODUCED, "no run collapses"
    else:
        verdict = PARTLY
        reason = "; ".join(x for x in [f"{total} run(s) collapse" if total else "",
                                       f"absent: {', '.join(absent)}" if absent else ""] if x)
    ours = "; ".join(f"{g} {_pm(r['probe_r2'] for r in rs)} ({coll[g]}/{len(rs)} collapsed)" for g, rs in by.items())
    seeds = sorted({r.get("seed") for r in rows})
    comparison = [_cmp(P, f"anti_collapse.{g}", [r["probe_r2"] for r in by[g]]) for g in wanted if g in by]
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason,
                   {"collapsed": coll, "mean_r2": {g: _ms(r["probe_r2"] for r in rs)[0] for g, rs in by.items()}},
                   seeds, comparison)


# ----------------------------------------------------------------------------- 03 context probe

@_claim("context-probe", "on the held-out context probe UWM-JEPA ties LSTM-JEPA, both far above the "
        "orthogonal RNN, GRU and MLP", "03_context_probe", evidence=("context_probe",),
        paper=(("UWM", "context_probe.uwm"), ("LSTM", "context_probe.lstm"), ("Welch", "context_probe.welch_p"),
               ("Ortho-RNN", "context_probe.ortho"), ("GRU", "context_probe.gru"), ("MLP", "context_probe.mlp")))
def _context_probe(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM and LSTM do not differ significantly (Welch's t-test on the per-seed R²,
    recomputed here, p ≥ 0.05) and both means exceed the mean of each weaker encoder (orthogonal
    RNN, GRU, MLP). Partly when only one of the two holds. Not reproduced when neither holds."""
    rows = [r for r in D.rows("context_probe") if "probe_r2" in r and "model" in r]
    by = {}
    for r in rows:
        by.setdefault(r["model"], {})[r.get("seed")] = float(r["probe_r2"])
    if "uwm" not in by or "lstm" not in by:
        raise Missing("context_probe.json has no UWM or no LSTM rows with probe_r2")
    p = _welch_p(by["uwm"].values(), by["lstm"].values())
    if p is None:
        raise Missing("context_probe.json has fewer than two seeds per model: no Welch test")
    tie = p >= ALPHA
    weaker = [m for m in ("ortho", "gru", "mlp") if m in by]
    mean = {m: _ms(v.values())[0] for m, v in by.items()}
    top = bool(weaker) and min(mean["uwm"], mean["lstm"]) > max(mean[m] for m in weaker)
    verdict = REPRODUCED if tie and top else PARTLY if tie or top else NOT_REPRODUCED
    better = "UWM" if mean["uwm"] > mean["lstm"] else "LSTM"
    reason = "; ".join([f"tie (p = {_f(p)})" if tie else f"{better} significantly higher (p = {_f(p)})",
                        "both above " + ", ".join(weaker) if top else "not both above every weaker encoder"])
    ours = "; ".join(f"{m} {_pm(v.values())}" for m, v in by.items()) + f"; Welch p = {_f(p)}"
    seeds = sorted(set(by["uwm"]) | set(by["lstm"]))
    comparison = [_cmp(P, f"context_probe.{m}", by[m]) for m in ("uwm", "lstm", "ortho", "gru", "mlp") if m in by]
    comparison.append({**_cmp(P, "context_probe.welch_p", [p]), "n_seeds": len(seeds)})
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason,
                   {"mean_r2": mean, "welch_p": p}, seeds, comparison)


# ----------------------------------------------------------------------------- 04 blind rollout

def _blind(D: Data, key: str) -> dict:
    """{model: {horizon (str): {seed: value}}} of a per-horizon dict in blind_rollout rows."""
    out = {}
    for r in D.rows("blind_rollout"):
        d = r.get(key)
        if "model" not in r or not isinstance(d, dict):
            continue
        for k, v in d.items():
            out.setdefault(r["model"], {}).setdefault(str(k), {})[r.get("seed")] = _value(v, f"`{key}.{k}`")
    return out


@_claim("delta-r2", "under blind rollout UWM-JEPA loses less probe R² than the matched LSTM-JEPA at the "
        "short horizons k = 1 and k = 3", "04_blind_rollout", evidence=("blind_rollout",),
        paper=(("UWM k=1", "delta_r2.uwm.k1"), ("k=3", "delta_r2.uwm.k3"), ("LSTM k=1", "delta_r2.lstm.k1"),
               ("k=3", "delta_r2.lstm.k3"), ("abstract: UWM loses", "abstract.delta_r2.uwm_bound")))
def _delta_r2(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM's mean ΔR² (teacher − blind) is below the plain-MLP LSTM-JEPA's at both
    k = 1 and k = 3 (Table 3's headline), below the paper's bound ("fewer than ten points") at both,
    and below the residual-MLP LSTM-JEPA's where that variant is in the data. Partly when UWM is
    below the plain LSTM at both horizons but the rest fails. Not reproduced when the plain LSTM
    loses as little as UWM or less at k = 1 or at k = 3."""
    dr = _blind(D, "delta_r2")
    if "uwm" not in dr or "lstm_mlp" not in dr:
        raise Missing("blind_rollout.json has no `delta_r2` rows for uwm and lstm_mlp")
    ks = [str(P.row(pid).get("horizon")) for pid in ("delta_r2.uwm.k1", "delta_r2.uwm.k3")]
    for m in ("uwm", "lstm_mlp"):
        if not all(k in dr[m] for k in ks):
            raise Missing(f"blind_rollout.json has no ΔR² of {m} at k = {', '.join(ks)}")
    mean = {m: {k: _ms(v.values())[0] for k, v in h.items()} for m, h in dr.items()}
    main = all(mean["uwm"][k] < mean["lstm_mlp"][k] for k in ks)
    bound = P.num("abstract.delta_r2.uwm_bound")
    small = all(mean["uwm"][k] < bound for k in ks)
    resid = "lstm_residual" in mean and all(k in mean["lstm_residual"] for k in ks)
    below_resid = all(mean["uwm"][k] < mean["lstm_residual"][k] for k in ks) if resid else True
    if not main:
        verdict = NOT_REPRODUCED
        worse = [k for k in ks if mean["uwm"][k] >= mean["lstm_mlp"][k]]
        reason = "plain LSTM loses as little or less at k = " + ", ".join(worse)
    else:
        verdict = REPRODUCED if small and below_resid else PARTLY
        reason = "; ".join(["UWM below plain LSTM at k = " + ", ".join(ks),
                            "below the paper's bound" if small else "not below the paper's bound",
                            ("below residual LSTM" if below_resid else "not below residual LSTM") if resid
                            else "residual LSTM not in the data"])
    ours = "; ".join(f"{m} " + ", ".join(f"k={k} {_pm(dr[m][k].values())}" for k in sorted(dr[m], key=int))
                     for m in dr)
    seeds = sorted({s for h in dr.values() for v in h.values() for s in v})
    comparison = [_cmp(P, f"delta_r2.{pm}.k{k}", dr[m][str(k)]) for pm, m in (("uwm", "uwm"), ("lstm", "lstm_mlp"))
                  for k in sorted((int(x) for x in dr[m]), key=int) if f"delta_r2.{pm}.k{k}" in P.rows]
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason, {"mean_delta_r2": mean}, seeds, comparison)


@_claim("retrieval", "UWM-JEPA's predicted latents retrieve the right future target better than LSTM-JEPA "
        "with plain and residual MLP predictors at every retrieval horizon", "04_blind_rollout",
        evidence=("blind_rollout",), paper=(("horizons", "setup.retrieval_horizons"),),
        note="Fig. 3A only (no values stated): UWM far above both LSTM-JEPA variants")
def _retrieval(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM's mean top-1 retrieval exceeds both LSTM-JEPA variants' at every
    retrieval horizon in the data and exceeds its own no-predictor baseline at every horizon.
    Partly when UWM beats both LSTM variants at half the horizons or more but not all of this
    holds. Not reproduced when it beats them at fewer than half the horizons."""
    ret, base = _blind(D, "retrieval"), _blind(D, "retrieval_no_predictor")
    lstms = [m for m in ("lstm_mlp", "lstm_residual") if m in ret]
    if "uwm" not in ret or not lstms:
        raise Missing("blind_rollout.json has no `retrieval` rows for uwm and an LSTM variant")
    ks = sorted(ret["uwm"], key=int)
    mean = {m: {k: _ms(v.values())[0] for k, v in h.items()} for m, h in ret.items()}
    wins = [k for k in ks if all(k in mean[m] and mean["uwm"][k] > mean[m][k] for m in lstms)]
    bmean = {k: _ms(v.values())[0] for k, v in base.get("uwm", {}).items()}
    beats_base = bool(bmean) and all(k in bmean and mean["uwm"][k] > bmean[k] for k in ks)
    if len(wins) == len(ks) and beats_base and len(lstms) == 2:
        verdict = REPRODUCED
    elif 2 * len(wins) >= len(ks):
        verdict = PARTLY
    else:
        verdict = NOT_REPRODUCED
    reason = "; ".join(x for x in [
        f"UWM above {' and '.join(lstms)} at {len(wins)} of {len(ks)} horizons",
        "above its no-predictor baseline" if beats_base else "not above its no-predictor baseline at every k",
        "" if len(lstms) == 2 else "one LSTM variant absent"] if x)
    ours = "; ".join(f"{m} " + ", ".join(f"k={k} {_pm(ret[m][k].values())}" for k in sorted(ret[m], key=int))
                     for m in ret)
    if bmean:
        ours += "; UWM no predictor " + ", ".join(f"k={k} {_f(bmean[k])}" for k in sorted(bmean, key=int))
    seeds = sorted({s for h in ret.values() for v in h.values() for s in v})
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason,
                   {"mean_retrieval": mean, "no_predictor": bmean}, seeds)


@_claim("long-horizon", "reduced-state retention is limited at long horizons: UWM-JEPA's blind probe "
        "degrades well beyond the trained horizon", "04_blind_rollout", evidence=("blind_rollout",),
        paper=(("UWM ΔR² k=1", "delta_r2.uwm.k1"), ("k=20", "delta_r2.uwm.k20")))
def _long_horizon(D: Data, P: Paper) -> Finding:
    """Reproduced when, for UWM, the mean ΔR² at the longest horizon in the data exceeds the mean
    ΔR² at k = 1 and the mean blind R² at the longest horizon is below the mean blind R² at k = 1.
    Partly when only one of the two holds. Not reproduced when neither holds (retention does not
    degrade)."""
    dr, blind = _blind(D, "delta_r2").get("uwm"), _blind(D, "blind_r2").get("uwm")
    if not dr or not blind:
        raise Missing("blind_rollout.json has no `delta_r2` / `blind_r2` rows for uwm")
    k0 = str(P.row("delta_r2.uwm.k1").get("horizon"))
    kmax = max(dr, key=int)
    if k0 not in dr or k0 not in blind or kmax not in blind or kmax == k0:
        raise Missing(f"blind_rollout.json lacks UWM horizons k = {k0} and a longer one")
    grows = _ms(dr[kmax].values())[0] > _ms(dr[k0].values())[0]
    falls = _ms(blind[kmax].values())[0] < _ms(blind[k0].values())[0]
    verdict = REPRODUCED if grows and falls else PARTLY if grows or falls else NOT_REPRODUCED
    ours = (f"UWM ΔR² k={k0} {_pm(dr[k0].values())}, k={kmax} {_pm(dr[kmax].values())}; "
            f"blind R² k={k0} {_pm(blind[k0].values())}, k={kmax} {_pm(blind[kmax].values())}")
    reason = (f"ΔR² {'grows' if grows else 'does not grow'}, blind R² {'falls' if falls else 'does not fall'} "
              f"from k = {k0} to {kmax}")
    seeds = sorted(dr[kmax])
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason, {}, seeds,
                   [_cmp(P, f"delta_r2.uwm.k{kmax}", dr[kmax])] if f"delta_r2.uwm.k{kmax}" in P.rows else [])


# ----------------------------------------------------------------------------- 05 action binding

def _ratios(D: Data) -> dict:
    """{protocol: {seed: ‖H1‖/‖H0‖}} of the UWM rows of action_binding.json."""
    out = {}
    for r in D.rows("action_binding"):
        v = r.get("h1_h0_ratio")
        if r.get("model", "uwm") == "uwm" and "protocol" in r:
            out.setdefault(str(r["protocol"]), {})[r.get("seed")] = _value(v, f"h1_h0_ratio of {r['protocol']}")
    return out


@_claim("action-term", "counterfactual targets give an action term ‖H1‖/‖H0‖ comparable to the base "
        "dynamics and larger than under teacher forcing", "05_action_binding", evidence=("action_binding",),
        paper=(("counterfactual", "h1h0.counterfactual"), ("teacher-forced", "h1h0.teacher")))
def _action_term(D: Data, P: Paper) -> Finding:
    """Reproduced when the counterfactual-target ratio ‖H1‖/‖H0‖ is significantly above the
    teacher-forced one (one-sided Welch, p < 0.05) and of the paper's order of magnitude (within
    half a decade of the paper's counterfactual value, i.e. comparable to ‖H0‖). Partly when only
    one of the two holds. Not reproduced when neither holds."""
    rat = _ratios(D)
    if "counterfactual" not in rat or "teacher" not in rat:
        raise Missing("action_binding.json has no UWM rows with protocol counterfactual and teacher")
    cf, tf = rat["counterfactual"], rat["teacher"]
    p = _welch_p(cf.values(), tf.values(), "greater")
    above = p is not None and p < ALPHA
    order = _same_order(_ms(cf.values())[0], P.num("h1h0.counterfactual"))
    verdict = REPRODUCED if above and order else PARTLY if above or order else NOT_REPRODUCED
    reason = "; ".join([f"counterfactual {'significantly' if above else 'not significantly'} above teacher-forced"
                        f" (p = {_f(p)})", "of the paper's order" if order else "not of the paper's order"])
    ours = f"counterfactual {_pm(cf.values())}; teacher-forced {_pm(tf.values())}; one-sided Welch p = {_f(p)}"
    seeds = sorted(set(cf) | set(tf))
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason,
                   {"counterfactual": _ms(cf.values())[0], "teacher": _ms(tf.values())[0], "welch_p": p}, seeds,
                   [_cmp(P, "h1h0.counterfactual", cf), _cmp(P, "h1h0.teacher", tf)])


@_claim("teacher-forced-inert", "teacher-forced training leaves the action term inert (‖H1‖/‖H0‖ near zero)",
        "05_action_binding", evidence=("action_binding",),
        paper=(("teacher-forced", "h1h0.teacher"), ("counterfactual", "h1h0.counterfactual")))
def _teacher_inert(D: Data, P: Paper) -> Finding:
    """Reproduced when the faithful teacher-forced protocol ("teacher") ends with a mean
    ‖H1‖/‖H0‖ at most a tenth of the counterfactual mean (an order of magnitude below) and
    significantly below it (one-sided Welch, p < 0.05). Partly when the faithful protocol is an
    order of magnitude below without significance, or only another teacher-forced variant (a
    protocol named teacher_*) is an order of magnitude below. Not reproduced when no teacher-forced
    protocol is."""
    rat = _ratios(D)
    if "counterfactual" not in rat or "teacher" not in rat:
        raise Missing("action_binding.json has no UWM rows with protocol counterfactual and teacher")
    cf = _ms(rat["counterfactual"].values())[0]
    teach = {k: v for k, v in rat.items() if k == "teacher" or k.startswith("teacher")}
    inert = {k: _ms(v.values())[0] <= cf / ORDER for k, v in teach.items()}
    p = _welch_p(rat["teacher"].values(), rat["counterfactual"].values(), "less")
    sig = p is not None and p < ALPHA
    if inert["teacher"] and sig:
        verdict, reason = REPRODUCED, f"faithful teacher-forced ≤ a tenth of counterfactual (p = {_f(p)})"
    elif inert["teacher"] or any(inert.values()):
        verdict = PARTLY
        reason = ("faithful teacher-forced an order below, not significantly" if inert["teacher"] else
                  "only variant(s) " + ", ".join(k for k, v in inert.items() if v) + " an order below")
    else:
        verdict, reason = NOT_REPRODUCED, "no teacher-forced protocol is an order of magnitude below counterfactual"
    ours = "; ".join(f"{k} {_pm(v.values())}" for k, v in rat.items())
    others = [k for k in rat if k not in teach and k != "counterfactual"]
    if others:
        reason += f" (protocols not judged: {', '.join(others)})"
    seeds = sorted({s for v in rat.values() for s in v})
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason,
                   {k: _ms(v.values())[0] for k, v in rat.items()}, seeds,
                   [_cmp(P, "h1h0.teacher", rat["teacher"])])


@_claim("commutator", "H0 and H1 of the counterfactual-trained predictor do not commute", "05_action_binding",
        evidence=("action_binding",), paper=(("‖[H0,H1]‖/(‖H0‖‖H1‖)", "commutator"),))
def _commutator(D: Data, P: Paper) -> Finding:
    """Reproduced when the mean commutator ratio ‖[H0,H1]‖/(‖H0‖‖H1‖) of the counterfactual-trained
    UWM is of the paper's order of magnitude (within half a decade). Partly when it is below that
    but above a tenth of the paper's value (clearly non-zero). Not reproduced when it is at most a
    tenth of the paper's value (H0 and H1 effectively commute)."""
    rows = D.rows("action_binding", protocol="counterfactual")
    vals = _per_seed([r for r in rows if r.get("model", "uwm") == "uwm"], "commutator_ratio", "counterfactual UWM rows")
    m, paper = _ms(vals.values())[0], P.num("commutator")
    verdict = REPRODUCED if _same_order(m, paper) else PARTLY if m > paper / ORDER else NOT_REPRODUCED
    reason = {REPRODUCED: "of the paper's order", PARTLY: "non-zero but below the paper's order",
              NOT_REPRODUCED: "at most a tenth of the paper's value"}[verdict]
    return Finding(verdict, f"{_pm(vals.values())} ({_seeds_text(vals)})", reason, {"mean": m}, sorted(vals),
                   [_cmp(P, "commutator", vals)])


@_claim("action-controls", "correct actions give the smallest HS distance to the counterfactual target; "
        "wrong, shuffled and negated actions increase it", "05_action_binding", evidence=("action_binding",),
        paper=tuple((k, f"hs.{k}") for k in ("correct", "reversed", "base", "wrong", "shuffled", "negated")))
def _action_controls(D: Data, P: Paper) -> Finding:
    """On UWM-JEPA-CF's action-control battery: reproduced when the mean HS distance under correct
    actions is below the mean under every other condition of Table 1 (reversed, base dynamics,
    wrong, shuffled, negated) and, on every seed, below wrong, shuffled and negated. Partly when
    correct is below wrong, shuffled and negated in the mean only. Not reproduced when it is not
    below all three in the mean."""
    rows = [r for r in D.rows("action_binding", "battery") if isinstance(r.get("hs_distance"), dict)]
    rows = [r for r in rows if r.get("model") == "uwm_cf"] or [r for r in rows if "cf" in str(r.get("model", ""))]
    if not rows:
        raise Missing("action_binding.json has no `battery` rows of uwm_cf with hs_distance")
    keys = {}
    for pk in ("correct", "reversed", "base", "wrong", "shuffled", "negated"):
        k = _first_key(rows[0]["hs_distance"], SHUFFLED if pk == "shuffled" else (pk,))
        if k is not None:
            keys[pk] = k
    if "correct" not in keys or not all(k in keys for k in ("wrong", "shuffled", "negated")):
        raise Missing("action_binding.json battery lacks correct / wrong / shuffled / negated")
    vals = {pk: _per_seed(rows, f"hs_distance.{k}", f"battery condition {k}") for pk, k in keys.items()}
    mean = {pk: _ms(v.values())[0] for pk, v in vals.items()}
    strong = ("wrong", "shuffled", "negated")
    main = all(mean["correct"] < mean[k] for k in strong)
    smallest = (all(mean["correct"] < mean[k] for k in keys if k != "correct")
                and all(k in keys for k in ("reversed", "base")))
    per_seed = all(vals["correct"][s] < vals[k][s] for k in strong for s in vals["correct"] if s in vals[k])
    verdict = NOT_REPRODUCED if not main else REPRODUCED if smallest and per_seed else PARTLY
    reason = ("correct not below " + ", ".join(k for k in strong if mean["correct"] >= mean[k]) if not main else
              "; ".join(["correct below wrong, shuffled, negated",
                         "smallest of all conditions" if smallest else "not below reversed/base (or absent)",
                         "on every seed" if per_seed else "not on every seed"]))
    ours = ", ".join(f"{pk} {_pm(v.values())}" for pk, v in vals.items())
    extra = [k for k in rows[0]["hs_distance"] if k not in keys.values()]
    if extra:
        ours += "; also " + ", ".join(f"{k} {_pm(_per_seed(rows, f'hs_distance.{k}', k).values())}" for k in extra)
    seeds = sorted(vals["correct"])
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason, {"mean": mean}, seeds,
                   [_cmp(P, f"hs.{pk}", v) for pk, v in vals.items()])


def _indicator_rows(D: Data, name: str, key: str, model: str | None = None, **match) -> list[dict]:
    rows = [r for r in D.rows(name, key, **match) if isinstance(r.get("conditions"), dict)]
    return [r for r in rows if model is None or r.get("model") == model]


def _acc(r: dict, paper_key: str):
    """Accuracy of a paper condition (correct / none / shuffled / wrong) in an indicator row."""
    keys = {"shuffled": SHUFFLED, "none": ("none", "no_action")}.get(paper_key, (paper_key,))
    k = _first_key(r["conditions"], keys)
    v = _dig(r["conditions"].get(k, {}), "accuracy") if k else None
    return _opt(v, f"accuracy of condition {k}")


def _n_eval(r: dict, D: Data, name: str) -> int:
    n = r.get("n_eval")
    if not isinstance(n, int):
        n = _dig(D.get(name), "config.n_eval")
    if not isinstance(n, int):
        counts = r.get("class_counts")
        n = sum(counts) if isinstance(counts, list) else None
    if not isinstance(n, int) or n <= 0:
        raise Missing(f"{name}.json gives no evaluation-set size (n_eval) for the indicator")
    return n


def _majority(r: dict, name: str) -> float:
    m = r.get("majority_accuracy")
    if not isinstance(m, (int, float)):
        counts = r.get("class_counts")
        if isinstance(counts, list) and sum(counts):
            return max(counts) / sum(counts)
        raise Missing(f"{name}.json indicator rows have no majority_accuracy / class_counts")
    return float(m)


def _conditions_text(rows: list[dict]) -> tuple[str, dict]:
    vals = {}
    for pk in ("correct", "none", "shuffled", "wrong"):
        v = {r.get("seed"): _acc(r, pk) for r in rows if _acc(r, pk) is not None}
        if v:
            vals[pk] = v
    text = ", ".join(f"{'no-action' if pk == 'none' else pk} {_pm(v.values())}" for pk, v in vals.items())
    return text, vals


@_claim("indicator-uwm-cf", "UWM-JEPA-CF solves the hidden-velocity indicator above chance and degrades as "
        "actions are perturbed (correct > no-action > shuffled > wrong)", "05_action_binding",
        evidence=("action_binding",),
        paper=tuple((k, f"indicator.uwm_cf.{k}") for k in ("correct", "none", "shuffled", "wrong")))
def _indicator_uwm(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM-JEPA-CF's blind-rollout accuracy with correct actions is significantly
    above the majority-class rate on every seed (one-sided binomial test), above its wrong-action
    accuracy on every seed, and the means keep the paper's order correct > no-action > shuffled >
    wrong. Partly when it is above the majority rate on some seeds, or on all without the action
    ordering. Not reproduced when it is above the majority rate on no seed."""
    rows = _indicator_rows(D, "action_binding", "indicator", "uwm_cf")
    rows = [r for r in rows if _acc(r, "correct") is not None]
    if not rows:
        raise Missing("action_binding.json has no `indicator` rows of uwm_cf with a correct-action accuracy")
    above = [_above_rate(_acc(r, "correct"), _n_eval(r, D, "action_binding"), _majority(r, "action_binding"))
             for r in rows]
    text, vals = _conditions_text(rows)
    sens = "wrong" in vals and all(vals["correct"][s] > vals["wrong"][s] for s in vals["correct"] if s in vals["wrong"])
    order_keys = [k for k in ("correct", "none", "shuffled", "wrong") if k in vals]
    means = [_ms(vals[k].values())[0] for k in order_keys]
    ordered = len(order_keys) == 4 and all(a > b for a, b in zip(means, means[1:]))
    if not any(above):
        verdict = NOT_REPRODUCED
    elif all(above) and sens and ordered:
        verdict = REPRODUCED
    else:
        verdict = PARTLY
    reason = "; ".join([f"above the majority rate on {sum(above)} of {len(above)} seeds",
                        "correct > wrong on every seed" if sens else "correct not above wrong on every seed",
                        "order correct > no-action > shuffled > wrong" if ordered else "not in the paper's order"])
    majority = _pm(_majority(r, "action_binding") for r in rows)
    seeds = sorted(vals["correct"])
    return Finding(verdict, f"{text}; majority rate {majority} ({_seeds_text(seeds)})", reason,
                   {k: _ms(v.values())[0] for k, v in vals.items()}, seeds,
                   [_cmp(P, f"indicator.uwm_cf.{k}", v) for k, v in vals.items()])


def _one_class(r: dict) -> bool | None:
    counts = [c.get("predicted_counts") for c in r["conditions"].values() if isinstance(c, dict)]
    if not counts or not all(isinstance(c, list) for c in counts):
        return None
    return all(min(c) == 0 for c in counts)


@_claim("indicator-lstm-cf", "the parameter-matched LSTM-JEPA-CF stays at majority-class accuracy under every "
        "action condition, below UWM-JEPA-CF", "05_action_binding", evidence=("action_binding",),
        paper=(("every condition", "indicator.lstm_cf.correct"), ("class counts", "indicator.class0"),
               ("/", "indicator.class1"), ("predicted as class 0:", "indicator.lstm_cf.predicted_class0")))
def _indicator_lstm(D: Data, P: Paper) -> Finding:
    """A seed of LSTM-JEPA-CF "fails" when no action condition's accuracy is significantly above its
    majority-class rate (one-sided binomial test). Reproduced when every seed fails with all its
    predictions in one class under every condition, and UWM-JEPA-CF's mean correct-action accuracy
    is above LSTM-JEPA-CF's. Partly when UWM-JEPA-CF is above and some seeds fail, or all fail
    without the one-class collapse. Not reproduced when no seed fails or UWM-JEPA-CF is not above."""
    rows = [r for r in _indicator_rows(D, "action_binding", "indicator", "lstm_cf") if _acc(r, "correct") is not None]
    uwm = [r for r in _indicator_rows(D, "action_binding", "indicator", "uwm_cf") if _acc(r, "correct") is not None]
    if not rows or not uwm:
        raise Missing("action_binding.json has no `indicator` rows of lstm_cf and uwm_cf")
    fails = []
    for r in rows:
        n, rate = _n_eval(r, D, "action_binding"), _majority(r, "action_binding")
        accs = [_acc(r, pk) for pk in ("correct", "none", "shuffled", "wrong") if _acc(r, pk) is not None]
        fails.append(not any(_above_rate(a, n, rate) for a in accs))
    one = [_one_class(r) for r in rows]
    sep = _ms(_acc(r, "correct") for r in uwm)[0] > _ms(_acc(r, "correct") for r in rows)[0]
    if not any(fails) or not sep:
        verdict = NOT_REPRODUCED
    elif all(fails) and all(o is True for o in one):
        verdict = REPRODUCED
    else:
        verdict = PARTLY
    reason = "; ".join([f"fails on {sum(fails)} of {len(fails)} seeds",
                        "one-class on every seed" if all(o is True for o in one) else
                        "one-class unknown (no predicted_counts)" if any(o is None for o in one) else
                        f"one-class on {sum(bool(o) for o in one)} of {len(one)} seeds",
                        "UWM-CF above" if sep else "UWM-CF not above"])
    text, vals = _conditions_text(rows)
    majority = _pm(_majority(r, "action_binding") for r in rows)
    counts = [r.get("class_counts") for r in rows if isinstance(r.get("class_counts"), list)]
    cc = f"; class counts {counts[0][0]}/{counts[0][1]}" if counts and len(counts[0]) == 2 else ""
    seeds = sorted(vals["correct"])
    return Finding(verdict, f"{text}; majority rate {majority}{cc} ({_seeds_text(seeds)})", reason,
                   {k: _ms(v.values())[0] for k, v in vals.items()}, seeds,
                   [_cmp(P, f"indicator.lstm_cf.{k}", v) for k, v in vals.items()])


# ----------------------------------------------------------------------------- 06 ablations

@_claim("lstm-cf-tuning", "no LSTM-CF configuration (hidden size, learning rate) yields a stable "
        "action-sensitive blind rollout, even where its target latents are decodable", "06_ablations",
        evidence=("ablations",), paper=(("blind correct", "lstm_cf_tuning.blind_correct_range"),
                                        ("h=63 target", "lstm_cf_tuning.h63.target")))
def _lstm_tuning(D: Data, P: Paper) -> Finding:
    """A configuration "solves" the task blind when, on every seed, its correct-action accuracy is
    significantly above the majority-class rate (one-sided binomial test) and above its wrong-action
    accuracy. Reproduced when no configuration solves it, some configuration has target-latent
    accuracy significantly above the majority rate on every seed while its blind correct-action
    accuracy is not on most seeds (the paper's h = 63 pattern), and every configuration of Table S2
    is in the data. Partly when no configuration solves it but the rest fails. Not reproduced when
    some configuration solves it."""
    rows = [r for r in _indicator_rows(D, "ablations", "rows") if "hidden" in r and _acc(r, "correct") is not None]
    if not rows:
        raise Missing("ablations.json has no tuning `rows` with hidden and conditions")
    by = {}
    for r in rows:
        by.setdefault((r["hidden"], r.get("lr")), []).append(r)
    solves, pattern, parts = [], [], []
    for (h, lr), rs in sorted(by.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
        n = [_n_eval(r, D, "ablations") for r in rs]
        rate = [_majority(r, "ablations") for r in rs]
        blind_ok = [_above_rate(_acc(r, "correct"), ni, ri) for r, ni, ri in zip(rs, n, rate)]
        sens = [_acc(r, "wrong") is not None and _acc(r, "correct") > _acc(r, "wrong") for r in rs]
        tgt = _all_or_none([_opt(_dig(r, "target.accuracy"), "target.accuracy") for r in rs], "target.accuracy")
        tgt_ok = [isinstance(t, (int, float)) and _above_rate(t, ni, ri) for t, ni, ri in zip(tgt, n, rate)]
        if all(b and s for b, s in zip(blind_ok, sens)):
            solves.append(f"h={h}")
        if all(tgt_ok) and 2 * sum(blind_ok) < len(rs):
            pattern.append(f"h={h}")
        tgt_num = [t for t in tgt if isinstance(t, (int, float))]
        tgt_text = _pm(tgt_num) if tgt_num else "—"
        parts.append(f"h={h}, lr {lr}: target {tgt_text}, correct {_pm(_acc(r, 'correct') for r in rs)}")
    wanted = {(P.row(pid).get("hidden"), P.row(pid).get("lr")) for pid in P.rows
              if pid.startswith("lstm_cf_tuning.h") and pid.endswith(".target")}
    have = {(h, lr) for h, lr in by}
    absent = [f"h={h}" for h, lr in sorted(wanted) if not any(h == h2 and lr2 is not None and math.isclose(lr, lr2)
                                                              for h2, lr2 in have)]
    if solves:
        verdict, reason = NOT_REPRODUCED, f"{', '.join(solves)} solve(s) the task blind"
    else:
        verdict = REPRODUCED if pattern and not absent else PARTLY
        reason = "; ".join(x for x in ["no configuration solves the task blind",
                                       f"target decodable, blind not: {', '.join(pattern)}" if pattern else
                                       "no configuration shows target decodable / blind failing",
                                       f"absent: {', '.join(absent)}" if absent else ""] if x)
    seeds = sorted({r.get("seed") for r in rows})
    comparison = []
    for (h, lr), rs in by.items():
        for col in ("target", "correct", "wrong", "none", "shuffled"):
            pid = f"lstm_cf_tuning.h{h}.{col}"
            v = [_opt(_dig(r, "target.accuracy"), "target.accuracy") if col == "target" else _acc(r, col) for r in rs]
            v = [x for x in _all_or_none(v, f"{col} accuracy") if x is not None]
            if pid in P.rows and v:
                comparison.append(_cmp(P, pid, v))
    return Finding(verdict, "; ".join(parts) + f" ({_seeds_text(seeds)})", reason,
                   {"solves": solves, "target_decodable_blind_failing": pattern}, seeds, comparison)


@_claim("supervised-control", "a directly supervised recurrent model solves the indicator and is action-sensitive "
        "at every hidden size", "06_ablations", evidence=("ablations",),
        paper=tuple((f"h={h} {c}", f"supervised.h{h}.{c}") for h in (12, 63, 255) for c in ("correct", "wrong")))
def _supervised(D: Data, P: Paper) -> Finding:
    """A hidden size "solves" the task when, on every seed, its correct-action accuracy is
    significantly above the majority-class rate (one-sided binomial test) and above its
    wrong-action accuracy. Reproduced when every hidden size of Table S3 solves it. Partly when
    some do. Not reproduced when none does. The majority rate is the row's own when recorded,
    else the indicator task's rate from the LSTM-CF tuning rows of the same seed (same simulator
    and label)."""
    rows = [r for r in D.rows("ablations", "supervised")
            if "hidden" in r and isinstance(r.get("correct"), (int, float))]
    if not rows:
        raise Missing("ablations.json has no `supervised` rows with hidden and correct")
    n = _dig(D.get("ablations"), "config.n_eval")
    if not isinstance(n, int):
        raise Missing("ablations.json has no config.n_eval")
    tuning = {r.get("seed"): _opt(r.get("majority_accuracy"), "majority_accuracy") for r in D.rows("ablations", "rows")
              if r.get("majority_accuracy") is not None}
    by = {}
    for r in rows:
        by.setdefault(r["hidden"], []).append(r)
    ok, parts = [], []
    for h, rs in sorted(by.items()):
        good = True
        for r in rs:
            rate = r.get("majority_accuracy", tuning.get(r.get("seed")))
            if not isinstance(rate, (int, float)):
                raise Missing("ablations.json gives no majority-class rate for the supervised control")
            sens = isinstance(r.get("wrong"), (int, float)) and r["correct"] > r["wrong"]
            good &= _above_rate(r["correct"], n, rate) and sens
        ok.append(good)
        wrong = [x for x in _all_or_none([_opt(r.get("wrong"), "wrong") for r in rs], "wrong") if x is not None]
        parts.append(f"h={h}: correct {_pm(r['correct'] for r in rs)}, wrong {_pm(wrong) if wrong else '—'}")
    wanted = sorted({P.row(pid).get("hidden") for pid in P.rows if pid.startswith("supervised.h")})
    absent = [h for h in wanted if h not in by]
    verdict = _verdict_all_some(sum(ok), len(ok))
    if verdict == REPRODUCED and absent:
        verdict = PARTLY
    reason = f"{sum(ok)} of {len(ok)} hidden sizes solve it action-sensitively" + (
        f"; absent: {', '.join(f'h={h}' for h in absent)}" if absent else "")
    if not any("majority_accuracy" in r for r in rows):
        reason += " (majority rate taken from the tuning rows)"
    seeds = sorted({r.get("seed") for r in rows})
    comparison = [_cmp(P, f"supervised.h{h}.{c}", [r[c] for r in rs if isinstance(r.get(c), (int, float))])
                  for h, rs in sorted(by.items()) for c in ("correct", "wrong") if f"supervised.h{h}.{c}" in P.rows]
    return Finding(verdict, "; ".join(parts) + f" ({_seeds_text(seeds)})", reason, {}, seeds, comparison)


@_claim("full-state-probe", "on a full-state probe the separation appears after blind rollout: UWM-JEPA-CF keeps "
        "the velocity sign, LSTM-CF loses it although its target latents are decodable", "06_ablations",
        evidence=("ablations",),
        paper=(("UWM-CF blind R²", "full_state.uwm_cf.blind_mean_r2"),
               ("sign", "full_state.uwm_cf.blind_velocity_sign"),
               ("LSTM-CF h=63 target R²", "full_state.lstm_cf_h63.target_mean_r2"),
               ("blind sign", "full_state.lstm_cf_h63.blind_velocity_sign")))
def _full_state(D: Data, P: Paper) -> Finding:
    """Reproduced when UWM-JEPA-CF's mean blind velocity-sign accuracy is above every LSTM-CF
    variant's, its mean blind full-state R² is positive, and LSTM-CF (h = 63 where present, else
    the matched one) loses more mean R² from target to blind latents than UWM-JEPA-CF does.
    Partly when the sign accuracy is above but the rest fails. Not reproduced when it is not above."""
    rows = [r for r in D.rows("ablations", "full_state") if "model" in r]
    by = {}
    for r in rows:
        by.setdefault(r["model"], []).append(r)
    lstms = sorted(m for m in by if m.startswith("lstm_cf"))
    if "uwm_cf" not in by or not lstms:
        raise Missing("ablations.json has no `full_state` rows for uwm_cf and an lstm_cf variant")
    g = {m: {k: _per_seed(rs, k, f"full_state rows of {m}") for k in
             ("target_mean_r2", "blind_mean_r2", "blind_velocity_sign_accuracy")} for m, rs in by.items()}
    mean = {m: {k: _ms(v.values())[0] for k, v in d.items()} for m, d in g.items()}
    sign = all(mean["uwm_cf"]["blind_velocity_sign_accuracy"] > mean[m]["blind_velocity_sign_accuracy"] for m in lstms)
    positive = mean["uwm_cf"]["blind_mean_r2"] > 0
    ref = "lstm_cf_h63" if "lstm_cf_h63" in mean else lstms[0]
    gap = {m: mean[m]["target_mean_r2"] - mean[m]["blind_mean_r2"] for m in mean}
    loses_more = gap[ref] > gap["uwm_cf"]
    verdict = NOT_REPRODUCED if not sign else REPRODUCED if positive and loses_more else PARTLY
    reason = "; ".join([("UWM-CF blind sign above " if sign else "UWM-CF blind sign not above ") + ", ".join(lstms),
                        "blind R² positive" if positive else "blind R² not positive",
                        f"{ref} loses more from target to blind" if loses_more else f"{ref} does not lose more"])
    ours = "; ".join(f"{m}: target R² {_pm(d['target_mean_r2'].values())}, "
                     f"blind R² {_pm(d['blind_mean_r2'].values())}, "
                     f"blind sign {_pm(d['blind_velocity_sign_accuracy'].values())}" for m, d in g.items())
    seeds = sorted({r.get("seed") for r in rows})
    comparison = [_cmp(P, "full_state.uwm_cf.blind_mean_r2", g["uwm_cf"]["blind_mean_r2"]),
                  _cmp(P, "full_state.uwm_cf.blind_velocity_sign", g["uwm_cf"]["blind_velocity_sign_accuracy"])]
    if "lstm_cf_h63" in g:
        h63 = g["lstm_cf_h63"]
        comparison += [_cmp(P, "full_state.lstm_cf_h63.target_mean_r2", h63["target_mean_r2"]),
                       _cmp(P, "full_state.lstm_cf_h63.blind_velocity_sign", h63["blind_velocity_sign_accuracy"])]
    return Finding(verdict, f"{ours} ({_seeds_text(seeds)})", reason, {"mean": mean}, seeds, comparison)


# ----------------------------------------------------------------------------- implementation checks

def _stop_gradient(cfg: dict) -> tuple[bool | None, str]:
    """Build UWM-JEPA from a recorded config; is the target branch cut from the gradient?"""
    try:
        import torch

        from .env import EnvConfig
        from .model import UWMConfig, UWMJEPA

        model = UWMJEPA(UWMConfig(**cfg["uwm"]), EnvConfig(**cfg["env"]))
        T = int(cfg["env"]["context_len"])
        tok = torch.zeros((2, T), dtype=torch.long)
        act = torch.zeros((2, T - 1), dtype=torch.long)
        frozen = not any(p.requires_grad for p in model.target_encoder.parameters())
        h_plus = model.project_target(model.encode(tok, act, target=True))
        h_online = model.project_target(model.encode(tok, act))  # sg[] also on the online φ head
        ok = frozen and not h_plus.requires_grad and not h_online.requires_grad
        return ok, ("target encoder frozen, h⁺ carries no gradient" if ok else "gradient reaches the target branch")
    except Exception as e:  # a config the current code cannot build: say so, do not guess
        return None, f"stop-gradient not verifiable from this config ({type(e).__name__}: {e})"


def _uwm_configs(D: Data) -> list[tuple[str, dict]]:
    out = []
    for name, path in (("collapse", "config.train"), ("action_binding", "config.counterfactual")):
        try:
            cfg = D.get(name, path)
        except Missing:
            continue
        if isinstance(cfg, dict) and cfg.get("model") == "uwm":
            out.append((f"{name}.json {path}", cfg))
    if not out:
        raise Missing("no UWM training config in collapse.json (config.train) or "
                      "action_binding.json (config.counterfactual)")
    return out


def _jepa_check(D: Data, P: Paper) -> Finding:
    """Implementation check on the UWM training configs recorded in collapse.json and
    action_binding.json: an EMA target (τ > 0 and a regulariser that keeps the EMA, τ equal to the
    authors' recorded value), a latent target (not a label), stop-gradient on the target branch
    (checked on a model built from the config), the density-matrix latent on d_sys × d_env of the
    paper, and frozen linear probes recorded. Reproduced when every item holds; not reproduced when
    there is no EMA target or no latent target; partly otherwise."""
    items, core_ok, all_ok = [], True, True
    d_sys, d_env, tau = P.num("setup.d_sys"), P.num("setup.d_env"), P.num("setup.tau")
    for where, cfg in _uwm_configs(D):
        ema = (isinstance(cfg.get("tau"), (int, float)) and cfg["tau"] > 0
               and cfg.get("regulariser") not in ("none", "contrastive"))
        latent = cfg.get("target") in ("teacher", "counterfactual", "passive")
        dims = _dig(cfg, "uwm.d_sys") == d_sys and _dig(cfg, "uwm.d_env") == d_env
        tau_ok = isinstance(cfg.get("tau"), (int, float)) and math.isclose(cfg["tau"], tau)
        sg, sg_text = _stop_gradient(cfg)
        name = where.split(".json")[0]
        probes = any(k in D.get(name, "config") for k in ("probe", "readout"))
        core_ok &= ema and latent
        all_ok &= ema and latent and dims and tau_ok and bool(sg) and probes
        items.append(f"{where}: EMA target {'yes' if ema else 'NO'} (τ {cfg.get('tau')}), latent target "
                     f"{cfg.get('target')}, d_sys × d_env {_dig(cfg, 'uwm.d_sys')} × {_dig(cfg, 'uwm.d_env')}, "
                     f"{sg_text}, frozen probes {'recorded' if probes else 'not recorded'}")
    verdict = REPRODUCED if all_ok else PARTLY if core_ok else NOT_REPRODUCED
    return Finding(verdict, "; ".join(items), "implementation check: " + ("all items hold" if all_ok else
                   "EMA and latent target hold, another item does not" if core_ok else "no EMA or no latent target"))


def _testbed_check(D: Data, P: Paper) -> Finding:
    """Implementation check of the testbed recorded in action_binding.json (the indicator's
    simulator): a partially observed spring with the paper's and the authors' records' vocabulary
    (position bins + mask), observation stride, context length, horizon K, action strength, action
    alphabet (the code's constant) and counterfactual targets from simulator state. Reproduced when
    all match; not reproduced when the observation is not partial (stride ≤ 1); partly otherwise."""
    cfg = D.get("action_binding", "config.counterfactual")
    env = cfg.get("env") if isinstance(cfg, dict) else None
    if not isinstance(env, dict):
        raise Missing("action_binding.json has no config.counterfactual.env")
    checks = {
        "vocabulary": (env.get("n_bins", -2) + 1, P.num("setup.vocab_size")),
        "stride": (env.get("stride"), P.num("setup.stride")),
        "context length": (env.get("context_len"), P.num("setup.context_len")),
        "horizon K": (env.get("horizon"), P.num("setup.indicator_horizon")),
        "action strength": (env.get("action_strength"), P.num("setup.action_strength")),
        "target": (cfg.get("target"), "counterfactual"),
    }
    try:
        from .env import ACTIONS
        checks["actions"] = (sorted(int(a) for a in ACTIONS), sorted(P.row("setup.actions")["value"]))
    except Exception as e:
        checks["actions"] = (f"unreadable ({type(e).__name__})", P.row("setup.actions")["value"])
    same = {k: (a == b if not isinstance(a, float) else math.isclose(a, b)) for k, (a, b) in checks.items()}
    partial = isinstance(env.get("stride"), int) and env["stride"] > 1
    verdict = NOT_REPRODUCED if not partial else REPRODUCED if all(same.values()) else PARTLY
    ours = ", ".join(f"{k} {a}" + ("" if same[k] else f" (paper {b})") for k, (a, b) in checks.items())
    diff = [k for k, v in same.items() if not v]
    return Finding(verdict, ours, "implementation check: "
                   + ("the paper's testbed" if not diff else "differs in " + ", ".join(diff)))


# ----------------------------------------------------------------------------- the ladder

_rung("ladder-1", "UWM-JEPA is a JEPA-family model (encoder, EMA target, latent loss, stop-gradient, frozen probes)",
      supports=(), evidence=("collapse", "action_binding"), check=_jepa_check,
      paper=(("", "setup.d_sys"), ("", "setup.d_env")),
      note="definitional (claim ladder rung 1; Table S4 row 'UWM-JEPA')")
_rung("ladder-2", "its unitary predictor preserves the joint-state spectral invariants under blind rollout",
      supports=("theorem", "invariants"), paper=(("drift", "invariants.max_drift"),),
      note="theorem and numerical check (rung 2)")
_rung("ladder-3", "the exact guarantee does not transfer to useful reduced-state memory; long-horizon reduced "
      "retention is limited", supports=("reduced-state", "long-horizon"),
      paper=(("UWM ΔR² k=20", "delta_r2.uwm.k20"),), note="rung 3")
_rung("ladder-4", "on context representation UWM-JEPA ties LSTM-JEPA", supports=("context-probe",),
      paper=(("UWM", "context_probe.uwm"), ("vs LSTM", "context_probe.lstm")), note="rung 4")
_rung("ladder-5", "under blind rollout UWM-JEPA preserves target-nearness better than the tested LSTM-JEPA MLP "
      "predictors at intermediate horizons", supports=("delta-r2", "retrieval"),
      paper=(("UWM ΔR² k=1", "delta_r2.uwm.k1"), ("LSTM", "delta_r2.lstm.k1")), note="rung 5")
_rung("ladder-6", "teacher-forced action JEPA ignores the action pathway", supports=("teacher-forced-inert",),
      paper=(("‖H1‖/‖H0‖", "h1h0.teacher"),), note="rung 6")
_rung("ladder-7", "counterfactual targets induce action-sensitive dynamics", 
      supports=("action-term", "commutator", "action-controls", "indicator-uwm-cf"),
      paper=(("‖H1‖/‖H0‖", "h1h0.counterfactual"),), note="rung 7, 'with controls'")
_rung("ladder-8", "UWM-JEPA is a structured testbed for belief-state world models within the studied setting",
      supports=("context-probe",), evidence=("action_binding",), check=_testbed_check,
      note="definitional (rung 8; Table S4 row 'Not universal': the probe tie and a scope statement)")

LADDER = tuple(f"ladder-{i}" for i in range(1, 9))
NUMBER_CLAIMS = tuple(k for k in REGISTRY if not k.startswith("ladder-"))
ORDERED = LADDER + NUMBER_CLAIMS

NOTEBOOK_CLAIMS = {
    "00_theorem_check": ("theorem",),
    "01_invariants": ("invariants", "reduced-state"),
    "02_collapse": ("collapse-rule", "anti-collapse"),
    "03_context_probe": ("context-probe",),
    "04_blind_rollout": ("delta-r2", "retrieval", "long-horizon"),
    "05_action_binding": ("action-term", "teacher-forced-inert", "commutator", "action-controls",
                          "indicator-uwm-cf", "indicator-lstm-cf"),
    "06_ablations": ("lstm-cf-tuning", "supervised-control", "full-state-probe"),
}
"""Which claims each experiment notebook's closing cell shows (`section`)."""


# =============================================================================== evaluation

def _rule_text(c: Claim) -> str:
    if c.rule is not None:
        text = " ".join(inspect.cleandoc(c.rule.__doc__ or "").split())
    else:
        text = ""
    if c.supports:
        derived = (f"Derived from {', '.join(c.supports)}: reproduced when all are reproduced, not reproduced "
                   f"when all are not reproduced, otherwise partly; no data until every one has data.")
        text = f"{derived} Plus the {text[0].lower()}{text[1:]}" if text else derived
    return text


def _profile_of(obj: dict) -> str:
    p = obj.get("profile")
    if not isinstance(p, str):
        p = _dig(obj, "provenance.profile")
    return p if isinstance(p, str) else "unknown"


def _joint_profile(profiles) -> str:
    ps = sorted(set(profiles))
    return ps[0] if len(ps) == 1 else "+".join(ps) if ps else "—"


def _show_file(name: str, data_dir) -> str:
    path = Path(data_dir) / f"{name}.json"
    shown = datafile.display_path(path)
    return shown if not Path(shown).is_absolute() else path.name


def _empty_ours() -> dict:
    return {"text": "—", "numbers": {}, "seeds": []}


def _clean(x):
    """JSON-safe: numpy scalars to python, non-finite floats to None, tuple keys to str."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.generic,)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _load_evidence(c: Claim, data_dir, cache: dict) -> tuple[dict, list[str], list[str]]:
    """The claim's evidence files (each loaded once per audit), the load problems, their profiles."""
    files, problems, profiles = {}, [], []
    for name in c.evidence:
        if name not in cache:
            try:
                cache[name] = Validated(datafile.load(name, data_dir))
            except datafile.DataFileError as e:
                cache[name] = e
        if isinstance(cache[name], Exception):
            problems.append(str(cache[name]))
        else:
            files[name] = cache[name]
            profiles.append(_profile_of(cache[name]))
    return files, problems, profiles


def _apply_rule(c: Claim, files: dict, P: Paper) -> Finding:
    """The claim's rule on loaded evidence files (all of them, or restricted to a seed subset); never raises."""
    try:
        return c.rule(Data(files), P)
    except Missing as e:
        return Finding(NO_DATA, "—", str(e))
    except Exception as e:  # malformed content: a no-data row, never a crash
        return Finding(NO_DATA, "—", f"could not evaluate the rule ({type(e).__name__}: {e})")


def _run_rule(c: Claim, data_dir, P: Paper, cache: dict) -> tuple[Finding, list[str]]:
    """Load the claim's evidence (once per audit) and apply its rule; never raises."""
    files, problems, profiles = _load_evidence(c, data_dir, cache)
    if problems:
        return Finding(NO_DATA, "—", " ".join(problems)), profiles
    return _apply_rule(c, files, P), profiles


def _evaluate(c: Claim, data_dir, P: Paper, cache: dict, done: dict) -> dict:
    out = {"id": c.id, "claim": c.claim, "kind": "rung" if c.is_rung else "number",
           "paper": P.block(c.paper, c.paper_note), "ours": _empty_ours(), "rule": _rule_text(c),
           "verdict": NO_DATA, "reason": "", "profile": "—", "notebook": c.notebook,
           "evidence": [_show_file(n, data_dir) for n in c.evidence]}
    parts, profiles, seeds, own = [], [], set(), None  # parts: (name, verdict, what the rule says)
    if c.rule is not None:
        own, profiles = _run_rule(c, data_dir, P, cache)
        out["ours"] = {"text": own.ours, "numbers": _clean(own.numbers), "seeds": list(own.seeds)}
        if own.comparison:
            out["comparison"] = _clean([{**x, "interval": ustats.interval(x.get("values", []))}
                                        for x in own.comparison])
        seeds |= set(own.seeds)
        parts.append(("implementation check" if c.is_rung else c.id, own.verdict, own.verdict))
    if c.is_rung:
        out["supports"] = list(c.supports)
        for s in c.supports:
            sub = done[s]
            parts.append((s, sub["verdict"], sub.get("rule_says", sub["verdict"])))
            profiles += [p for p in sub["profile"].split("+") if p not in ("—", "")]
            out["evidence"] += [e for e in sub["evidence"] if e not in out["evidence"]]
            seeds |= set(sub["ours"].get("seeds", []))
        sub_text = "; ".join(f"{s}: {done[s]['verdict']}" for s in c.supports)
        own_text = own.ours if own is not None and own.ours != "—" else ""
        if own is not None:
            out["check"] = own_text or "—"  # the implementation check alone
        out["ours"]["text"] = "; ".join(x for x in (own_text, sub_text) if x) or "—"
        out["ours"]["seeds"] = sorted(seeds, key=str)
    out["profile"] = _joint_profile(profiles)
    own_reason = own.reason if own is not None else ""

    missing = [name for name, v, _ in parts if v == NO_DATA]
    if missing:
        own_missing = [own_reason] if own is not None and own.verdict == NO_DATA else []
        out["reason"] = own_reason if not c.is_rung else "; ".join(["no data for " + ", ".join(missing)] + own_missing)
        return out
    smoke = any("smoke" in p for p in profiles) or any(v == SMOKE for _, v, _ in parts)
    computed = _combine([r for _, _, r in parts])
    if smoke:
        out["verdict"], out["rule_says"] = SMOKE, computed
        out["reason"] = "smoke-profile data: a pipeline check, never a reproduction"
    elif out["profile"] != "paper":
        out["verdict"], out["rule_says"] = NO_DATA, computed
        out["reason"] = f"data profile {out['profile']!r} is not the paper profile"
    else:
        out["verdict"] = computed
        out["reason"] = own_reason if not c.is_rung else "; ".join(
            [f"{s}: {v}" for s, v, _ in parts if s != "implementation check"] + ([own_reason] if own_reason else []))
    return out


def _combine(verdicts: list[str]) -> str:
    if not verdicts:
        return NO_DATA
    if len(verdicts) == 1:
        return verdicts[0]
    if all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    if all(v == NOT_REPRODUCED for v in verdicts):
        return NOT_REPRODUCED
    return PARTLY


def claims(data_dir="data", ids=None, reference_dir=None) -> list[dict]:
    """Every claim (ladder rungs first, then the number claims) against the data in `data_dir`.

    **Arguments:**
    - data_dir: folder holding some or all `EXP.json` files (missing ones give `no data` rows).
    - ids: only these claims (and what their rungs need); default every claim.
    - reference_dir: where `paper_reported.json` is read; default the committed `uwm.paths.DATA`.

    **Returns:** a list of dicts with `id`, `claim`, `paper` {text, numbers}, `ours` {text,
    numbers, seeds}, `rule`, `verdict`, `reason`, `profile`, `notebook`, `evidence`, and for
    rungs `supports`; `rule_says` holds what the rule computed when `verdict` is a no-data
    marker (smoke data); `comparison` lists paper-vs-ours per quantity where they match; `check`
    holds a definitional rung's implementation check alone.
    """
    wanted = list(ORDERED if ids is None else ids)
    need = set(wanted) | {s for i in wanted if i in REGISTRY for s in REGISTRY[i].supports}
    try:
        P = Paper.load(reference_dir)
    except datafile.DataFileError as e:
        return [{"id": i, "claim": REGISTRY[i].claim, "kind": "rung" if REGISTRY[i].is_rung else "number",
                 "paper": {"text": "—", "numbers": {}}, "ours": _empty_ours(), "rule": _rule_text(REGISTRY[i]),
                 "verdict": NO_DATA, "reason": str(e), "profile": "—", "notebook": REGISTRY[i].notebook,
                 "evidence": ["data/paper_reported.json"]} for i in wanted if i in REGISTRY]
    cache, done = {}, {}
    for cid in NUMBER_CLAIMS + LADDER:  # number claims first: the rungs are derived from them
        if cid in need:
            done[cid] = _evaluate(REGISTRY[cid], data_dir, P, cache, done)
    seeds = SeedSubsets(data_dir, P, cache, done)
    for cid in done:
        done[cid].update(seeds.fields(cid))
    worlds = Universes(data_dir, P, cache, seeds)
    for cid in done:
        done[cid]["holds_in"] = worlds.holds_in(cid)
    return [done[i] for i in wanted if i in done]


# =============================================================================== verdicts across universes

class Universes:
    """Each claim's rule applied, unchanged, in every universe of `data/multiverse.json`.

    A universe replaces the evidence files of the experiments it recomputed (03–06) by its own
    payloads and keeps the others, all restricted to the multiverse's seeds (the paper's); the
    default universe is the committed data on those seeds. A claim none of whose evidence the
    multiverse recomputes is not mapped (`holds_in` None): the same data in every universe would
    only repeat one verdict. A rung is derived in each universe from its supporting claims."""

    def __init__(self, data_dir, P: Paper, cache: dict, seeds: "SeedSubsets"):
        self.data_dir, self.P, self.cache, self.seeds = data_dir, P, cache, seeds
        try:
            self.mv = datafile.load("multiverse", data_dir)
        except datafile.DataFileError:
            self.mv = None
        self._memo: dict = {}

    def worlds(self) -> list[tuple[str, dict, dict | None]]:
        mv = self.mv
        return [("default", mv["default"], None)] + [(u["label"], u["choices"], u["data"]) for u in mv["universes"]]

    def mapped(self, cid: str) -> bool:
        c = REGISTRY[cid]
        if c.is_rung:
            return any(self.mapped(s) for s in c.supports)
        redone = set(self.mv["universes"][0]["data"]) if self.mv["universes"] else set()
        return bool(set(c.evidence) & redone)

    def _files(self, c: Claim, data: dict | None) -> dict | None:
        files, problems, _ = _load_evidence(c, self.data_dir, self.cache)
        if problems:
            return None
        keep = frozenset(self.mv["seeds"])
        out = {}
        for n, f in files.items():
            if data is not None and n in data:  # validated with the multiverse file, as its own experiment
                out[n] = Validated({"experiment": n, "profile": self.mv["profile"],
                                    "provenance": self.mv["provenance"], **data[n]})
            else:
                cut = ustats.restrict(f, ustats.file_seeds(f), keep)
                out[n] = Validated(cut) if isinstance(f, Validated) else cut
        return out

    def finding(self, cid: str, i: int) -> Finding:
        key = (cid, i)
        if key not in self._memo:
            c = REGISTRY[cid]
            _, _, data = self.worlds()[i]
            if c.is_rung:
                parts = [self.finding(s, i).verdict for s in c.supports]
                if c.rule is not None:
                    parts.insert(0, self.seeds._own_check(c))
                v = NO_DATA if NO_DATA in parts else _combine(parts)
                self._memo[key] = Finding(v, "", "derived from " + ", ".join(c.supports))
            else:
                files = self._files(c, data)
                self._memo[key] = Finding(NO_DATA, "—", "no data") if files is None else _apply_rule(c, files, self.P)
        return self._memo[key]

    def holds_in(self, cid: str) -> dict | None:
        """{"reproduced": n, "tried": m, "universes": [...]}: each universe's verdict and, where
        the claim has a headline statistic, its per-seed values and mean there."""
        if self.mv is None or not self.mapped(cid):
            return None
        head = (self.seeds.done[cid].get("interval") or {}).get("paper_id")
        rows = []
        for i, (label, choices, _) in enumerate(self.worlds()):
            f = self.finding(cid, i)
            row = {"label": label, "choices": choices, "verdict": f.verdict}
            x = next((x for x in f.comparison if x.get("paper_id") == head), None) if head else None
            if x is not None and x.get("values"):
                vals = [float(v) for v in x["values"]]
                row.update(statistic=x["quantity"], values=vals, mean=sum(vals) / len(vals))
            rows.append(row)
        rows = [r for r in rows if r["verdict"] != NO_DATA]  # a universe without the claim's data did not try it
        return {"reproduced": sum(r["verdict"] == REPRODUCED for r in rows), "tried": len(rows),
                "seeds": list(self.mv["seeds"]), "universes": rows} if rows else None


# =============================================================================== verdicts on seed subsets

def paper_seeds(c: Claim) -> tuple:
    """The seeds the paper reports a claim on: five for the context probe, three otherwise."""
    return experiments.PAPER_SEEDS_5 if "context_probe" in c.evidence else experiments.PAPER_SEEDS_3


class SeedSubsets:
    """Each claim's rule re-applied to seed subsets of the evidence already loaded by `claims`.

    A number claim's *reporting seeds* are the `seeds` of its evidence files; on a subset, every
    file's rows of the other reporting seeds are left out (`uwm.stats.restrict`) and the rule is
    applied unchanged. A claim with fewer reporting seeds than `uwm.stats.SUBSET_SIZE` (the
    theorem check has one generator seed) is not resampled: its verdict is the same on every
    subset. A rung is re-derived on each subset from its supporting claims' verdicts on that same
    subset (their reporting seeds pooled); its implementation check reads configs only and is
    evaluated once. Verdicts here are the rules' own, before the smoke / profile markers."""

    def __init__(self, data_dir, P: Paper, cache: dict, done: dict):
        self.data_dir, self.P, self.cache, self.done = data_dir, P, cache, done
        self._files: dict = {}
        self._verdicts: dict = {}
        self._own: dict = {}

    def universe(self, cid: str) -> frozenset:
        """The claim's reporting seeds (a rung: those of its resampled supporting claims)."""
        c = REGISTRY[cid]
        if c.is_rung:
            return frozenset(s for sup in c.supports for s in self._resampled(sup))
        files, _, _ = _load_evidence(c, self.data_dir, self.cache)
        return frozenset(s for f in files.values() for s in ustats.file_seeds(f))

    def _resampled(self, cid: str) -> frozenset:
        u = self.universe(cid)
        return u if len(u) >= ustats.SUBSET_SIZE else frozenset()

    def _file(self, name: str, obj: dict, keep: frozenset) -> dict:
        key = (name, keep)
        if key not in self._files:
            cut = ustats.restrict(obj, ustats.file_seeds(obj), keep)
            self._files[key] = Validated(cut) if isinstance(obj, Validated) else cut
        return self._files[key]

    def verdict(self, cid: str, keep: frozenset | None = None) -> str:
        """The rule's verdict of claim `cid` on the seeds `keep` (None: all its seeds)."""
        key = (cid, keep)
        if key in self._verdicts:
            return self._verdicts[key]
        c = REGISTRY[cid]
        if c.is_rung:
            parts = ([self._own_check(c)] if c.rule is not None else []) + [self.verdict(s, keep) for s in c.supports]
            v = NO_DATA if NO_DATA in parts else _combine(parts)
        else:
            files, problems, _ = _load_evidence(c, self.data_dir, self.cache)
            if problems:
                v = NO_DATA
            else:
                if keep is not None and self._resampled(cid):
                    files = {n: self._file(n, f, keep) for n, f in files.items()}
                v = _apply_rule(c, files, self.P).verdict
        self._verdicts[key] = v
        return v

    def _own_check(self, c: Claim) -> str:
        if c.id not in self._own:
            self._own[c.id] = _run_rule(c, self.data_dir, self.P, self.cache)[0].verdict
        return self._own[c.id]

    def paper_verdict(self, cid: str) -> str:
        """The rule's verdict on the paper's seeds of the claim (a rung: from its supports' ones)."""
        c = REGISTRY[cid]
        if c.is_rung:
            parts = ([self._own_check(c)] if c.rule is not None else []) + [self.paper_verdict(s) for s in c.supports]
            return NO_DATA if NO_DATA in parts else _combine(parts)
        u = self.universe(cid)
        return self.verdict(cid, frozenset(s for s in paper_seeds(c) if s in u) if self._resampled(cid) else None)

    def fields(self, cid: str) -> dict:
        """`verdict_paper_seeds`, `verdict_all_seeds`, `n_seeds`, `stability` (+ how), `fragile`,
        `interval`, `holds_in` of claim `cid` for claims.json."""
        c, out = REGISTRY[cid], self.done[cid]
        shown = out["verdict"]
        marker = shown if shown == SMOKE or "rule_says" in out else None  # smoke / non-paper data
        u = self.universe(cid)
        ref = self.verdict(cid)
        k = ustats.SUBSET_SIZE
        res = {"verdict_paper_seeds": marker or self.paper_verdict(cid), "verdict_all_seeds": shown,
               "n_seeds": len(u), "paper_seeds": [s for s in paper_seeds(c) if s in u] if not c.is_rung else
               sorted({s for sup in c.supports for s in self.done[sup].get("paper_seeds", [])}),
               "stability": None, "stability_subsets": 0, "stability_method": "none", "stability_note": "",
               "fragile": False, "interval": _headline(c, out, self.done), "holds_in": None}
        if shown == NO_DATA and marker is None:
            res["stability_note"] = "no data: nothing to resample"
        elif len(u) < k:
            res["stability_note"] = (f"{len(u)} seed{'' if len(u) == 1 else 's'} in the data: fewer than the "
                                     f"{k} of a resampled subset" if u else
                                     "no per-seed data: an implementation check of the recorded configs")
        else:
            st = ustats.stability(lambda keep: self.verdict(cid, keep), u, ref, k)
            res.update(stability=st["stability"], stability_subsets=st["n_subsets"], stability_method=st["method"])
            if st["n_subsets"] == 1:
                res["stability_note"] = f"trivial: the {len(u)} seeds are the only {k}-seed subset"
            res["fragile"] = marker is None and st["stability"] < ustats.FRAGILE
        return res


def _headline(c: Claim, out: dict, done: dict) -> dict | None:
    """The 95 % interval of the claim's statistic: the first of its quoted paper numbers that we
    measure on two seeds or more (own comparisons, then the supporting claims')."""
    comps = list(out.get("comparison", [])) + [x for s in c.supports for x in done[s].get("comparison", [])]
    by = {}
    for x in comps:
        by.setdefault(x["paper_id"], x)
    for _, pid in c.paper:
        x = by.get(pid)
        iv = (x or {}).get("interval") or {}
        if iv.get("low") is None:
            continue
        paper = x.get("paper_mean")
        return {"statistic": x["quantity"], "paper_id": pid, "mean": iv["mean"], "low": iv["low"],
                "high": iv["high"], "paper": paper, "method": iv["method"], "n": iv["n"],
                "confidence": iv["confidence"],
                "paper_inside": None if paper is None else bool(iv["low"] <= paper <= iv["high"])}
    return None


# =============================================================================== paper-internal checks, ledger

def paper_checks(reference_dir=None) -> list[dict]:
    """Where the paper's own numbers can be checked against each other: recomputed here."""
    P = Paper.load(reference_dir)
    out = []

    def add(check, result, consistent):
        out.append({"check": check, "result": result, "consistent": consistent})

    u, l = P.row("context_probe.uwm"), P.row("context_probe.lstm")
    p = float(stats.ttest_ind_from_stats(u["mean"], u["std"], u["n_seeds"], l["mean"], l["std"], l["n_seeds"],
                                         equal_var=False).pvalue)
    stated = P.num("context_probe.welch_p")
    add(f"Welch p of the context probe (UWM vs LSTM, Fig. 4), stated as {P.text('context_probe.welch_p')}",
        f"the paper gives no per-seed values; from its rounded means and stds ({u['n_seeds']} + {l['n_seeds']} seeds) "
        f"Welch's test gives p = {p:.3f}; from the authors' per-seed result files it is "
        f"{P.text('context_probe.welch_p_from_seeds')} (protocol §6)", abs(p - stated) <= 0.01)
    n0, n1 = P.num("indicator.class0"), P.num("indicator.class1")
    maj = n0 / (n0 + n1)
    lstm = P.num("indicator.lstm_cf.correct")
    add(f"LSTM-JEPA-CF's {lstm:.3f} in every condition (Table 2) is the majority-class share",
        f"{int(n0)}/{int(n0 + n1)} = {maj:.3f}", math.isclose(round(maj, 3), lstm))
    m255 = P.num("lstm_cf_tuning.h255.correct")
    add(f"LSTM-CF h = 255 at {P.text('lstm_cf_tuning.h255.correct')} in every blind condition (Table S2)",
        f"{int(n1)}/{int(n0 + n1)} = {n1 / (n0 + n1):.3f}: every example in the minority class, "
        f"if the same 500 examples are used", math.isclose(round(n1 / (n0 + n1), 3), m255))
    gap = P.num("indicator.uwm_cf.correct") - P.num("indicator.uwm_cf.wrong")
    add(f"'correct exceeds wrong by {P.text('indicator.correct_minus_wrong')}' (§4.5)",
        f"Table 2: {P.num('indicator.uwm_cf.correct'):.3f} − {P.num('indicator.uwm_cf.wrong'):.3f} = {gap:.3f}",
        round(100 * gap) == P.num("indicator.correct_minus_wrong"))
    k1, k3 = P.num("delta_r2.lstm.k1"), P.num("delta_r2.lstm.k3")
    add("the abstract's 'vector-latent baselines lose forty-one and sixty-eight' points",
        f"one model's numbers: LSTM ΔR² at k = 1 and k = 3 in Table 3 ({k1:.3f}, {k3:.3f}); Table 3 has no other "
        "vector-latent row", round(100 * k1) == round(100 * P.num("abstract.delta_r2.vector_k1"))
        and round(100 * k3) == round(100 * P.num("abstract.delta_r2.vector_k3")))
    bound = P.num("abstract.delta_r2.uwm_bound")
    uk = [P.num(f"delta_r2.uwm.k{k}") for k in (1, 3, 5)]
    add("UWM 'loses fewer than ten points of R²' at short horizons (abstract, §5)",
        f"Table 3: k = 1, 3, 5 give {', '.join(f'{v:.3f}' for v in uk)}", all(v < bound for v in uk))
    a, b = P.num("invariants.max_drift"), P.num("invariants.max_drift_claim_map")
    add("the invariant drift bound", f"§3 and Fig. S1 state a drift {P.text('invariants.max_drift')}; the claim map "
        f"(Table S4) states {P.text('invariants.max_drift_claim_map')}, a tighter bound than the one measured", b >= a)
    n, e = P.row("anti_collapse.none"), P.row("anti_collapse.ema_only")
    add("Table S1 rows 'none' (stop-gradient only) and 'ema_only'",
        f"identical to three decimals ({n['text']} and {e['text']})", None)
    add("future-latent retrieval (Fig. 3A)",
        "no value is stated in the text or any table; the claim rests on the figure", None)
    return out


def ledger(reference_dir=None) -> list[str]:
    """The missing-evidence ledger: facts about the authors' published material (protocol §6)."""
    P = Paper.load(reference_dir)
    tables = P.provenance.get("tables", [])
    return [
        "The authors' public repository holds the paper, aggregated result files and one figure script: no "
        "simulator, model, baseline, training or evaluation code, and none of the checkpoints its result files "
        "name (the paper's Data and Code Availability statement says all code is there).",
        f"The teacher-forced ‖H1‖/‖H0‖ {P.text('h1h0.teacher')} is a constant typed into their figure script "
        "(std 0); no result file backs it.",
        "The anti-collapse table (Table S1) has no result file behind it.",
        f"All {len(tables)} tables ({', '.join(tables)}) are typed by hand in the LaTeX source.",
        "The abstract's 'vector-latent baselines lose forty-one and sixty-eight' points of R² are one model's "
        f"numbers: LSTM ΔR² at k = 1 and k = 3 ({P.text('delta_r2.lstm.k1')}, "
        f"{P.text('delta_r2.lstm.k3')}, Table 3).",
        f"Their 'Welch {P.text('context_probe.welch_p')}' label is typed; recomputed from their five + five "
        f"per-seed values it is {P.text('context_probe.welch_p_from_seeds')}.",
        f"The claim map's planning micro-task ({P.text('planning.over_chance')}) has no experiment, figure or "
        "table in the paper.",
    ]


# =============================================================================== output

def _cell(s) -> str:
    return " ".join(str(s).split()).replace("|", "\\|")


def _verdict_cell(c: dict) -> str:
    v = f"**{c['verdict']}**"
    return f"{v}: {_cell(c['reason'])}" if c.get("reason") and c["verdict"] != SMOKE else v


def _common(counts) -> int | None:
    counts = [n for n in counts if n]
    return max(set(counts), key=counts.count) if counts else None


def _n_note(n, common) -> str:
    return f" ({n} seeds)" if n and n != common else ""


def _stability_cell(c: dict) -> str:
    st = c.get("stability")
    if st is None:
        return f"— ({_cell(c['stability_note'])})" if c.get("stability_note") else "—"
    text = f"{st:.2f}" + (" **fragile**" if c.get("fragile") else "")
    return text + (f" ({_cell(c['stability_note'])})" if c.get("stability_note") else
                   f" ({c['stability_subsets']} subsets)")


def _interval_cell(c: dict) -> str:
    iv = c.get("interval")
    if not iv:
        return "—"
    where = "" if iv.get("paper_inside") is None else (" (paper inside)" if iv["paper_inside"] else " (paper outside)")
    return (f"{_cell(iv['statistic'])}: {_f(iv['mean'])} [{_f(iv['low'])}, {_f(iv['high'])}], {iv['method']}, "
            f"{iv['n']} seeds; paper {_f(iv['paper'])}{where}")


def seed_columns(claims: list[dict]) -> tuple[int | None, int | None]:
    """The most common number of paper's seeds and of all seeds over the claims (the headers)."""
    return (_common([len(c.get("paper_seeds", [])) for c in claims]),
            _common([c.get("n_seeds") for c in claims]))


def _holds_cell(c: dict) -> str:
    h = c.get("holds_in")
    if not h:
        return "—"
    return f"{h['reproduced']} of {h['tried']}"


def markdown(claims: list[dict], rules: bool = True) -> str:
    """The claims table (Markdown): id, claim, paper, ours, rule, the verdict on the paper's seeds and
    on all seeds, its stability over 3-seed subsets, in how many universes of the multiverse it is
    reproduced, and the 95 % interval of the claim's statistic against the paper's value. Without
    the rule and interval columns when `rules` is False (the README's compact table)."""
    k, n = seed_columns(claims)
    cols = (["id", "claim", "paper", "ours"] + (["rule"] if rules else [])
            + [f"verdict (paper's {k or '—'} seeds)", f"verdict (all {n or 'N'} seeds)", "stability", "holds in"]
            + (["95 % interval vs paper"] if rules else []))
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for c in claims:
        paper_v = c.get("verdict_paper_seeds", c["verdict"])
        cells = [f"`{c['id']}`", _cell(c["claim"]), _cell(c["paper"]["text"]), _cell(c["ours"]["text"])]
        cells += [_cell(c["rule"])] if rules else []
        cells += [f"**{paper_v}**{_n_note(len(c.get('paper_seeds', [])), k)}",
                  f"{_verdict_cell(c)}{_n_note(c.get('n_seeds'), n)}", _stability_cell(c), _holds_cell(c)]
        cells += [_interval_cell(c)] if rules else []
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def robustness_markdown(claims: list[dict]) -> str:
    """Which verdicts are fragile (stability below `uwm.stats.FRAGILE` over 3-seed subsets), which
    `not reproduced` ones are robust, and where the paper's seeds and all seeds disagree."""
    k = ustats.SUBSET_SIZE
    judged = [c for c in claims if c.get("stability") is not None and c["verdict"] not in (NO_DATA, SMOKE)]
    fragile = [c for c in judged if c.get("fragile")]
    robust_not = [c for c in judged if not c.get("fragile") and c["verdict"] == NOT_REPRODUCED
                  and c.get("stability_subsets", 0) > 1]
    differ = [c for c in claims if c.get("verdict_paper_seeds", c["verdict"]) != c["verdict"]]
    trivial = [c for c in judged if c.get("stability_subsets") == 1]
    ids = lambda cs: ", ".join(f"`{c['id']}`" for c in cs) or "none"  # noqa: E731
    lines = [f"**Verdict stability** (the share of {k}-seed subsets of the reporting seeds whose verdict is the "
             f"all-seeds verdict; below {ustats.FRAGILE:g} is fragile): {len(judged)} claims resampled.", "",
             f"- fragile: {ids(fragile)}" + (f" (of them reproduced: {ids([c for c in fragile if c['verdict'] == REPRODUCED])})"
                                            if fragile else ""),
             f"- `not reproduced` and not fragile over more than one subset: {ids(robust_not)}",
             f"- verdict on the paper's seeds differs from the verdict on all seeds: {ids(differ)}"]
    if trivial:
        lines.append(f"- {len(trivial)} of them have only {k} reporting seeds, so their one subset is all the "
                     f"data and the stability 1 says nothing yet: {ids(trivial)}")
    return "\n".join(lines) + "\n"


def profiles(claims: list[dict]) -> list[str]:
    """The data profiles the claims were computed from (no-data rows excluded)."""
    return sorted({p for c in claims for p in c["profile"].split("+") if p not in ("—", "")})


def summary_line(claims: list[dict]) -> str:
    """One line: the data profile and the verdict counts."""
    counts = {v: sum(c["verdict"] == v for c in claims) for v in VERDICTS}
    prof = profiles(claims)
    shown = ", ".join(prof) if prof else "none (no data files)"
    line = (f"Data profile: **{shown}**. {len(claims)} claims: " +
            ", ".join(f"{n} {v}" for v, n in counts.items() if n) + ".")
    if "smoke" in prof:
        line += (" Smoke-profile data are a pipeline check with tiny budgets: their claims are marked "
                 f"`{SMOKE}` and none is reported as a reproduction.")
    return line


def section(notebook: str, data_dir="data") -> str:
    """Markdown for the closing cell of an experiment notebook: its claims' rows of the audit."""
    if notebook not in NOTEBOOK_CLAIMS:
        raise ValueError(f"unknown notebook {notebook!r}; known: {', '.join(NOTEBOOK_CLAIMS)}")
    cl = claims(data_dir, ids=NOTEBOOK_CLAIMS[notebook])
    return (f"**Claim audit** (rules and every claim: notebook 08). {summary_line(cl)}\n\n" + markdown(cl))


def rung_markdown(claims: list[dict], rung: str) -> str:
    """One ladder rung: the claim, verdict and reason, its supporting claims and their numbers."""
    by = {c["id"]: c for c in claims}
    r = by[rung]
    lines = [f"**{rung}: {r['claim']}.** Paper: {r['paper']['text']}.",
             "", f"Verdict: {_verdict_cell(r)}.", "", f"Rule: {r['rule']}", ""]
    sub = [by[s] for s in r.get("supports", []) if s in by]
    if "check" in r:
        lines += [f"Implementation check: {r['check']}", ""]
    if sub:
        lines.append(markdown(sub))
    rows = [x for s in sub for x in s.get("comparison", [])]
    if rows:
        lines += ["| quantity | paper | ours | 95 % interval | seeds | ours − paper |", "|---|---|---|---|---|---|"]
        for x in rows:
            ours = _f(x["ours_mean"]) + (f" ± {_f(x['ours_std'])}" if x.get("ours_std") is not None else "")
            iv = x.get("interval") or {}
            ci = f"[{_f(iv['low'])}, {_f(iv['high'])}] ({iv['method']})" if iv.get("low") is not None else "—"
            lines.append(f"| {_cell(x['quantity'])} | {_cell(x['paper'])} | {ours} | {ci} | {x['n_seeds']} | "
                         f"{_f(x['difference'])} |")
        lines.append("")
    return "\n".join(lines)


def ledger_markdown(reference_dir=None) -> str:
    """The missing-evidence ledger and the paper-internal checks, as Markdown."""
    lines = ["**What the authors' published material lacks** (facts about their public repository, protocol §6):", ""]
    lines += [f"- {x}" for x in ledger(reference_dir)]
    lines += ["", "**The paper's numbers checked against each other** (recomputed from data/paper_reported.json):", ""]
    for c in paper_checks(reference_dir):
        mark = {True: "consistent", False: "**inconsistent**", None: "note"}[c["consistent"]]
        lines.append(f"- {c['check']}: {c['result']} ({mark}).")
    return "\n".join(lines) + "\n"


def results_markdown(claims: list[dict], reference_dir=None, rules: bool = True) -> str:
    """`figures/claims.md` (rules: True) and the README results section (rules: False, a compact
    table pointing to the rules): intro line, claims table, ledger."""
    where = "" if rules else ("The rule behind each verdict is in [`figures/claims.md`](figures/claims.md) "
                              "and [notebook 08](notebooks/executed/08_claim_audit.ipynb). ")
    return ("Generated by `notebooks/08_claim_audit` (`python -m uwm audit`) from the data files and the paper's "
            "numbers in `data/paper_reported.json`; do not edit by hand. " + summary_line(claims) + " " + where
            + "\n\n" + markdown(claims, rules=rules) + "\n" + robustness_markdown(claims) + "\n"
            + ledger_markdown(reference_dir))


def write_outputs(claims: list[dict], figures_dir) -> list[Path]:
    """Write `claims.md` and `claims.json` (a list of objects) into `figures_dir`, atomically."""
    figures_dir = Path(figures_dir)
    md = provenance.atomic_write_text(figures_dir / "claims.md", results_markdown(claims))
    js = provenance.atomic_write_json(figures_dir / "claims.json", _clean(claims))
    return [md, js]


def is_committed(data_dir) -> bool:
    """True when `data_dir` is the committed `data/` folder (the only data the README shows)."""
    try:
        return Path(data_dir).resolve() == paths.DATA.resolve()
    except OSError:
        return False


def replace_readme_block(markers: tuple[str, str], body: str, readme_path=paths.README) -> Path:
    """Replace the text between one pair of `markers` in the README, atomically; the rest is untouched."""
    path = Path(readme_path)
    text = path.read_text(encoding="utf-8")
    start, end = markers
    i, j = text.find(start), text.find(end)
    if i < 0 or j < 0 or j < i or text.count(start) != 1 or text.count(end) != 1:
        raise ValueError(f"{datafile.display_path(path)} needs exactly one {start} ... {end} pair")
    new = text[: i + len(start)] + "\n" + body + text[j:]
    if new != text:
        provenance.atomic_write_text(path, new)
    return path


def update_readme(claims: list[dict], readme_path=paths.README) -> Path:
    """Regenerate the README's results section (between `MARKERS`), atomically; the rest is untouched.

    Refuses smoke-profile claims: the README shows the committed paper-profile data only."""
    if "smoke" in profiles(claims):
        raise ValueError("refusing to write smoke-profile claims into the README")
    return replace_readme_block(MARKERS, results_markdown(claims, rules=False), readme_path)


COST_MARKERS = ("<!-- cost:start -->", "<!-- cost:end -->")


def cost_markdown(data_dir) -> str:
    """What retraining cost on the machine that wrote `data_dir`: `runs.json` (`make data`) and
    `bench.json` (`make bench`). Says so when either is missing."""
    data_dir = Path(data_dir)
    out = []
    runs = _read_optional(data_dir / "runs.json")
    if runs:
        sm, pv = runs["summary"], runs["provenance"]
        walls = sm.get("experiment_wall_time_s", {})
        first = [k for k in experiments.VALIDATION if k in walls]  # they train, on the validation seeds
        per = ", ".join(f"{k} {v:.0f} s" for k, v in walls.items() if k not in first)
        if first:
            per += ("; before all that, the validation experiments, which train on the validation seeds: "
                    + ", ".join(f"{k} {walls[k]:.0f} s" for k in first))
        sizes = [r.get("ensemble_size", 1) for r in runs.get("rows", [])]
        ens = sum(1 for n in sizes if n > 1)
        out.append(f"- `make data` ({pv['command']}, git {pv['git_commit']}): {sm['runs']} training runs"
                   + (f" ({ens} of them in ensembles)" if ens else "") + ", "
                   f"{sm['trained']} trained and {sm['cached']} found in the run cache"
                   + (f", on a machine with {sm['cpu_count']} CPUs" if sm.get("cpu_count") else "")
                   + f": **{sm['wall_time_s'] / 60:.1f} min** wall in all, of which "
                   f"{sm['training_wall_time_s'] / 60:.1f} min training (the runs' own times add up to "
                   f"{sm['training_time_s_summed'] / 60:.1f} min on one core each) and then each experiment's "
                   f"evaluation from the cache: {per}.")
    else:
        out.append("- No `runs.json` here: `make data` writes it (runs, cache hits, wall time).")
    bench = _read_optional(data_dir / "bench.json")
    if bench:
        m, cfg = bench["median"], bench["config"]
        out.append(f"- One training step (`make bench`, batch {cfg['batch']}, context {cfg['context']}, "
                   f"k = {cfg['k']}, {cfg['threads']} thread, median of {cfg['repeats']}): UWM-JEPA "
                   f"{m['uwm_ms_per_step']:.2f} ms, LSTM-JEPA {m['lstm_ms_per_step']:.2f} ms, ratio "
                   f"**{m['ratio_uwm_over_lstm']:.2f}**; a 30-step blind rollout of "
                   f"{cfg['rollout_states']} states {m['uwm_ms_per_rollout30']:.2f} ms.")
        ph = bench.get("phases_ms")
        if ph:
            top = sorted(ph["uwm"], key=lambda k: -ph["uwm"][k])[:3]
            out.append("- Where UWM-JEPA's step goes (ms, UWM / LSTM): "
                       + ", ".join(f"{k} {ph['uwm'][k]:.2f} / {ph['lstm'][k]:.2f}" for k in top) + ".")
        ens = bench.get("ensemble") or []
        if ens:
            per = {}
            for r in ens:
                per.setdefault(r["model"], {})[r["size"]] = r["ms_per_run_step"]
            out.append("- Per run in an ensemble (ms per run-step, and the share of a lone run's): " + "; ".join(
                f"{'UWM-JEPA' if m == 'uwm' else 'LSTM-JEPA'} " + ", ".join(
                    f"S = {n}: {v:.2f} ({v / sizes[1]:.2f}×)" if 1 in sizes else f"S = {n}: {v:.2f}"
                    for n, v in sorted(sizes.items())) for m, sizes in per.items()) + ".")
    else:
        out.append("- No `bench.json` here: `make bench` writes it.")
    return "\n".join(out) + "\n"


def _read_optional(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def main(data_dir="data", as_json=False, strict=False, figures_dir=None) -> int:
    """`python -m uwm audit`: print the table (or JSON), optionally write claims.md/json.

    Returns 1 under `strict` when any claim is `not reproduced`, else 0."""
    cl = claims(data_dir)
    if as_json:
        print(json.dumps(_clean(cl), indent=1, ensure_ascii=False))
    else:
        print(f"Claim audit of {datafile.display_path(Path(data_dir))}. {summary_line(cl)}\n")
        print(markdown(cl))
    if figures_dir is not None:
        for p in write_outputs(cl, figures_dir):
            logging.getLogger(__name__).info("wrote %s", datafile.display_path(p))
    if strict and any(c["verdict"] == NOT_REPRODUCED for c in cl):
        return 1
    return 0
