"""The authors' published result files (`data/authors/`): read, checked and recomputed.

The paper's authors published aggregated result files (Apache-2.0) but no code; a byte-for-byte
copy is in `data/authors/` (where it came from: `data/authors/README.md`). This module reads
them and recomputes from them every number that `data/paper_reported.json` takes from them
(`FROM_RECORDS`, the entries whose `source` is not "paper"), and the paper's own typed numbers
that the files stand behind (`PAPER_CHECKS`), so that none of them rests on transcription alone
(`tests/test_authors.py`; `python -m uwm.authors` prints the comparison).

Per-seed values, for a test against the authors' seeds:

    values("multiseed_heldout_probe.json", "r2", model="uwm")   # five floats, file order
    by_seed("multiseed_cf.json", "h1_over_h0")                  # {42: ..., 123: ..., 456: ...}
    record("multiseed_cf.json", seed=42)                        # one row
    get("retention_3panel.json", "agg.uwm.delta.1")             # [mean, std]: no per-seed values

A nested field is dotted (`"conditions.correct.accuracy"`); so is a keyword that matches one,
written with `__` (`config__hidden_size=63`). Nothing here imports torch: the audit reads it.

Two conventions are inferred from the files, not assumed:

- **std**: the paper's "±" and the authors' own aggregates are sample standard deviations over
  seeds (`DDOF` = 1): every typed std of the paper that the files stand behind matches ddof 1 at
  its printed precision, and ddof 0 does not (`std_conventions`).
- **commutator**: the authors' `comm_relative` (`actionctrl_multiseed.json`) is
  `comm_norm / (2 · ‖H0‖ · ‖H1‖)`, with ‖H0‖, ‖H1‖ the same seed's `h0_norm`, `h1_norm` in
  `multiseed_cf.json`, to five significant digits on every seed (`commutator_convention`); the
  paper prints it as ‖[H0,H1]‖/(‖H0‖‖H1‖) without the 2. `commutator_scale()` is that 2.
"""
from __future__ import annotations

import argparse
import copy
import csv
import functools
import hashlib
import json
import logging
import math
import re
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from . import paths

log = logging.getLogger("uwm")

DIR = paths.DATA / "authors"
REPOSITORY = "santoshkumarradha/uwm-jepa"
FOLDER = "experiments/data/"
COMMIT = "1ef57359fac031f725632c13668db4868d63459b"
COPIED = "2026-05-24"

SHA256 = {
    "LICENSE": "c71d239df91726fc519c6eb72d318ec65820627232b2f796219e87dcf35d0ab4",
    "ablation_full_state_probe.json": "ad97ac0fcb422c70e084581950c058d1cabcb73fce8ff38435f2dc077ffca458",
    "ablation_lstm_cf_indicator.json": "82acb06b1dd618913c3621344fd65afb8215dac8f2f6f7b5861ca7de4a1d31d8",
    "ablation_lstm_cf_summary.json": "bfe92ccd347c4a2cea1972382249d9d1cf23036ed1a1ca351faa364436552649",
    "ablation_supervised_indicator.json": "dc4df0e4344b459248805119d7cc6904a566487868b6c6dc39e3a7f24506a78e",
    "actionctrl_multiseed.json": "b0649e6650af795ebf113aabfe4463424ff470cdb4a33dd12d94ebe5c3cc32a7",
    "fairhorizon_retrieval.json": "703ca6e69e79bf09751e9ac40a46450f8821c3d047dbf08f3345abf983366e21",
    "indicator.json": "58ca9cefe14967223e8ebfe93efda3db4506a8bd02b8b068c0d27b4804594e38",
    "indicator_lstm_cf_diagnostics.json": "82c24fe5b34881cddbdd20a9080618a9ad213097aa9a70f1474a91f632ed9471",
    "invariants.csv": "387940d3e946fd897f6b34dd11afe951d9ec3c5d3bfbecdb3ee3ea2fc1aaceb6",
    "multiseed_cf.json": "f27f89c1d20b7cce7e79906bc11c2df393ab013ed7fd63c0154a272a98f88331",
    "multiseed_dashboard.json": "1c18e212f05e1eb5a996e531e334940a18f99347074d6c08c9c8e48f213a3c5f",
    "multiseed_heldout_probe.json": "cbc234dc9b2f75bbdac4086130e67ffb8dec595527fbdabc2cd6547f264118a7",
    "residual_predictor_retrieval.json": "f8123575ced1c709cb369cbd07c699b5150c94de331a34ec516db36139f55a86",
    "retention_3panel.json": "194314bf217372bc8e41090cae6320619156feba89ef2e2809bc6be2ed4aee7a",
}
"""sha256 of every file copied from the authors' folder (their LICENSE included), as copied."""

