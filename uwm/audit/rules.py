"""The vocabulary of the claims' rules: claims, findings, verdicts, the paper's numbers, the
evidence, and the helpers every rule shares. Each experiment's rules live in its own
`uwm/experiments/<name>/claims.py` and register here (`register_claim`); `uwm.audit` evaluates them.

It imports nothing of the audit's evaluation, and the package's `__init__` loads the evaluation
only when one of its names is first used: a claims module imports this vocabulary without
importing the evaluation, which imports every claims module."""
from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import stats

from .. import datafile, numbers, paths, schemas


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
    """Evidence the rule needs was never produced: the rows of a model, protocol, horizon or
    condition the claim is about, or seeds enough for its test. The claim gets `no data`, with
    this reason (as it does when an evidence file is absent). Never for what a present file holds
    wrongly: that is `Invalid`."""


class Invalid(ValueError):
    """A present data file holds something a rule cannot judge: a key the rule needs is absent,
    a value is of the wrong kind or impossible. The audit stops with one sentence (`AuditError`,
    exit status 2); it is never `no data`."""


class MissingKey(Invalid, Missing):
    """A key the rule needs is absent from a present file: `Invalid` for the audit. Also a
    `Missing`, so that a helper reading an optional record (the ladder's recorded checks) can
    still say "not recorded" when it catches it."""


class AuditError(datafile.DataFileError):
    """The audit cannot judge a claim on files that exist: one sentence naming the files, the
    claim and what is wrong, with the fix; `python -m uwm audit` prints it and exits with 2."""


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


def register_claim(id, claim, notebook, evidence=(), paper=(), supports=(), note=""):
    """The decorator of a claim's rule: registers `Claim(id, …)` with the rule into `REGISTRY`."""
    def register(fn):
        REGISTRY[id] = Claim(id, claim, notebook, tuple(evidence), tuple(paper), fn, tuple(supports), note)
        return fn
    return register


