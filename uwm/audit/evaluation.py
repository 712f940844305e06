"""Evaluating the claims: each rule on its evidence, the rungs from their supports, the
universes a claim holds in, the seed subsets it is stable on, and the paper's own numbers."""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
import os
from pathlib import Path

import numpy as np
from scipy import stats

from .. import datafile, experiments
from .. import stats as ustats
from ..profiles import PAPER_SEEDS_3, PAPER_SEEDS_5
from .rules import (dig, AuditError, Claim, Data, Finding, Invalid, Missing, NO_DATA, NOT_REPRODUCED, Paper,
    PARTLY, REGISTRY, REPRODUCED, SMOKE, Validated)
from . import ladder  # noqa: F401  (registers the rungs)
from . import memo


def _register_claims() -> None:
    """Import every registered experiment's `claims` module: each registers its rules into
    `REGISTRY`, in the experiments' order (an experiment without claims has no such module)."""
    for name in experiments.REGISTRY:
        module = f"uwm.experiments.{name}.claims"
        if importlib.util.find_spec(module) is not None:
            importlib.import_module(module)


_register_claims()
LADDER = tuple(f"ladder-{i}" for i in range(1, 9))
_EXPERIMENT_ORDER = {f"uwm.experiments.{name}.claims": i for i, name in enumerate(experiments.REGISTRY)}
NUMBER_CLAIMS = tuple(sorted((k for k in REGISTRY if not k.startswith("ladder-")),  # stable: each module's own order
                             key=lambda k: _EXPERIMENT_ORDER[REGISTRY[k].rule.__module__]))
"""The number claims in the experiments' order, whichever claims module was imported first."""
ORDERED = LADDER + NUMBER_CLAIMS

NOTEBOOK_CLAIMS: dict[str, tuple] = {}
"""Which claims each experiment notebook's closing cell shows (`section`): the claims that the
experiment's `claims.py` registered with that notebook, in their order."""
for _id in NUMBER_CLAIMS:
    NOTEBOOK_CLAIMS[REGISTRY[_id].notebook] = NOTEBOOK_CLAIMS.get(REGISTRY[_id].notebook, ()) + (_id,)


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
        p = dig(obj, "provenance.profile")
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


def json_safe(x):
    """JSON-safe: numpy scalars to python, non-finite floats to None, tuple keys to str."""
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, (np.generic,)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _load_evidence(c: Claim, data_dir, cache: dict) -> tuple[dict, list[str], list[str]]:
    """The claim's evidence files (each loaded once per audit), the sentences of the absent ones
    (→ `no data`), and their profiles. A file that exists but is refused (unreadable, malformed,
    an impossible value) raises its `DataFileError`: it is an error, never `no data`."""
    files, absent, profiles = {}, [], []
    for name in c.evidence:
        if name not in cache:
            try:
                cache[name] = Validated(datafile.load(name, data_dir))
            except datafile.DataFileError as e:
                cache[name] = e
        got = cache[name]
        if isinstance(got, datafile.DataFileError):
            if not got.absent:
                raise got
            absent.append(str(got))
        else:
            files[name] = got
            profiles.append(_profile_of(got))
    return files, absent, profiles


def _rule_error(c: Claim, files: dict, data_dir, e: Exception, context: str = "") -> AuditError:
    """One sentence for a rule stopped by what its present evidence holds, with the fix."""
    names = list(files) or list(c.evidence)
    shown = ", ".join(_show_file(n, data_dir) for n in names)
    why = str(e) if isinstance(e, Invalid) else f"{type(e).__name__}: {e}"
    why = " ".join(why.split()).rstrip(".")
    fixes = (datafile.fix(names[0]) if len(names) == 1 else
             "fix them (" + ", ".join(f"{n}.json: {datafile.fix(n)}" for n in names) + ")")
    where = f" {context}" if context else ""
    return AuditError(f"{shown}: the rule of claim `{c.id}` cannot judge {'it' if len(names) == 1 else 'them'}"
                      f"{where} ({why}); {fixes}.", name=names[0] if names else None)


def _apply_rule(c: Claim, files: dict, P: Paper, data_dir="data", context: str = "") -> Finding:
    """The claim's rule on loaded evidence files (all of them, or restricted to a seed subset or
    a universe). `no data` only when the rule finds the evidence it needs absent (`Missing`: no
    rows of a model, protocol or horizon, too few seeds); anything else that stops it (a key it
    needs is absent, a value is of the wrong kind, any exception) raises `AuditError`."""
    try:
        return c.rule(Data(files), P)
    except Invalid as e:  # before Missing: a missing key (MissingKey) is both, and an error
        raise _rule_error(c, files, data_dir, e, context) from e
    except Missing as e:
        return Finding(NO_DATA, "—", str(e))
    except Exception as e:
        raise _rule_error(c, files, data_dir, e, context) from e