OURS = ("README.md",)
"""The files of `data/authors/` that are ours, not the authors'."""

ROWS = {
    "ablation_full_state_probe.json": "rows",
    "ablation_lstm_cf_indicator.json": "rows",
    "ablation_lstm_cf_summary.json": "",  # the file is the list
    "ablation_supervised_indicator.json": "rows",
    "actionctrl_multiseed.json": "rows",
    "fairhorizon_retrieval.json": "rows",
    "indicator.json": "rows",
    "indicator_lstm_cf_diagnostics.json": "rows",
    "invariants.csv": "",  # one row per rollout step k, no seeds
    "multiseed_cf.json": "rows",
    "multiseed_dashboard.json": "records",
    "multiseed_heldout_probe.json": "rows",
    "residual_predictor_retrieval.json": "rows",
}
"""Where each file keeps its rows; `retention_3panel.json` has none (means and stds only)."""

SEED = {"ablation_supervised_indicator.json": "config.seed", "ablation_lstm_cf_summary.json": "job.seed"}
"""The seed field of a file's rows, where it is not `seed`."""

DDOF = 1
"""The std convention of the paper and of the authors' aggregates (sample std; `std_conventions`)."""

PAPER_LSTM_CF_HIDDEN = 12
"""Hidden size of the paper's LSTM-JEPA-CF (protocol §3), the first configuration of the
authors' tuning grid (Table S2): the rows of `ablation_lstm_cf_indicator.json` that are that model."""


# ============================================================================== reading

def path(name: str) -> Path:
    return DIR / name


@functools.lru_cache(maxsize=None)
def _load(name: str):
    p = path(name)
    if name.endswith(".csv"):
        with open(p, newline="", encoding="utf-8") as f:
            return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return json.loads(p.read_text(encoding="utf-8"))


def load(name: str):
    """The parsed file (a copy: the cache stays as read); a CSV as a list of {column: float}."""
    return copy.deepcopy(_load(name))


def _dig(obj, dotted: str):
    for part in dotted.split(".") if dotted else ():
        if isinstance(obj, list) and part.isdigit():
            obj = obj[int(part)]
        elif isinstance(obj, dict) and part in obj:
            obj = obj[part]
        else:
            raise KeyError(dotted)
    return obj


def get(name: str, dotted: str = ""):
    """The value at `dotted` in file `name` (a copy)."""
    return copy.deepcopy(_dig(_load(name), dotted))


def _seed(name: str, row: dict) -> int:
    s = _dig(row, SEED.get(name, "seed"))
    return int(s) if float(s).is_integer() else s


def _matches(row: dict, match: dict) -> bool:
    for k, want in match.items():
        try:
            got = _dig(row, k.replace("__", "."))
        except KeyError:
            return False
        if got != want:
            return False
    return True


def rows(name: str, **match) -> list[dict]:
    """The rows of file `name` (in file order) whose fields equal `match` (copies)."""
    if name not in ROWS:
        raise KeyError(f"data/authors/{name} has no per-seed rows (read it with `get`)")
    return [copy.deepcopy(r) for r in _dig(_load(name), ROWS[name]) if _matches(r, match)]


def record(name: str, **match) -> dict:
    """The one row of file `name` matching `match`; LookupError when none or several do."""
    found = rows(name, **match)
    if len(found) != 1:
        raise LookupError(f"data/authors/{name}: {len(found)} rows match {match}, not one")
    return found[0]