def register_rung(id, claim, supports, paper=(), evidence=(), check=None, note=""):
    """Register a ladder rung, derived from the claims it `supports` (and its own `check`, if any)."""
    REGISTRY[id] = Claim(id, claim, "10_claim_audit", tuple(evidence), tuple(paper), check,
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
            raise MissingKey(f"data/paper_reported.json has no entry `{pid}`")
        return self.rows[pid]

    def num(self, pid: str) -> float:
        """The mean (or value) of an entry."""
        r = self.row(pid)
        v = r.get("mean", r.get("value"))
        if not isinstance(v, (int, float)):
            raise Invalid(f"data/paper_reported.json entry `{pid}` has no number")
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
    """The loaded evidence files of one claim; a lookup of an absent key raises `MissingKey`
    (an error, not `no data`)."""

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
            raise Invalid(f"{name}.json is not among this claim's evidence")
        node = self.files[name]
        if path is None:
            return node
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                raise MissingKey(f"{name}.json has no `{path}`")
            node = node[part]
        return node

    def rows(self, name: str, key: str = "rows", **match) -> list[dict]:
        rows = self.get(name, key)
        if not isinstance(rows, list):
            raise Invalid(f"{name}.json: `{key}` is not a list")
        return [r for r in rows if isinstance(r, dict) and all(r.get(k) == v for k, v in match.items())]


def dig(obj, path: str):
    """obj at the dotted `path` ("config.n_eval"), None where a part of it is absent."""
    for part in path.split("."):
        if not isinstance(obj, dict) or part not in obj:
            return None
        obj = obj[part]
    return obj


def finite_value(v, what: str) -> float:
    """`v` as a float; ValueError for a missing, non-numeric or non-finite value, which a rule
    must never skip (the verdict and its seed list would silently cover fewer seeds)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{what} is {'missing' if v is None else repr(v)}, not a finite number")
    return float(v)


def optional_value(v, what: str) -> float | None:
    """None for an absent value, else `finite_value`."""
    return None if v is None else finite_value(v, what)


def all_or_none(values: list, what: str) -> list:
    """`values` unchanged when all or none are None; ValueError when only some are."""
    if any(v is None for v in values) and not all(v is None for v in values):
        raise ValueError(f"{what} is missing on some seeds only")
    return values


def seed_values(rows: list[dict], path: str, what: str) -> dict:
    """{seed: float} of `path` in each row; MissingKey when no row has it, ValueError when a row
    lacks it or holds something other than a finite number (both errors, never `no data`)."""
    vals = [(r.get("seed"), dig(r, path)) for r in rows]
    if all(v is None for _, v in vals):
        raise MissingKey(f"no {what} with `{path}` in the data")
    return {seed: finite_value(v, f"`{path}` of {what} (seed {seed})") for seed, v in vals}


def first_key(d: dict, keys) -> str | None:
    """The first of `keys` that `d` has (None when it has none)."""
    return next((k for k in keys if isinstance(d, dict) and k in d), None)


# =============================================================================== statistics

mean_std = functools.partial(numbers.mean_std, missing="keep")
"""Mean and sample std (ddof = 1; None for one value; a non-finite seed is kept, not skipped)."""


def welch_p(a, b, alternative: str = "two-sided") -> float | None:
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


def above_rate(acc: float, n: int, rate: float) -> bool:
    """Accuracy `acc` on `n` examples significantly above `rate` (one-sided binomial test)."""
    if not 0 < rate < 1:
        return acc > rate
    k = int(round(acc * n))
    return bool(stats.binomtest(k, n, rate, alternative="greater").pvalue < ALPHA)


def same_order(ours: float, paper: float) -> bool:
    """Rough magnitude: both positive and within `HALF_DECADE` of each other on a log10 scale."""
    if ours <= 0 or paper <= 0:
        return False
    return abs(math.log10(ours / paper)) < HALF_DECADE


def fmt(x) -> str:
    """A number as text, by the one rule of tables and prose (`uwm.numbers.fmt`)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return numbers.MISSING
    return numbers.fmt(x)


pm = functools.partial(numbers.pm, missing="keep")
"""Mean ± std as text, a non-finite seed kept (`mean_std`)."""


def seeds_text(seeds) -> str:
    """"seeds 1, 2, 3" (sorted, each once; "" when there is none)."""
    seeds = sorted({s for s in seeds if s is not None}, key=lambda s: (str(type(s)), s))
    if not seeds:
        return ""
    return f"seed{'s' if len(seeds) > 1 else ''} {', '.join(str(s) for s in seeds)}"


def compare(P: Paper, pid: str, values, quantity: str | None = None) -> dict:
    """One paper-vs-ours comparison: the paper's entry and our per-seed values."""
    vals = list(values.values()) if isinstance(values, dict) else list(values)
    m, s = mean_std(vals) if vals else (None, None)
    r = P.rows.get(pid, {})
    paper_mean = r.get("mean", r.get("value"))
    return {"paper_id": pid, "quantity": quantity or r.get("quantity", pid), "paper": P.text(pid),
            "paper_mean": paper_mean if isinstance(paper_mean, (int, float)) else None,
            "ours_mean": m, "ours_std": s, "n_seeds": len(vals),
            "difference": (m - paper_mean) if isinstance(paper_mean, (int, float)) and m is not None else None,
            "values": vals}


def verdict_all_some(n_ok: int, n: int) -> str:
    """Reproduced when all `n` parts hold, partly when some do, not reproduced when none does."""
    return REPRODUCED if n_ok == n and n > 0 else PARTLY if n_ok > 0 else NOT_REPRODUCED


def indicator_rows(D: Data, name: str, key: str, model: str | None = None, **match) -> list[dict]:
    """The indicator rows (those with `conditions`) under `key` of file `name`, of `model` if given."""
    rows = [r for r in D.rows(name, key, **match) if isinstance(r.get("conditions"), dict)]
    return [r for r in rows if model is None or r.get("model") == model]


def accuracy(r: dict, paper_key: str):
    """Accuracy of a paper condition (correct / none / shuffled / wrong) in an indicator row."""
    keys = {"shuffled": SHUFFLED, "none": ("none", "no_action")}.get(paper_key, (paper_key,))
    k = first_key(r["conditions"], keys)
    v = dig(r["conditions"].get(k, {}), "accuracy") if k else None
    return optional_value(v, f"accuracy of condition {k}")


def eval_size(r: dict, D: Data, name: str) -> int:
    """The evaluation-set size of indicator row `r`: its `n_eval`, the file's, or its class counts."""
    n = r.get("n_eval")
    if not isinstance(n, int):
        n = dig(D.get(name), "config.n_eval")
    if not isinstance(n, int):
        counts = r.get("class_counts")
        n = sum(counts) if isinstance(counts, list) else None
    if not isinstance(n, int) or n <= 0:
        raise MissingKey(f"{name}.json gives no evaluation-set size (n_eval) for the indicator")
    return n


def majority_accuracy(r: dict, name: str) -> float:
    """The majority-class accuracy of indicator row `r` (recorded, or from its class counts)."""
    m = r.get("majority_accuracy")
    if not isinstance(m, (int, float)):
        counts = r.get("class_counts")
        if isinstance(counts, list) and sum(counts):
            return max(counts) / sum(counts)
        raise MissingKey(f"{name}.json indicator rows have no majority_accuracy / class_counts")
    return float(m)