def _run_rule(c: Claim, data_dir, P: Paper, cache: dict) -> tuple[Finding, list[str]]:
    """Load the claim's evidence (once per audit) and apply its rule: `no data` when an evidence
    file is absent; a refused file or a rule stopped by its content raises."""
    files, absent, profiles = _load_evidence(c, data_dir, cache)
    if absent:
        return Finding(NO_DATA, "—", " ".join(absent)), profiles
    return _apply_rule(c, files, P, data_dir), profiles


def _evaluate(c: Claim, data_dir, P: Paper, cache: dict, done: dict) -> dict:
    out = {"id": c.id, "claim": c.claim, "kind": "rung" if c.is_rung else "number",
           "paper": P.block(c.paper, c.paper_note), "ours": _empty_ours(), "rule": _rule_text(c),
           "verdict": NO_DATA, "reason": "", "profile": "—", "notebook": c.notebook,
           "evidence": [_show_file(n, data_dir) for n in c.evidence]}
    parts, profiles, seeds, own = [], [], set(), None  # parts: (name, verdict, what the rule says)
    if c.rule is not None:
        own, profiles = _run_rule(c, data_dir, P, cache)
        out["ours"] = {"text": own.ours, "numbers": json_safe(own.numbers), "seeds": list(own.seeds)}
        if own.comparison:
            out["comparison"] = json_safe([{**x, "interval": ustats.interval(x.get("values", []))}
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
    - data_dir: folder holding some or all `EXP.json` files (absent ones give `no data` rows; a
      file that exists but is refused, or on which a rule stops, raises `DataFileError` /
      `AuditError`, one sentence: an error is never shown as `no data`).
    - ids: only these claims (and what their rungs need); default every claim.
    - reference_dir: where `paper_reported.json` is read; default the committed `uwm.paths.DATA`.

    **Returns:** a list of dicts with `id`, `claim`, `paper` {text, numbers}, `ours` {text,
    numbers, seeds}, `rule`, `verdict`, `reason`, `profile`, `notebook`, `evidence`, and for
    rungs `supports`; `rule_says` holds what the rule computed when `verdict` is a no-data
    marker (smoke data); `comparison` lists paper-vs-ours per quantity where they match; `check`
    holds a definitional rung's implementation check alone.
    """
    wanted = list(ORDERED if ids is None else ids)
    if os.environ.get(memo.ENV):  # a build's notebooks: the audit evaluated once (uwm.audit.memo)
        done = memo.read(os.environ[memo.ENV], data_dir, reference_dir)
        if done is not None:
            by = {c["id"]: c for c in done}
            return [by[i] for i in wanted if i in by]
    return compute(data_dir, ids, reference_dir)


def compute(data_dir="data", ids=None, reference_dir=None) -> list[dict]:
    """`claims` evaluated afresh, never read from a memo."""
    wanted = list(ORDERED if ids is None else ids)
    need = set(wanted) | {s for i in wanted if i in REGISTRY for s in REGISTRY[i].supports}
    try:
        P = Paper.load(reference_dir)
    except datafile.DataFileError as e:
        if not e.absent:
            raise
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
    """Each claim's rule applied, unchanged, in every universe of `data/multiverse.json` and in the
    regime experiment's calibrated universe (`data/regime.json`, its `universe`).

    A universe replaces the evidence files of the experiments it recomputed (03–05) by its own
    payloads and keeps the others, all restricted to that universe's seeds: the paper's three for
    the multiverse, the ten reporting seeds for the calibrated universe. The default universe is
    the committed data on the same seeds. A claim none of whose evidence a universe recomputes is
    not mapped (`holds_in` None): the same data in every universe would only repeat one verdict.
    A rung is derived in each universe from its supporting claims."""

    def __init__(self, data_dir, P: Paper, cache: dict, seeds: "SeedSubsets"):
        self.data_dir, self.P, self.cache, self.seeds = data_dir, P, cache, seeds
        self.mv = self._optional("multiverse")
        regime = self._optional("regime")
        self.regime = regime if regime and "universe" in regime else None
        self._worlds = self._make_worlds()
        self._memo: dict = {}

    def _optional(self, name: str) -> dict | None:
        try:
            return datafile.load(name, self.data_dir)
        except datafile.DataFileError as e:
            if not e.absent:
                raise
            return None

    def _make_worlds(self) -> list[dict]:
        """Every universe the claims are judged in: label, choices, payloads (None: the committed
        data), seeds, the file it comes from, and whether it is a row of `holds_in` (the default
        on the reporting seeds is only the calibrated universe's comparison)."""
        out = []
        if self.mv is not None:
            seeds = list(self.mv["seeds"])
            out.append({"label": "default", "choices": self.mv["default"], "data": None, "seeds": seeds,
                        "file": self.mv, "row": True})
            out += [{"label": u["label"], "choices": u["choices"], "data": u["data"], "seeds": seeds,
                     "file": self.mv, "row": True} for u in self.mv["universes"]]
        if self.regime is not None:
            u = self.regime["universe"]
            out.append({"label": "default", "choices": u["default"], "data": None, "seeds": list(u["seeds"]),
                        "file": self.regime, "row": False, "regime_default": True})
            out.append({"label": u["label"], "choices": u["choices"], "data": u["data"], "seeds": list(u["seeds"]),
                        "file": self.regime, "row": True, "regime": True})
        return out

    def mapped(self, cid: str) -> bool:
        c = REGISTRY[cid]
        if c.is_rung:
            return any(self.mapped(s) for s in c.supports)
        redone = {n for w in self._worlds if w["data"] for n in w["data"]}
        return bool(set(c.evidence) & redone)

    def _files(self, c: Claim, world: dict) -> dict | None:
        files, absent, _ = _load_evidence(c, self.data_dir, self.cache)
        if absent:  # an evidence file does not exist: this claim has no data in any universe
            return None
        keep, data, src = frozenset(world["seeds"]), world["data"], world["file"]
        out = {}
        for n, f in files.items():
            if data is not None and n in data:  # validated with its universe's file, as its own experiment
                out[n] = Validated({"experiment": n, "profile": src["profile"],
                                    "provenance": src["provenance"], **data[n]})
            else:
                cut = ustats.restrict(f, ustats.file_seeds(f), keep)
                out[n] = Validated(cut) if isinstance(f, Validated) else cut
        return out

    def finding(self, cid: str, i: int) -> Finding:
        key = (cid, i)
        if key not in self._memo:
            c = REGISTRY[cid]
            world = self._worlds[i]
            if c.is_rung:
                parts = [self.finding(s, i).verdict for s in c.supports]
                if c.rule is not None:
                    parts.insert(0, self.seeds._own_check(c))
                v = NO_DATA if NO_DATA in parts else _combine(parts)
                self._memo[key] = Finding(v, "", "derived from " + ", ".join(c.supports))
            else:
                files = self._files(c, world)
                self._memo[key] = (Finding(NO_DATA, "—", "no data") if files is None else
                                   _apply_rule(c, files, self.P, self.data_dir, f"in the universe {world['label']}"))
        return self._memo[key]

    def _row(self, cid: str, i: int, head) -> dict:
        world, f = self._worlds[i], self.finding(cid, i)
        row = {"label": world["label"], "choices": world["choices"], "seeds": world["seeds"], "verdict": f.verdict}
        x = next((x for x in f.comparison if x.get("paper_id") == head), None) if head else None
        if x is not None and x.get("values"):
            vals = [float(v) for v in x["values"]]
            row.update(statistic=x["quantity"], values=vals, mean=sum(vals) / len(vals))
        return row

    def holds_in(self, cid: str) -> dict | None:
        """{"reproduced": n, "tried": m, "universes": [...], "regime": {...}}: each universe's
        verdict and, where the claim has a headline statistic, its per-seed values and mean there;
        `regime` sets the calibrated universe's verdict beside the default's on the same seeds."""
        if not self._worlds or not self.mapped(cid):
            return None
        head = (self.seeds.done[cid].get("interval") or {}).get("paper_id")
        pairs = [(w, self._row(cid, i, head)) for i, w in enumerate(self._worlds) if w["row"]]
        pairs = [(w, r) for w, r in pairs if r["verdict"] != NO_DATA]  # a universe without the claim's data did not try it
        if not pairs:
            return None
        rows = [r for _, r in pairs]
        # the counts are the multiverse's (its universes on its seeds); the calibrated universe,
        # on other seeds, is a row of `universes` and is set beside the default in `regime`
        multi = [r for w, r in pairs if not w.get("regime")]
        out = {"reproduced": sum(r["verdict"] == REPRODUCED for r in multi), "tried": len(multi),
               "seeds": list(self.mv["seeds"]) if self.mv else [], "universes": rows}
        if self.regime is not None:
            i = next(i for i, w in enumerate(self._worlds) if w.get("regime"))
            j = next(i for i, w in enumerate(self._worlds) if w.get("regime_default"))
            calibrated, default = self._row(cid, i, head), self._row(cid, j, head)
            if calibrated["verdict"] != NO_DATA:
                out["regime"] = {"label": calibrated["label"], "seeds": calibrated["seeds"],
                                 "verdict": calibrated["verdict"], "default_verdict": default["verdict"],
                                 **{k: calibrated[k] for k in ("statistic", "mean") if k in calibrated},
                                 **({"default_mean": default["mean"]} if "mean" in default else {})}
        return out


# =============================================================================== verdicts on seed subsets

def paper_seeds(c: Claim) -> tuple:
    """The seeds the paper reports a claim on: five for the context probe, three otherwise."""
    return PAPER_SEEDS_5 if "context_probe" in c.evidence else PAPER_SEEDS_3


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
            files, absent, _ = _load_evidence(c, self.data_dir, self.cache)
            if absent:
                v = NO_DATA
            else:
                seeds = ""
                if keep is not None and self._resampled(cid):
                    files = {n: self._file(n, f, keep) for n, f in files.items()}
                    seeds = f"on the seeds {', '.join(map(str, sorted(keep, key=str)))}"
                v = _apply_rule(c, files, self.P, self.data_dir, seeds).verdict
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