def values(name: str, field: str, **match) -> list[float]:
    """`field` of every row matching `match`, in file order, as floats. A matching row without
    the field raises KeyError: a value is never dropped."""
    out = []
    for r in rows(name, **match):
        v = _dig(r, field)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise TypeError(f"data/authors/{name}: `{field}` is {v!r}, not a number")
        out.append(float(v))
    if not out:
        raise LookupError(f"data/authors/{name}: no row matches {match}")
    return out


def raw(name: str, field: str, **match) -> list:
    """`field` of every row matching `match`, in file order, as stored (an int stays an int)."""
    return [_dig(r, field) for r in rows(name, **match)]


def by_seed(name: str, field: str, **match) -> dict:
    """{seed: `field`} over the rows matching `match` (one row per seed, else ValueError)."""
    pairs = [(_seed(name, r), v) for r, v in zip(rows(name, **match), values(name, field, **match))]
    out = dict(pairs)
    if len(out) != len(pairs):
        raise ValueError(f"data/authors/{name}: several rows per seed match {match}; narrow the match")
    return out


def seeds(name: str, **match) -> list:
    return [_seed(name, r) for r in rows(name, **match)]


def mean_std(xs, ddof: int = DDOF) -> tuple[float, float]:
    v = np.asarray(list(xs), float)
    return float(v.mean()), float(v.std(ddof=ddof))


def summary(name: str, field: str, ddof: int = DDOF, **match) -> dict:
    """Mean, std and count of `field` over the rows matching `match`."""
    v = values(name, field, **match)
    m, s = mean_std(v, ddof)
    return {"mean": m, "std": s, "n": len(v)}


def welch_p(a, b) -> float:
    """Two-sided Welch t-test p of a against b (scipy, unequal variances)."""
    return float(stats.ttest_ind(list(a), list(b), equal_var=False).pvalue)


def verify() -> list[str]:
    """Problems with `data/authors/` (missing, changed or unexpected files); [] when it is as copied."""
    problems = []
    for name, digest in SHA256.items():
        p = path(name)
        if not p.is_file():
            problems.append(f"data/authors/{name} is missing")
        elif hashlib.sha256(p.read_bytes()).hexdigest() != digest:
            problems.append(f"data/authors/{name} differs from the authors' file (sha256)")
    extra = sorted(p.name for p in DIR.iterdir() if p.name not in SHA256 and p.name not in OURS) if DIR.is_dir() else []
    problems += [f"data/authors/{n} is not one of the authors' files" for n in extra]
    return problems


# ============================================================================== the commutator

def commutator_convention() -> list[dict]:
    """Per seed: the authors' comm_norm and comm_relative (`actionctrl_multiseed.json`), the same
    seed's ‖H0‖, ‖H1‖ (`multiseed_cf.json`), and `scale` = comm_norm / (‖H0‖‖H1‖ comm_relative),
    the factor their normalisation puts in front of ‖H0‖‖H1‖. `same_models` says whether the two
    files' ‖H1‖/‖H0‖ agree (to float32 rounding), i.e. they describe the same checkpoints."""
    out = []
    for r in rows("actionctrl_multiseed.json"):
        s = _seed("actionctrl_multiseed.json", r)
        cf = record("multiseed_cf.json", seed=s)
        h0, h1 = cf["h0_norm"], cf["h1_norm"]
        out.append({"seed": s, "comm_norm": r["comm_norm"], "comm_relative": r["comm_relative"],
                    "h0_norm": h0, "h1_norm": h1, "unscaled": r["comm_norm"] / (h0 * h1),
                    "scale": r["comm_norm"] / (h0 * h1 * r["comm_relative"]),
                    "same_models": math.isclose(r["h1_over_h0"], h1 / h0, rel_tol=1e-6)})
    return out


def agree(a: float, b: float, digits: int) -> bool:
    """a and b agree to `digits` significant digits (half a unit of the last one, relative)."""
    return math.isclose(a, b, rel_tol=0.5 * 10.0 ** (1 - digits), abs_tol=0.0)


@functools.lru_cache(maxsize=None)
def commutator_scale(digits: int = 5) -> int:
    """The integer n with comm_relative = comm_norm / (n ‖H0‖ ‖H1‖) to `digits` significant
    digits on every seed of the authors' records (2); ValueError when there is none."""
    conv = commutator_convention()
    n = round(conv[0]["scale"])
    ok = n >= 1 and all(c["same_models"] and agree(c["comm_norm"] / (n * c["h0_norm"] * c["h1_norm"]),
                                                    c["comm_relative"], digits) for c in conv)
    if not ok:
        raise ValueError("the authors' comm_relative is not comm_norm / (n ‖H0‖‖H1‖) for one integer n "
                         f"to {digits} digits on every seed")
    return n


def to_authors_commutator(ratio: float) -> float:
    """Our ‖[H0,H1]‖_F / (‖H0‖_F ‖H1‖_F) in the authors' convention (their comm_relative)."""
    return ratio / commutator_scale()


# ============================================================================== recomputed numbers

def _lstm_cf_margins() -> list[float]:
    """Mean |logit margin| of every (checkpoint, condition) of the paper's LSTM-JEPA-CF whose 500
    predictions are all one class: its Table 2 checkpoints (`indicator_lstm_cf_diagnostics.json`)
    and its configuration's checkpoints in the tuning grid (`ablation_lstm_cf_indicator.json`)."""
    out = []
    for r in rows("indicator_lstm_cf_diagnostics.json"):
        out += [c["mean_abs_logit_margin"] for c in r["conditions"].values() if len(c["predicted_counts"]) == 1]
    for r in rows("ablation_lstm_cf_indicator.json", config__hidden_size=PAPER_LSTM_CF_HIDDEN):
        out += [c["mean_abs_margin"] for c in r["conditions"].values() if len(c["class_counts"]) == 1]
    return out


def _one(xs, what: str):
    """The single value all of `xs` share (a configuration constant); ValueError otherwise."""
    xs = list(xs)
    if not xs or any(x != xs[0] for x in xs):
        raise ValueError(f"the authors' records disagree on {what}: {sorted(set(map(repr, xs)))}")
    return xs[0]


def _jobs(field: str) -> list:
    return [j["job"][field] for j in _load("ablation_lstm_cf_summary.json")]


def _configs(field: str) -> list:
    return raw("ablation_lstm_cf_indicator.json", f"config.{field}")


def _paper_lstm_cf(field: str):
    return _one(raw("ablation_lstm_cf_indicator.json", f"config.{field}",
                    config__hidden_size=PAPER_LSTM_CF_HIDDEN), field)


def _retrieval_queries() -> int:
    """The smallest n with every top-1 retrieval rate of the two retrieval files a multiple of 1/n
    (to float32 rounding): the number of queries, each ranked against its own target among the
    same number of candidates (a square retrieval)."""
    rates = [v for name in ("fairhorizon_retrieval.json", "residual_predictor_retrieval.json")
             for r in _dig(_load(name), "rows") for k, v in r.items() if k.startswith("top1_")]
    for n in range(1, 10001):
        if all(abs(x * n - round(x * n)) < 1e-3 for x in rates):
            return n
    raise ValueError("the retrieval rates share no denominator up to 10000")


def _seed_list(name: str) -> list:
    return sorted(set(seeds(name)), key=seeds(name).index)


FROM_RECORDS = {
    # the three numbers of the authors' result files (protocol §5b)
    "context_probe.welch_p_from_seeds": lambda: {"value": welch_p(
        values("multiseed_heldout_probe.json", "r2", model="uwm"),
        values("multiseed_heldout_probe.json", "r2", model="lstm"))},
    "invariants.authors_purity": lambda: {"value": float(np.mean(values("invariants.csv", "purity")))},
    "indicator.lstm_cf.margin_range": lambda: {"range": [min(_lstm_cf_margins()), max(_lstm_cf_margins())]},
    # the setup values of the authors' configuration records (protocol §1-4)
    "setup.vocab_size": lambda: {"value": _one(_configs("vocab_size"), "vocab_size")},
    "setup.context_len": lambda: {"value": _one(
        _configs("context_len") + [_load(n)["context_len"] for n in (
            "ablation_full_state_probe.json", "ablation_lstm_cf_indicator.json", "ablation_supervised_indicator.json")],
        "context_len")},
    "setup.action_strength": lambda: {"value": _one(_configs("action_strength"), "action_strength")},
    "setup.latent_dim": lambda: {"value": _one(raw("ablation_full_state_probe.json", "latent_dim", model="uwm_cf"),
                                               "UWM-JEPA-CF's probe latent dimension")},
    "setup.tau": lambda: {"value": _one(_configs("ema_tau"), "ema_tau")},
    "setup.steps": lambda: {"value": _one(_configs("steps") + _jobs("steps"), "steps")},
    "setup.batch": lambda: {"value": _one(_configs("batch_size") + _jobs("batch_size"), "batch_size")},
    "setup.lr": lambda: {"value": _paper_lstm_cf("lr")},
    "setup.weight_decay": lambda: {"value": _one(_configs("weight_decay"), "weight_decay")},
    "setup.lstm_cf_parameters": lambda: {"value": _paper_lstm_cf("param_counts.total_trainable")},
    "setup.supervised_steps": lambda: {"value": _one(raw("ablation_supervised_indicator.json", "config.steps"),
                                                     "steps")},
    "setup.supervised_batch": lambda: {"value": _one(raw("ablation_supervised_indicator.json", "config.batch_size"),
                                                     "batch_size")},
    "setup.supervised_lr": lambda: {"value": _one(raw("ablation_supervised_indicator.json", "config.lr"), "lr")},
    "setup.seeds3": lambda: {"value": _one([_seed_list(n) for n in (
        "multiseed_cf.json", "actionctrl_multiseed.json", "indicator.json", "indicator_lstm_cf_diagnostics.json")],
        "seeds")},
    "setup.seeds5": lambda: {"value": _one([_load("multiseed_heldout_probe.json")["seeds"],
                                            _seed_list("multiseed_heldout_probe.json")], "seeds")},
    "setup.retrieval_candidates": lambda: {"value": _retrieval_queries()},
    "setup.context_probe_eval": lambda: {"value": _load("multiseed_heldout_probe.json")["n_eval"]},
    "setup.indicator_train": lambda: {"value": _load("ablation_lstm_cf_indicator.json")["n_decoder_train"]},
}
"""{paper_reported id: () -> its number(s) recomputed from the records}, for every entry of
`data/paper_reported.json` whose source is the authors' records rather than the paper."""


def _ms(name, field, ddof, **match) -> dict:
    m, s = mean_std(values(name, field, **match), ddof)
    return {"mean": m, "std": s}


def _agg(pair) -> dict:
    return {"mean": pair[0], "std": pair[1]}


def _drift(column: str) -> float:
    v = values("invariants.csv", column)
    return max(abs(x - v[0]) for x in v)


_BATTERY = {"correct": "correct", "reversed": "reversed", "base": "h1_zero", "wrong": "wrong",
            "shuffled": "shuffled", "negated": "negated"}
_INDICATOR = {"correct": "correct", "none": "no_action", "shuffled": "shuffled", "wrong": "wrong"}
_TUNING = (12, 32, 63, 255)
"""The hidden sizes of the LSTM-JEPA-CF tuning grid (Table S2); each row's lr is checked too."""


def _tuning(hidden: int, cond: str, ddof: int) -> dict:
    field = "decoder_target_eval_accuracy" if cond == "target" else f"conditions.{_INDICATOR[cond]}.accuracy"
    out = _ms("ablation_lstm_cf_indicator.json", field, ddof, config__hidden_size=hidden)
    out["lr"] = _one(raw("ablation_lstm_cf_indicator.json", "config.lr", config__hidden_size=hidden), "lr")
    return out


def _paper_checks() -> dict:
    c = {"h1h0.counterfactual": lambda d: _ms("multiseed_cf.json", "h1_over_h0", d),
         "commutator": lambda d: _ms("actionctrl_multiseed.json", "comm_relative", d)}
    for k, f in _BATTERY.items():
        c[f"hs.{k}"] = lambda d, f=f: _ms("actionctrl_multiseed.json", f, d)
    for model, key in (("uwm_cf", "uwm"), ("lstm_cf", "lstm")):
        for k, f in _INDICATOR.items():
            c[f"indicator.{model}.{k}"] = lambda d, key=key, f=f: _ms("indicator.json", f"{key}.{f}", d)
    c["abstract.indicator.uwm_cf"] = lambda d: {"value": _ms("indicator.json", "uwm.correct", d)["mean"]}
    c["abstract.indicator.lstm_cf"] = lambda d: {"value": _ms("indicator.json", "lstm.correct", d)["mean"]}
    c["indicator.correct_minus_wrong"] = lambda d: {"value": 100 * (_ms("indicator.json", "uwm.correct", d)["mean"]
                                                                    - _ms("indicator.json", "uwm.wrong", d)["mean"])}
    c["indicator.n_eval"] = lambda d: {"value": _one([_load("indicator.json")["N_EVAL"],
                                                      _load("indicator_lstm_cf_diagnostics.json")["n_eval"]], "n_eval")}
    for cls in ("0", "1"):
        c[f"indicator.class{cls}"] = lambda d, cls=cls: {
            "value": _load("indicator_lstm_cf_diagnostics.json")["class_counts"][cls]}
    c["indicator.lstm_cf.predicted_class0"] = lambda d: {"value": min(
        cond["predicted_counts"].get("0", 0) for r in rows("indicator_lstm_cf_diagnostics.json")
        for cond in r["conditions"].values())}
    for model in ("uwm", "lstm"):
        for k in ("1", "3", "5", "10", "20"):
            c[f"delta_r2.{model}.k{k}"] = lambda d, model=model, k=k: _agg(
                get("retention_3panel.json", f"agg.{model}.delta.{k}"))
    c["abstract.delta_r2.uwm_bound"] = lambda d: {"value": max(get("retention_3panel.json", f"agg.uwm.delta.{k}")[0]
                                                               for k in ("1", "3", "5"))}
    c["abstract.delta_r2.vector_k1"] = lambda d: {"value": get("retention_3panel.json", "agg.lstm.delta.1")[0]}
    c["abstract.delta_r2.vector_k3"] = lambda d: {"value": get("retention_3panel.json", "agg.lstm.delta.3")[0]}
    for ours, key in (("uwm", "uwm"), ("lstm", "lstm"), ("ortho", "ortho_rnn"), ("gru", "gru"), ("mlp", "mlp")):
        c[f"context_probe.{ours}"] = lambda d, key=key: _ms("multiseed_heldout_probe.json", "r2", d, model=key)
    c["context_probe.welch_p"] = lambda d: FROM_RECORDS["context_probe.welch_p_from_seeds"]()
    c["invariants.max_drift"] = lambda d: {"value": max(_drift("spec_drift"), _drift("purity"), _drift("entropy"))}
    c["invariants.max_drift_claim_map"] = lambda d: {"value": _drift("spec_drift")}
    c["invariants.n_steps"] = lambda d: {"value": int(max(values("invariants.csv", "k")))}
    for h in _TUNING:
        for cond in ("target", "correct", "wrong", "none", "shuffled"):
            c[f"lstm_cf_tuning.h{h}.{cond}"] = lambda d, h=h, cond=cond: _tuning(h, cond, d)
    c["lstm_cf_tuning.blind_correct_range"] = lambda d: {"range": [
        f(_tuning(h, "correct", d)["mean"] for h in _TUNING) for f in (min, max)]}
    c["lstm_cf_tuning.steps"] = lambda d: {"value": _one(_configs("steps"), "steps")}
    for h in (12, 63, 255):
        for cond in ("correct", "wrong"):
            c[f"supervised.h{h}.{cond}"] = lambda d, h=h, cond=cond: _ms(
                "ablation_supervised_indicator.json", f"conditions.{cond}.accuracy", d, config__hidden_size=h)
    fs, sign = "ablation_full_state_probe.json", "blind_velocity_sign_acc"
    c["full_state.uwm_cf.blind_mean_r2"] = lambda d: _ms(fs, "blind_r2.mean", d, model="uwm_cf")
    c["full_state.uwm_cf.blind_velocity_sign"] = lambda d: _ms(fs, sign, d, model="uwm_cf")
    c["full_state.lstm_cf_h63.target_mean_r2"] = lambda d: _ms(fs, "target_r2.mean", d, model="lstm_cf", hidden_size=63)
    c["full_state.lstm_cf_h63.blind_velocity_sign"] = lambda d: _ms(fs, sign, d, model="lstm_cf", hidden_size=63)
    c["setup.indicator_horizon"] = lambda d: {"value": _one(
        [_load("indicator.json")["K"], _load("indicator_lstm_cf_diagnostics.json")["k_horizon"]], "K")}
    c["setup.stride"] = lambda d: {"value": _one(_configs("obs_stride"), "obs_stride")}
    c["setup.trained_horizon"] = lambda d: {"value": _one(_configs("k_horizon"), "k_horizon")}
    c["setup.horizons"] = lambda d: {"value": _load("retention_3panel.json")["horizons"]}
    c["setup.retrieval_horizons"] = lambda d: {"value": _load("fairhorizon_retrieval.json")["horizons"]}
    c["setup.seeds_blind_action"] = lambda d: {"value": _one(
        [_load("actionctrl_multiseed.json")["n_seeds"], _load("multiseed_cf.json")["aggregate"]["n_seeds"]], "n_seeds")}
    c["setup.seeds_context"] = lambda d: {"value": len(_load("multiseed_heldout_probe.json")["seeds"])}
    return c


PAPER_CHECKS = _paper_checks()
"""{paper_reported id: (ddof) -> the number(s) recomputed from the records}, for the paper's own
typed numbers that the records stand behind. They stay typed in `data/paper_reported.json` (they
are the paper's); the tests check that the records give them at their printed precision."""


# ============================================================================== comparing with paper_reported

NUMBER = re.compile(r"[-−]?\d+(?:\.(\d+))?")


def decimals(text: str) -> list[int]:
    """The decimals of each number printed in `text` ("0.0082 ± 0.0012" → [4, 4])."""
    return [len(m.group(1) or "") for m in NUMBER.finditer(text)]


def _printed(row: dict, key: str) -> int | None:
    """How many decimals the paper (or the file) prints `key` of `row` with; None when exact."""
    text = str(row.get("text", ""))
    if row.get("kind") == "setup" or row.get("relation") in ("<", ">"):
        return None
    d = decimals(text)
    if key == "std":
        return d[1] if len(d) > 1 else None
    if key in ("mean", "value") and d:
        return d[0]
    val = row[key]
    return len(repr(val).split(".")[1]) if isinstance(val, float) and "." in repr(val) else 0


def _close(a, b, dec: int | None) -> bool:
    if dec is None:
        return a == b if not isinstance(a, float) or not isinstance(b, float) else math.isclose(a, b, rel_tol=1e-12)
    return abs(float(a) - float(b)) <= 0.5 * 10.0 ** -dec + 1e-12


def compare(row: dict, computed: dict) -> list[str]:
    """What in `row` (an entry of paper_reported.json) differs from `computed` beyond its
    printed precision; [] when they agree. A bound (`relation` "<") holds when the recomputed
    value is below it."""
    bad = []
    for key, got in computed.items():
        if key not in row:
            bad.append(f"{row['id']}: no `{key}` in paper_reported.json")
            continue
        want = row[key]
        if row.get("relation") == "<" and key == "value":
            ok = got < want
        elif key == "range":
            dec = decimals(str(row.get("text", "")))
            ok = all(_close(w, g, dec[i] if i < len(dec) else None) for i, (w, g) in enumerate(zip(want, got)))
        elif isinstance(want, list):
            ok = list(want) == list(got)
        elif key == "lr":
            ok = math.isclose(want, got, rel_tol=1e-12)
        else:
            ok = _close(want, got, _printed(row, key))
        if not ok:
            bad.append(f"{row['id']}: paper_reported.json has {key} {want!r}, the records give {got!r}")
    return bad


def std_conventions() -> list[int]:
    """The ddof values (0, 1) under which every typed std of `PAPER_CHECKS` matches the records."""
    rows_ = _paper_reported_rows()
    return [d for d in (0, 1) if not any(compare(rows_[i], f(d)) for i, f in PAPER_CHECKS.items())]


def _paper_reported_rows(file: Path | None = None) -> dict:
    obj = json.loads(Path(file or paths.DATA / "paper_reported.json").read_text(encoding="utf-8"))
    return {r["id"]: r for r in obj["rows"]}


def rounded(row: dict, computed: dict) -> dict:
    """`computed` rounded as `row` prints it: what the generated paper_reported.json holds."""
    out = {}
    for key, got in computed.items():
        if key == "range":
            dec = decimals(str(row.get("text", "")))
            out[key] = [_round(g, dec[i] if i < len(dec) else None) for i, g in enumerate(got)]
        else:
            out[key] = _round(got, _printed(row, key))
    return out


def _round(x, dec):
    if dec is None or not isinstance(x, float):
        return x
    return int(round(x)) if dec == 0 else round(x, dec)


def paper_reported_text(file: Path | None = None) -> str:
    """`data/paper_reported.json` with every entry of `FROM_RECORDS` recomputed from the records
    (rounded as printed), everything else as it stands: the file `--write` writes. Equal to the
    committed file's text when the typed numbers agree with the records."""
    p = Path(file or paths.DATA / "paper_reported.json")
    obj = json.loads(p.read_text(encoding="utf-8"))
    for row in obj["rows"]:
        if row.get("id") in FROM_RECORDS:
            row.update(rounded(row, FROM_RECORDS[row["id"]]()))
    return json.dumps(obj, indent=1, ensure_ascii=False) + "\n"


def report() -> tuple[list[str], list[str]]:
    """(lines of the comparison table, problems) for every recomputed entry."""
    rows_ = _paper_reported_rows()
    lines, problems = [], []
    for group, table in (("records", {i: f for i, f in FROM_RECORDS.items()}),
                         ("paper", {i: functools.partial(f, DDOF) for i, f in PAPER_CHECKS.items()})):
        for pid, f in table.items():
            if pid not in rows_:
                problems.append(f"{pid}: not in paper_reported.json")
                continue
            got = f()
            bad = compare(rows_[pid], got)
            problems += bad
            shown = {k: rows_[pid].get(k) for k in got}
            lines.append(f"{group}\t{pid}\t{json.dumps(shown, ensure_ascii=False)}\t"
                         f"{json.dumps(got)}\t{'ok' if not bad else 'DIFFERS'}")
    return lines, problems


def main(argv=None) -> int:
    """`python -m uwm.authors [--write]`: compare (or regenerate) paper_reported.json's numbers."""
    from .provenance import atomic_write_text

    ap = argparse.ArgumentParser(prog="python -m uwm.authors", description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true",
                    help="rewrite data/paper_reported.json's from-the-records entries from data/authors/")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    problems = verify()
    if problems:
        for p in problems:
            log.error("%s", p)
        return 2
    if args.write:
        target = paths.DATA / "paper_reported.json"
        text = paper_reported_text(target)
        if text == target.read_text(encoding="utf-8"):
            log.info("%s unchanged: its numbers from the records agree with data/authors/", target.name)
        else:
            atomic_write_text(target, text)
            log.info("rewrote %s from data/authors/", target.name)
        return 0
    lines, problems = report()
    sys.stdout.write("group\tid\tpaper_reported.json\trecomputed\t\n" + "\n".join(lines) + "\n")
    for p in problems:
        log.error("%s", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
