"""One JSON Schema (Draft 2020-12) per data file, and the checks a schema cannot express.

`uwm.datafile.load` applies both to every file it reads, so `check-data`, `experiments.load`,
the audit and every notebook refuse the same files with the same sentence.

The schemas type every field the figures, tables and the audit read (rows, nested metrics,
per-horizon dicts) and require the fields that identify a row and the metrics the audit's rules
need. They allow extra keys and any number of seeds: data files grow. What JSON Schema cannot
say is checked by `consistency`: each row's seed is one of the file's seeds, every group of
rows (a model, a protocol, a regulariser, ...) has every seed (or, for the single-seed variants,
exactly the first one), no row is duplicated, and the rows of one group carry the same keys, so
a metric deleted from one seed is found rather than averaged over the others.

Well-typed values that cannot be true are refused too. Every number has the range its
definition allows (`bounded`: an accuracy or share in [0, 1], R² ≤ 1, an HS distance of density
matrices in [0, √2], counts non-negative integers; the slack and the sanity bound are explained
at "ranges" below), and `bounds_problem` checks what depends on the file itself: ranges fixed
by a recorded dimension (purity in [1/d, 1], entropy in [0, log d], rank in [1, d]) and the
relations that hold by definition (class counts summing to the evaluation set, ΔR² = teacher −
blind, an interval's low end below its high end, ...). The refusal names the value, its JSON
path and the allowed range, in the same one sentence as every other problem.
"""
from __future__ import annotations

import collections
import functools
import hashlib
import math
import pickle
from collections.abc import Callable

import sys

# jsonschema imports its optional "iri" format checker, whose grammar takes about a second to
# build, in every process that loads a data file (each notebook kernel, each CLI call). Our
# schemas use no "format", so the checker is kept out; a process that imported it first keeps it.
sys.modules.setdefault("rfc3987_syntax", None)
from jsonschema import Draft202012Validator  # noqa: E402

NUM = {"type": "number"}
INT = {"type": "integer"}
STR = {"type": "string"}
BOOL = {"type": "boolean"}
NUMS = {"type": "array", "items": NUM}


# --------------------------------------------------------------------------- ranges
# Every number the figures, tables and the audit read has the range its definition allows (not
# the range our data happen to fill). A value outside it cannot have been computed by the code
# that wrote the file: the file is refused with the value, its path and the range.
#
# Slack. Counts, accuracies and shares (k of n examples), R² (1 − SS_res/SS_tot, at most 1 in
# any floating-point arithmetic) and p-values are exact by construction and get none. Quantities
# of density matrices come from float32 states (complex64: the encoder's filter and the
# predictor's rollout) and may overshoot their bound by rounding: each d × d product adds at most
# d · eps relative error (the γ_d bound of a length-d inner product), and the longest chain behind
# any state in these files is the context's 15 filter steps plus a 30-step rollout, fewer than
# ROUNDING_CHAIN products. Their slack is ROUNDING_CHAIN · d · eps_float32 (≈ 1.2e-4 for the
# model's d = 16), relative to the bound; the theorem check runs in float64 and gets the same
# with eps_float64 (≈ 2.3e-13).
#
# Sanity bound. A norm, distance, ratio or loss with no upper bound by definition is computed by
# a float32 model: beyond the largest finite float32 number (FLT32_MAX ≈ 3.4e38) it would have
# overflowed to infinity where it was computed, so a larger value (1e308) is refused as well.

EPS32 = 2.0 ** -23
"""Machine epsilon of float32."""
EPS64 = 2.0 ** -52
"""Machine epsilon of float64."""
FLT32_MAX = 3.4028234663852886e38
"""The largest finite float32 number."""
D_MODEL = 16
"""d_sys × d_env of the paper's latent (uwm.density.D_TOTAL; not imported: no torch here)."""
ROUNDING_CHAIN = 64
"""An upper bound on the float32 d × d products behind any state of a data file (15 + 30)."""
F32 = ROUNDING_CHAIN * D_MODEL * EPS32
"""Relative slack of a bound on a quantity of float32 density matrices (≈ 1.2e-4)."""
F64 = ROUNDING_CHAIN * D_MODEL * EPS64
"""Relative slack of a bound on a quantity of float64 density matrices (≈ 2.3e-13)."""


def _g(x) -> str:
    return {math.sqrt(2): "√2", FLT32_MAX: "3.4e38", -FLT32_MAX: "-3.4e38"}.get(x, f"{x:g}")


def _interval(lo, hi) -> str:
    return f"{'[' + _g(lo) if lo is not None else '(-∞'}, {_g(hi) + ']' if hi is not None else '∞)'}"


def slack(bound: float, rel: float) -> float:
    """`bound` widened by the relative slack `rel` (at least `rel` in absolute terms)."""
    return rel * max(1.0, abs(bound))


def bounded(what: str, lo=None, hi=None, rel: float = 0.0, rel_lo: float = 0.0, integer: bool = False,
            null: bool = False, shown: str | None = None) -> dict:
    """A number in [lo, hi] (either open when None), the upper bound widened by the relative
    slack `rel`, the lower one by `rel_lo` (a norm, a sum of squares or an absolute value is
    non-negative in any arithmetic: its 0 gets none); `what` names the quantity in the refusal
    ("outside [0, 1], the range of an accuracy")."""
    kind = "integer" if integer else "number"
    out: dict = {"type": [kind, "null"] if null else kind}
    if lo is not None:
        out["minimum"] = lo - slack(lo, rel_lo)
    if hi is not None:
        out["maximum"] = hi + slack(hi, rel)
    out["x-range"] = shown or _interval(lo, hi)
    out["x-what"] = what
    return out


def each(item: dict, min_items: int = 0) -> dict:
    out = {"type": "array", "items": item}
    if min_items:
        out["minItems"] = min_items
    return out


ACC = bounded("an accuracy (a share of the examples)", 0, 1)
SHARE = bounded("a share", 0, 1)
R2 = bounded("an R² (1 − SS_res/SS_tot)", None, 1)
OBJECTIVE = bounded("a mean of held-out probe R² (a collapsed seed counting 0)", None, 1)
PVAL = bounded("a p-value", 0, 1, null=True)
RANK_CORR = bounded("a rank correlation", -1, 1, null=True)
COUNT = bounded("a count", 0, integer=True)
POSITIVE = bounded("a number of examples, steps, dimensions or parameters", 1, integer=True)
NORM = bounded("a norm, distance, ratio or scale of float32 tensors", 0, FLT32_MAX)
LOSS = bounded("a training loss of a float32 model", -FLT32_MAX, FLT32_MAX)
SECONDS = bounded("a wall time", 0)
HS = bounded("the HS distance of two density matrices", 0, math.sqrt(2), F32)
HS_SQ = bounded("a squared HS distance of two density matrices", 0, 2, F32)
COMMUTATOR = bounded("a normalised commutator ‖[H0, H1]‖/(‖H0‖‖H1‖) (Böttcher–Wenzel)", 0, math.sqrt(2), F32)
DRIFT = bounded("the change of an eigenvalue or a purity", 0, 1, F32)
ENTROPY_DRIFT = bounded("the change of a von Neumann entropy", 0)
LOSS64 = bounded("the loss ‖UρU† − σ‖² of two density matrices", 0, 2, F64)
DIFF64 = bounded("a difference of two losses ‖UρU† − σ‖²", -2, 2, F64, rel_lo=F64)
BLOCH = {"type": "array", "items": bounded("a Bloch-vector component", -1, 1, F64, rel_lo=F64), "minItems": 3, "maxItems": 3}
COUNTS = {"type": "array", "items": COUNT, "minItems": 1}
SEEDS = {"type": "array", "items": INT, "minItems": 1, "uniqueItems": True}


def obj(props: dict | None = None, required=(), values: dict | None = None, min_props: int = 0) -> dict:
    """An object with typed `props` (extra keys allowed, typed as `values` when given)."""
    out: dict = {"type": "object", "properties": props or {}}
    if required:
        out["required"] = list(required)
    if values is not None:
        out["additionalProperties"] = values
    if min_props:
        out["minProperties"] = min_props
    return out


def rows(item: dict, min_items: int = 1) -> dict:
    return {"type": "array", "items": item, "minItems": min_items}


def per_k(value: dict) -> dict:
    """{"1": 0.9, "3": 0.8, ...}: one number per horizon."""
    return obj(values=value, min_props=1)


PER_K = per_k(NUM)
LEAKAGE = obj({"n": POSITIVE, "class_balance": SHARE, "majority_accuracy": ACC, "last_token_accuracy": ACC,
               "last_tokens_accuracy": ACC, "n_last": POSITIVE},
              ["class_balance", "last_token_accuracy", "last_tokens_accuracy"])
"""`uwm.testbeds.base.leakage`: a label's balance and how well the last observed tokens predict it."""
PARAMS = {"oneOf": [POSITIVE, obj({"total": POSITIVE}, ["total"], values=COUNT)]}
READOUT = obj({"accuracy": ACC, "predicted_counts": COUNTS, "mean_abs_margin": NORM,
               "latent_distance_to_target": NORM}, ["accuracy"])
INDICATOR_ROW = {"parameters": PARAMS, "n_train": POSITIVE, "n_eval": POSITIVE, "class_counts": COUNTS,
                 "majority_accuracy": ACC, "target": READOUT, "target_effective_rank": NUM,
                 "target_latent_spread": NORM, "final_loss": LOSS,
                 "conditions": obj(values=READOUT, min_props=1)}
PROBE = {"final_loss": LOSS, "probe_r2": R2, "effective_rank": NUM, "pairwise_distance": NORM,
         "latent_dim": POSITIVE, "collapsed": BOOL, "parameters": PARAMS}
ROLLOUT_K = {**{k: per_k(R2) for k in ("teacher_r2", "blind_r2", "blind_fit_r2", "orbit_teacher_r2",
                                       "orbit_blind_r2")},
             "delta_r2": PER_K,  # teacher − blind: unbounded either way (checked against them)
             **{k: per_k(SHARE) for k in ("retrieval", "retrieval_no_predictor")},
             "blind_target_distance": per_k(NORM),
             **{k: per_k(HS_SQ) for k in ("spectrum_gap", "hs_sq")}}


CHECKS = obj({"stop_gradient": obj({"ok": BOOL, "text": STR, "n_models": COUNT}, ["ok", "text"])})
"""Implementation checks made on the trained models where the runs are made (`uwm.evaluate`),
for the audit to judge without building a model."""


def experiment(props: dict, required=()) -> dict:
    """The envelope every `python -m uwm run` file shares, plus the experiment's own keys."""
    base = {"experiment": STR, "profile": STR, "seeds": SEEDS, "config": {"type": "object"},
            "provenance": obj({"seeds": {"type": "array", "items": INT}, "profile": STR,
                               "git_commit": STR, "wall_time_s": SECONDS}),
            "checks": CHECKS}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
            "properties": {**base, **props},
            "required": ["experiment", "profile", "provenance", "rows", *required]}


SCHEMAS: dict[str, dict] = {
    "theorem": experiment({
        "rows": rows(obj({"d": POSITIVE, "pair": COUNT, "seed": INT, "kind": STR,
                          "rank_rho": INT, "rank_sigma": INT,  # in [1, d] and
                          "purity_rho": NUM, "purity_sigma": NUM,  # in [1/d, 1]: `bounds_problem`
                          **{k: LOSS64 for k in ("closed_form", "numerical_min", "aligned_loss", "haar_loss_min",
                                                 "haar_loss_mean", "proj_distance_sq", "s2_closed_form",
                                                 "s2_aligned_loss", "s2_numerical_min")},
                          "abs_err": LOSS64, "aligned_abs_err": LOSS64, "gap": DIFF64,
                          "rel_err": bounded("a relative error", 0), "n_starts": POSITIVE,
                          "start_losses": each(LOSS64), "iterations": each(COUNT), "iterations_best": COUNT,
                          "grad_norms": each(bounded("a gradient norm", 0)), "n_starts_at_min": COUNT,
                          "n_haar": POSITIVE, "s2_iterations": COUNT},
                         ["d", "seed", "abs_err", "gap"])),
        "summary": each(obj({"d": POSITIVE, "n_pairs": POSITIVE, "max_abs_err": LOSS64, "held": BOOL,
                             "frac_starts_at_min": SHARE, "max_iterations": COUNT,
                             "closed_form_range": {**each(LOSS64), "minItems": 2, "maxItems": 2}}, ["d"])),
        "orbit": obj({"d": POSITIVE, "rho": BLOCH, "sigma": BLOCH, "projection": BLOCH, "optimum": BLOCH,
                      "samples": each(BLOCH), "sample_loss": each(LOSS64), "closed_form": LOSS64,
                      "radius_rho": bounded("a Bloch radius", 0, 1, F64),
                      "radius_sigma": bounded("a Bloch radius", 0, 1, F64)}),
        "config": obj({"tolerances": obj(values=bounded("a tolerance", 0))}),
    }, ["config", "summary", "orbit"]),
    "invariants": experiment({
        "steps": each(COUNT),
        "rows": rows(obj({"seed": INT, "dtype": STR, "n_states": POSITIVE, "max_spectrum_drift": DRIFT,
                          "max_purity_drift": DRIFT, "max_entropy_drift": ENTROPY_DRIFT, "h1_h0_ratio": NORM,
                          # purity, entropy and eigenvalues: their range depends on the recorded d
                          # (`bounds_problem`)
                          "per_step": obj({"spectrum_drift": each(DRIFT), "hs_from_start": each(HS),
                                           "reduced_hs_from_start": each(HS), "trace_error": each(NORM)},
                                          values=NUMS)},
                         ["seed", "dtype", "max_spectrum_drift", "max_purity_drift"])),
        "config": obj({"n_states": POSITIVE, "n_steps": POSITIVE}),
    }, ["config", "steps"]),
    "collapse": experiment({
        "rule": STR,
        "rows": rows(obj({"model": STR, "seed": INT, **PROBE}, ["model", "seed", "probe_r2", "effective_rank"])),
        "sweep": rows(obj({"regulariser": STR, "seed": INT, **PROBE},
                          ["regulariser", "seed", "probe_r2", "effective_rank"])),
        "lstm_protocols": {"type": "array", "items": obj({"protocol": STR, "seed": INT, "overrides": obj(),
                                                          "same_as_default": BOOL, **PROBE},
                                                         ["protocol", "seed", "probe_r2"])},
    }, ["config", "sweep", "rule"]),
    "context_probe": experiment({
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "probe_r2": R2,
                          "untrained_probe_r2": R2, "probe_r2_x_now": R2, "probe_r2_v_now": R2},
                         ["model", "seed", "probe_r2"])),
        # t and p are null with a single seed (no test possible), as compute writes them
        "welch": obj(values=obj({"t": {"type": ["number", "null"]}, "p": PVAL})),
        "token_baselines": obj(values=R2),
        "config": obj({"window": POSITIVE, "n_train": POSITIVE, "n_eval": POSITIVE}),
    }, ["config", "welch"]),
    "blind_rollout": experiment({
        "horizons": {"type": "array", "items": POSITIVE, "minItems": 1},
        "retrieval_horizons": each(POSITIVE),
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "final_loss": LOSS, **ROLLOUT_K},
                         ["model", "seed", "delta_r2", "blind_r2", "teacher_r2"])),
        "config": obj({"n_train": POSITIVE, "n_eval": POSITIVE, "n_candidates": POSITIVE, "chance": SHARE}),
    }, ["config", "horizons", "retrieval_horizons"]),
    "action_binding": experiment({
        "rows": rows(obj({"model": STR, "protocol": STR, "seed": INT, "h1_h0_ratio": NORM,
                          "h1_h0_ratio_init": NORM, "commutator_ratio": COMMUTATOR, "h1_init_scale": NORM,
                          "weight_decay": NORM, "parameters": PARAMS, "final_loss": LOSS,
                          "ratio_curve": each({"type": "array", "prefixItems": [COUNT, NORM],
                                               "minItems": 2, "maxItems": 2})},
                         ["model", "protocol", "seed", "h1_h0_ratio"])),
        "indicator": rows(obj({"model": STR, "seed": INT, **INDICATOR_ROW}, ["model", "seed", "conditions"])),
        "battery": {"type": "array", "items": obj({"model": STR, "seed": INT, "commutator_ratio": COMMUTATOR,
                                                     "hs_distance": obj(values=HS, min_props=1)},
                                                    ["model", "seed", "hs_distance"])},
        "task": obj({"oracle_flip_share": obj(values=SHARE), "n": POSITIVE, "class_counts": COUNTS,
                     "last_token_accuracy": ACC}),
        "config": obj({"n_eval": POSITIVE, "n_train": POSITIVE, "cf_variants": obj(),
                       "actions": {"type": "array", "items": INT, "minItems": 1}}),
    }, ["config", "indicator", "battery", "task"]),
    "ablations": experiment({
        "rows": rows(obj({"hidden": POSITIVE, "lr": NORM, "seed": INT, **INDICATOR_ROW},
                         ["hidden", "lr", "seed", "conditions"])),
        "supervised": rows(obj({"hidden": POSITIVE, "seed": INT, "parameters": PARAMS, "final_loss": LOSS,
                                "correct": ACC, "wrong": ACC, "majority_accuracy": ACC},
                               ["hidden", "seed", "correct", "wrong"])),
        "full_state": rows(obj({"model": STR, "seed": INT, "target_mean_r2": R2, "blind_mean_r2": R2,
                                "per_component": obj(values=obj(values=R2)),
                                "blind_velocity_sign_accuracy": ACC, "target_velocity_sign_accuracy": ACC},
                               ["model", "seed", "blind_mean_r2", "blind_velocity_sign_accuracy"])),
        "config": obj({"n_eval": POSITIVE, "n_train": POSITIVE}),
    }, ["config", "supervised", "full_state"]),
    "lstm_tuning": experiment({
        "validation_seeds": SEEDS, "reporting_seeds": SEEDS,
        "trials": rows(obj({"number": COUNT, "state": STR, "params": obj(), "value": OBJECTIVE, "recipe": obj(),
                            "per_seed": rows(obj({"seed": INT, **PROBE}, ["seed", "probe_r2"]))},
                           ["number", "params", "value", "recipe", "per_seed"])),
        "rows": rows(obj({"trial": COUNT, "seed": INT, **PROBE}, ["trial", "seed", "probe_r2"])),
        # fANOVA importances (normalised to sum to 1), or {"unavailable": why}
        "importances": obj(values={**bounded("a parameter importance", 0, 1), "type": ["number", "string"]}),
        "chosen": obj({"protocol": {"enum": ["authors", "tuned"]}, "trial": COUNT, "overrides": obj(),
                       "objective": OBJECTIVE, "authors_objective": OBJECTIVE},
                      ["protocol", "trial", "overrides", "objective", "authors_objective"]),
    }, ["config", "trials", "chosen", "validation_seeds", "reporting_seeds"]),
    "protocol_validation": experiment({
        "validation_seeds": SEEDS,
        "rows": rows(obj({"filter_tying": STR, "seed": INT, **PROBE}, ["filter_tying", "seed", "probe_r2"])),
        "scores": obj(values=OBJECTIVE, min_props=1),
        "chosen": obj({"filter_tying": {"enum": ["none", "h0", "unitary"]}, "score": OBJECTIVE},
                      ["filter_tying", "score"]),
        "config": obj({"margin": bounded("a margin of R²", 0), "n_train": POSITIVE, "n_eval": POSITIVE}),
    }, ["config", "scores", "chosen", "validation_seeds"]),
    "predictors": experiment({
        "models": {"type": "array", "items": STR, "minItems": 1},
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "final_loss": LOSS,
                          "action_ratio": {**NORM, "type": ["number", "null"]}, **ROLLOUT_K},
                         ["model", "seed", "parameters", "delta_r2", "retrieval"])),
        "indicator": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS,
                               "action_ratio": {**NORM, "type": ["number", "null"]}, **INDICATOR_ROW},
                              ["model", "seed", "parameters", "conditions"])),
        "config": obj({"models": obj(min_props=1), "n_eval": POSITIVE, "n_train": POSITIVE,
                       "n_eval_rollout": POSITIVE, "n_candidates": POSITIVE}),
    }, ["config", "models", "indicator"]),
    "belief": experiment({
        "posterior": obj(values=obj({"coverage_90": obj(values=SHARE),
                                     "mean_std_v": bounded("a standard deviation", 0),
                                     "mean_entropy": NUM,  # a differential entropy: any real number
                                     "posterior_mean_v_r2": R2},
                                    ["coverage_90", "mean_std_v"]), min_props=1),
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "latent": STR,
                          "mean_v_r2": per_k(R2), "std_v_r2": per_k(R2), "v_r2": per_k(R2),
                          "entropy_spearman_joint": obj(values=RANK_CORR),
                          "entropy_spearman_reduced": obj(values=RANK_CORR),
                          "coverage": obj(values=obj(values=SHARE))},
                         ["model", "seed", "mean_v_r2", "std_v_r2", "coverage"])),
        "config": obj({"models": {"type": "array", "items": STR}, "n_eval": POSITIVE, "n_train": POSITIVE,
                       "nominal": SHARE,
                       "excluded": obj(values={"type": ["object", "string"],
                                               "properties": {"n": COUNT, "of": COUNT, "index": each(COUNT),
                                                              "by_reason": obj(values=COUNT)}})}),
    }, ["config", "posterior"]),
    "testbeds": experiment({
        "testbeds": obj(values=obj({
            "label": STR, "training_testbed": STR,
            "label_candidates": obj(values=LEAKAGE, min_props=1),
            "termination_candidates": obj(values=LEAKAGE, min_props=2),
            "diagnostics": obj({"leakage": LEAKAGE,
                                "flip_share": obj(values={"oneOf": [SHARE, {"type": "null"}]}, min_props=1),
                                "n_actions": POSITIVE, "n_tokens": POSITIVE,
                                "a0": {"oneOf": [COUNT, {"type": "null"}]}, "action_values": NUMS},
                               ["leakage", "flip_share", "n_actions", "n_tokens", "a0"])},
            ["label", "training_testbed", "label_candidates", "diagnostics"]), min_props=1),
        "rows": rows(obj({"testbed": STR, "model": STR, "seed": INT, "parameters": PARAMS, "final_loss": LOSS,
                          "context_r2": R2, "teacher_r2": per_k(R2), "blind_r2": per_k(R2), "delta_r2": PER_K,
                          "retrieval": per_k(ACC), "retrieval_no_predictor": per_k(ACC),
                          "indicator": obj({"target": ACC,
                                            "conditions": obj(values={"oneOf": [ACC, {"type": "null"}]},
                                                              min_props=1)}, ["target", "conditions"]),
                          "fingerprints": obj({"effective_rank": NUM, "purity": bounded(
                              "the purity of a 16-dimensional density matrix", 1 / 16, 1, F32, rel_lo=F32),
                              "reduced_purity": bounded("the purity of an 8-dimensional density matrix",
                                                        1 / 8, 1, F32, rel_lo=F32),
                              "distance_to_mixed": NORM}, ["effective_rank"]),
                          "belief": obj({"posterior_r2": R2, "entropy_r2": R2, "entropy_spearman": RANK_CORR,
                                         "calibration": obj({"readout_accuracy": ACC, "posterior_accuracy": ACC,
                                                             "readout_log_loss": bounded("a log-loss", 0),
                                                             "posterior_log_loss": bounded("a log-loss", 0),
                                                             "readout_ece": SHARE, "posterior_ece": SHARE,
                                                             "kl_posterior_readout": bounded("a KL divergence", 0)})},
                                        ["posterior_r2"])},
                         ["testbed", "model", "seed", "context_r2", "delta_r2", "indicator"])),
        "config": obj({"models": {"type": "array", "items": STR}, "n_eval": POSITIVE, "n_train": POSITIVE,
                       "n_candidates": POSITIVE, "chance": SHARE, "horizons": each(POSITIVE, 1),
                       "validation_seeds": SEEDS, "n_validation": POSITIVE},
                      ["models", "horizons", "validation_seeds"]),
    }, ["config", "testbeds"]),
    "regime": experiment({
        "authors": obj({"purity": bounded("the purity of a 16-dimensional density matrix", 1 / 16, 1, F32, rel_lo=F32),
                        "reduced_purity": bounded("the purity of an 8-dimensional density matrix", 1 / 8, 1, F32, rel_lo=F32),
                        "objective": obj(values=bounded("a fingerprint of the objective", 0))},
                       ["purity", "reduced_purity", "objective"]),
        "trials": rows(obj({"number": COUNT, "state": STR, "diverged": BOOL, "reading": obj(),
                            "objective": bounded("a mean |log ratio|", 0),
                            "log_ratio": obj(values=bounded("an |log ratio|", 0)),
                            "within_tolerance": BOOL}, ["number", "state", "diverged", "reading"])),
        "chosen": obj({"trial": COUNT, "reading": obj(), "objective": bounded("a mean |log ratio|", 0),
                       "within_tolerance": BOOL}, ["trial", "reading", "objective", "within_tolerance"]),
        "rows": rows(obj({"reading": STR, "model": STR, "seed": INT, "final_loss": LOSS,
                          "purity": bounded("the purity of a 16-dimensional density matrix", 1 / 16, 1, F32, rel_lo=F32),
                          "reduced_purity": bounded("the purity of an 8-dimensional density matrix", 1 / 8, 1, F32, rel_lo=F32),
                          "entropy": bounded("a von Neumann entropy in 16 dimensions", 0, math.log(16), F32, rel_lo=F32),
                          "reduced_entropy": bounded("a von Neumann entropy in 8 dimensions", 0, math.log(8), F32, rel_lo=F32),
                          "distance_to_mixed": bounded("‖ρ − I/16‖_F of a density matrix", 0, math.sqrt(1 - 1 / 16), F32),
                          "hs_from_start": each(HS, 1), "hs_from_start_relative": each(NORM, 1),
                          "h0_norm": NORM, "h1_norm": NORM, "h1_h0_ratio": NORM, "commutator_norm": NORM,
                          "commutator_ratio": COMMUTATOR,
                          "commutator_ratio_authors": bounded("a commutator ‖[H0, H1]‖/(2‖H0‖‖H1‖) (Böttcher–Wenzel)",
                                                              0, math.sqrt(2) / 2, F32),
                          "effective_rank": bounded("an effective rank of 63 features", 0, 63),
                          "pairwise_distance": NORM, "teacher_r2": per_k(R2), "blind_r2": per_k(R2),
                          "retrieval": per_k(SHARE), "retrieval_no_predictor": per_k(SHARE),
                          "hs": obj(values=HS), "hs_relative": obj(values=NORM)},
                         ["reading", "model", "seed", "purity", "reduced_purity", "distance_to_mixed"])),
        "committed": each(obj({"universe": STR, "model": STR, "seed": INT, "source": STR},
                              ["universe", "model", "seed", "source"])),
        "universe": obj({"label": STR, "choices": obj(), "default": obj(), "differs": obj(min_props=1), "seeds": SEEDS,
                         "data": obj(values=obj())}, ["label", "choices", "default", "differs", "seeds", "data"]),
        "objective": obj(), "validation_seeds": SEEDS,
    }, ["authors", "trials", "chosen", "committed", "validation_seeds"]),
    "multiverse": {
        "$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
        "required": ["experiment", "profile", "provenance", "seeds", "default", "universes"],
        "properties": {"experiment": STR, "profile": STR, "seeds": SEEDS, "config": obj(),
                       "default": obj(), "universes": {"type": "array", "items": obj(
                           {"label": STR, "choices": obj(), "differs": obj(min_props=1),
                            "data": obj(values=obj())}, ["label", "choices", "differs", "data"])}},
    },
    "paper_reported": {
        "type": "object",
        "properties": {"rows": rows(obj({"id": STR, "quantity": STR, "text": STR, "kind": STR,
                                          "where": STR, "source": STR,
                                          "n_seeds": bounded("a number of seeds", 1, integer=True),
                                          "value": {"type": ["number", "array", "null"], "items": NUM},
                                          "mean": {"type": ["number", "null"]},
                                          "std": bounded("a standard deviation", 0, null=True),
                                          "range": {"type": "array", "items": NUM, "minItems": 2, "maxItems": 2}},
                                         ["id"]))},
    },
    "runs": {
        "type": "object", "required": ["summary", "rows"],
        "properties": {"summary": obj({"runs": COUNT, "trained": COUNT, "cached": COUNT, "wall_time_s": SECONDS,
                                       "training_wall_time_s": SECONDS, "training_time_s_summed": SECONDS,
                                       "jobs": POSITIVE, "cpu_count": POSITIVE,
                                       "experiment_wall_time_s": obj(values=SECONDS), "diverged": COUNT,
                                       "cache_empty_at_start": BOOL}),
                       "diverged": {"type": "array", "items": obj({"key": STR, "model": STR, "seed": INT,
                                                                   "used_by": {"type": "array", "items": STR}},
                                                                  ["key", "used_by"])},
                       "rows": {"type": "array", "items": obj({"key": STR, "model": STR, "seed": INT,
                                                               "steps": COUNT, "cached": BOOL, "wall_time_s": SECONDS,
                                                               "ensemble_size": POSITIVE,
                                                               "used_by": {"type": "array", "items": STR}},
                                                              ["key", "wall_time_s"])}},
    },
    "bench": {
        "type": "object", "required": ["median"],
        "properties": {"median": obj(values=bounded("a time in ms or a ratio of times", 0)),
                       "samples": obj(values=each(bounded("a time in ms", 0))),
                       "phases_ms": obj(values=obj(values=bounded("a time in ms", 0))),
                       "ensemble": each(obj({"model": STR, "size": POSITIVE,
                                             "ms_per_run_step": bounded("a time in ms", 0),
                                             "samples": each(bounded("a time in ms", 0))}))},
    },
}

VALIDATORS = {name: Draft202012Validator(s) for name, s in SCHEMAS.items()}


# --------------------------------------------------------------------------- messages

def json_path(parts) -> str:
    """rows[0].conditions.correct, from a jsonschema error's absolute_path."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "the top level"


def _kind(x) -> str:
    if isinstance(x, bool):
        return "a boolean"
    if isinstance(x, (int, float)):
        return "a number"
    if isinstance(x, str):
        return f"the string {x[:30]!r}" if len(x) <= 30 else "a string"
    if x is None:
        return "null"
    return {list: "a list", dict: "an object"}.get(type(x), type(x).__name__)


_TYPE_NAMES = {"number": "a number", "integer": "an integer", "string": "a string",
               "boolean": "a boolean", "object": "an object", "array": "a list", "null": "null"}


def describe(error) -> str:
    """One clause for a jsonschema ValidationError: where, and what is wrong."""
    where = json_path(error.absolute_path)
    v, inst = error.validator, error.instance
    if v == "type":
        want = error.validator_value
        want = " or ".join(_TYPE_NAMES.get(t, t) for t in (want if isinstance(want, list) else [want]))
        return f"has {_kind(inst)} at `{where}` where {want} is expected"
    if v == "required":
        missing = next((k for k in error.validator_value if isinstance(inst, dict) and k not in inst), "?")
        return f"lacks the required key `{json_path([*error.absolute_path, missing])}`"
    if v in ("minimum", "maximum"):
        return out_of_range(where, inst, error.schema.get("x-range", "?"), error.schema.get("x-what", "the value"))
    if v in ("minItems", "minProperties") and not inst:
        return f"has an empty `{where}`"
    if v in ("minItems", "maxItems"):
        n = len(inst)
        return (f"has {n} item{'' if n == 1 else 's'} in `{where}` where "
                f"{'at least' if v == 'minItems' else 'at most'} {error.validator_value} are allowed")
    if v == "uniqueItems":
        return f"repeats a value in `{where}`"
    if v == "oneOf":
        # a number of the right type in the wrong range: say so, not that the type is wrong
        ranged = [e for e in error.context or () if e.validator in ("minimum", "maximum")]
        if ranged:
            return describe(ranged[0])
        return f"has {_kind(inst)} at `{where}`, which is neither an integer nor a parameter-count object"
    return f"fails the schema at `{where}` ({v})"


def number(x) -> str:
    """A value as the data file holds it (1.7, 1145, 1e+308)."""
    return repr(x) if isinstance(x, float) else str(x)


def out_of_range(where: str, value, shown: str, what: str) -> str:
    """The clause of every range refusal: the value, where it is, the allowed range and why."""
    return f"has {number(value)} at `{where}`, outside {shown}, the range of {what}"


def schema_problem(name: str, obj) -> str | None:
    """The first schema violation of `obj` as a clause, or None when it conforms."""
    validator = VALIDATORS.get(name)
    if validator is None:
        return None
    # The shallowest error first: a wrong-typed subtree is reported, not each key inside it.
    errors = sorted(validator.iter_errors(obj), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    return describe(errors[0]) if errors else None


# --------------------------------------------------------------------------- consistency

def _cf_first_seed(prefix: str) -> Callable[[dict, tuple], bool]:
    """Single-seed variants: the keys of config.cf_variants (trained on the first seed only)."""
    def single(data: dict, key: tuple) -> bool:
        variants = (data.get("config") or {}).get("cf_variants") or {}
        return any(k == f"{prefix}{v}" for k in key for v in variants)
    return single


def _always(data, key) -> bool:
    return True


def _never(data, key) -> bool:
    return False


GROUPS: dict[str, tuple] = {
    # name: ((list, group-by fields, single-seed(data, key) -> bool, unique-by fields), ...)
    "theorem": (("rows", (), _never, ("d", "pair", "kind", "seed")),),
    "invariants": (("rows", ("dtype",), _never, ("dtype", "seed")),),
    "collapse": (("rows", ("model",), _never, ("model", "seed")),
                 ("sweep", ("regulariser",), _never, ("regulariser", "seed")),
                 ("lstm_protocols", ("protocol",), _always, ("protocol", "seed"))),
    "context_probe": (("rows", ("model",), _never, ("model", "seed")),),
    "blind_rollout": (("rows", ("model",), _never, ("model", "seed")),),
    "action_binding": (("rows", ("model", "protocol"), _cf_first_seed(""), ("model", "protocol", "seed")),
                       ("indicator", ("model",), _cf_first_seed("uwm_"), ("model", "seed")),
                       ("battery", ("model",), _never, ("model", "seed"))),
    "lstm_tuning": (("rows", ("trial",), _never, ("trial", "seed")),),
    "protocol_validation": (("rows", ("filter_tying",), _never, ("filter_tying", "seed")),),
    "ablations": (("rows", ("hidden", "lr"), _never, ("hidden", "lr", "seed")),
                  ("supervised", ("hidden",), _never, ("hidden", "seed")),
                  ("full_state", ("model",), _never, ("model", "seed"))),
    "testbeds": (("rows", ("testbed", "model"), _never, ("testbed", "model", "seed")),),
}


AXES: dict[str, tuple] = {
    # name: ((list, per-horizon dict keys, the top-level list of horizons they must cover), ...)
    "blind_rollout": (("rows", ("teacher_r2", "blind_r2", "delta_r2"), "horizons"),
                      ("rows", ("retrieval", "retrieval_no_predictor"), "retrieval_horizons")),
}


def _axis_problem(name: str, data: dict) -> str | None:
    for field, keys, axis in AXES.get(name, ()):
        want = [str(k) for k in data.get(axis) or []]
        for i, r in enumerate(data.get(field) or []):
            for key in keys:
                have = r.get(key)
                missing = [k for k in want if isinstance(have, dict) and k not in have]
                if missing:
                    return f"has no horizon {missing[0]} in `{field}[{i}].{key}`, though `{axis}` lists it"
    return None


def _keys(x, prefix="") -> set:
    """Every key path of a row's nested objects ("conditions.correct.accuracy", ...)."""
    if not isinstance(x, dict):
        return set()
    out = set()
    for k, v in x.items():
        out.add(prefix + k)
        out |= _keys(v, f"{prefix}{k}.")
    return out


def _show(key: tuple) -> str:
    return " ".join(map(str, key)) if key else "the rows"


def _universe_problem(data: dict) -> str | None:
    """Each universe's payload of each experiment, checked as that experiment's own file (the
    multiverse's `universes`, the regime experiment's one `universe`)."""
    envelope = {k: data.get(k) for k in ("profile", "provenance")}
    where = [(f"universes[{i}]", u) for i, u in enumerate(data.get("universes", []))]
    if isinstance(data.get("universe"), dict):
        where.append(("universe", data["universe"]))
    for at, u in where:
        for name, sub in u["data"].items():
            full = {"experiment": name, **envelope, **sub}
            problem = schema_problem(name, full) or consistency_problem(name, full)
            if problem:
                return f"in `{at}.data.{name}` ({u['label']}): {problem}"
    return None


def consistency_problem(name: str, data: dict) -> str | None:
    """The first seed, duplicate or missing-key inconsistency of a schema-valid file, or None."""
    if name in ("multiverse", "regime"):
        return _universe_problem(data)
    if name not in GROUPS:
        return None
    seeds = data.get("seeds")
    if seeds is None:
        seeds = (data.get("provenance") or {}).get("seeds") or []
    seeds = list(seeds)
    if not seeds:
        return "lists no `seeds`"
    for field, by, single, unique in GROUPS[name]:
        items = data.get(field)
        if not isinstance(items, list):
            continue
        seen, groups = {}, {}
        for i, r in enumerate(items):
            if r["seed"] not in seeds:
                return f"has seed {r['seed']} at `{field}[{i}].seed`, which is not in `seeds` {seeds}"
            ident = tuple(r.get(k) for k in unique)
            if ident in seen:
                return f"has `{field}[{i}]` duplicating `{field}[{seen[ident]}]` ({_show(ident)})"
            seen[ident] = i
            groups.setdefault(tuple(r.get(k) for k in by), []).append(i)
        for key, idx in groups.items():
            have = [items[i]["seed"] for i in idx]
            want = seeds[:1] if single(data, key) else seeds
            missing = [s for s in want if s not in have]
            if by and missing:
                return (f"has no `{field}` row for {_show(key)} with seed {missing[0]} "
                        f"(every {'/'.join(by)} needs the seeds {want})")
            extra = [s for s in have if s not in want]
            if extra:
                return f"has `{field}[{idx[have.index(extra[0])]}]` with seed {extra[0]} for the single-seed {_show(key)}"
            keysets = [(_keys(items[i]), i) for i in idx]
            union = set().union(*(k for k, _ in keysets))
            for ks, i in keysets:
                lack = sorted(union - ks, key=lambda k: (k.count("."), k))
                if lack:
                    return (f"lacks `{field}[{i}].{lack[0]}`, which the other seeds of "
                            f"{_show(key)} carry")
    return _axis_problem(name, data)


# --------------------------------------------------------------------------- definitional bounds

# What a JSON Schema cannot say about a number: ranges that depend on a dimension the file
# records (a purity lies in [1/d, 1], an entropy in [0, log d], a rank in [1, d]) and the
# relations between fields that hold by definition (class counts add up to the evaluation set,
# an accuracy is a whole number of its examples that the class counts allow, ΔR² is teacher R²
# minus blind R², a maximum is the largest of its per-step values, a low end is below its high
# end). Each check returns the first violation as a clause, or None; `bounds_problem` runs the
# file's checks after `schema_problem` and `consistency_problem` have passed, so every value is
# of its schema's type (optional keys may still be absent). They never judge a claim: the
# theorem's closed form against the optimiser, the drift against rounding, are the audit's.

def _close(a: float, b: float, n: int = 1) -> bool:
    """a == b up to the float64 rounding of an n-term sum or mean recomputed in another order."""
    return abs(a - b) <= 4 * (n + 1) * EPS64 * max(abs(a), abs(b), 1e-300)


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _items(data: dict, key: str):
    for i, r in enumerate(data.get(key) or []):
        if isinstance(r, dict):
            yield i, r


def _dims(data: dict) -> tuple[int, int] | None:
    """(d_sys, d_env) of the UWM latent as the file records them (config.train.uwm), or None."""
    uwm = ((data.get("config") or {}).get("train") or {}).get("uwm") or {}
    d_sys, d_env = uwm.get("d_sys"), uwm.get("d_env")
    ok = all(isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in (d_sys, d_env))
    return (d_sys, d_env) if ok else None


def _frac(d: int) -> str:
    return f"1/{d}"


def _readout_problem(where: str, rep: dict, n: int | None, src: str, cc) -> str | None:
    pc = rep.get("predicted_counts")
    if pc is not None and n is not None and sum(pc) != n:
        return f"has predicted class counts summing to {sum(pc)} at `{where}.predicted_counts`, not the {n} examples of {src}"
    if pc is not None and cc is not None and len(pc) != len(cc):
        return f"has {len(pc)} predicted classes at `{where}.predicted_counts` but {len(cc)} classes in the class counts"
    acc = rep.get("accuracy")
    if acc is None or not n:
        return None
    k = acc * n
    if abs(k - round(k)) > 1e-9 * n:
        return f"has the accuracy {number(acc)} at `{where}.accuracy`, which is no whole number of the {n} examples of {src}"
    if pc is not None and cc is not None:
        # correct predictions of class c are at most min(p_c, t_c) and at least p_c + t_c − n
        lo = sum(max(0, p + t - n) for p, t in zip(pc, cc))
        hi = sum(min(p, t) for p, t in zip(pc, cc))
        if not lo <= round(k) <= hi:
            return (f"has the accuracy {number(acc)} at `{where}.accuracy` ({round(k)} of {n} correct), which its "
                    f"predicted and true class counts allow only from {number(lo / n)} to {number(hi / n)}")
    return None


def _indicator_problem(data: dict, key: str) -> str | None:
    """Indicator rows: every readout is scored on the row's evaluation set (n_eval)."""
    n_cfg = (data.get("config") or {}).get("n_eval")
    for i, r in _items(data, key):
        where = f"{key}[{i}]"
        n, src = (r["n_eval"], f"`{where}.n_eval`") if "n_eval" in r else (n_cfg, "`config.n_eval`")
        cc = r.get("class_counts")
        if cc is not None:
            if n is not None and sum(cc) != n:
                return f"has class counts summing to {sum(cc)} at `{where}.class_counts`, not the {n} examples of {src}"
            if n is None:
                n, src = sum(cc), f"`{where}.class_counts`"
        m = r.get("majority_accuracy")
        if m is not None and cc and sum(cc) and not _close(m, max(cc) / sum(cc)):
            return (f"has the majority-class share {number(m)} at `{where}.majority_accuracy`, not "
                    f"max(class_counts)/n = {number(max(cc) / sum(cc))}")
        reps = [("target", r.get("target"))] + [(f"conditions.{c}", v) for c, v in (r.get("conditions") or {}).items()]
        for sub, rep in reps:
            if isinstance(rep, dict):
                problem = _readout_problem(f"{where}.{sub}", rep, n, src, cc)
                if problem:
                    return problem
        rank = r.get("target_effective_rank")
        if rank is not None:
            problem = _rank_problem(f"{where}.target_effective_rank", rank, None)
            if problem:
                return problem
    return None


def _rank_problem(where: str, rank: float, dim: int | None, dim_at: str = "") -> str | None:
    """exp(entropy) of a normalised covariance spectrum, in float64 (`uwm.probes.effective_rank`):
    0 when there is no variance at all, else in [1, dim]."""
    top = None if dim is None else dim * (1 + F64)
    if rank < 0 or 0 < rank < 1 - F64 or (top is not None and rank > top):
        shown = "{0} ∪ [1, " + (f"{dim}]" if dim is not None else "∞)")
        what = "an effective rank" + (f" of a {dim}-dimensional latent (`{dim_at}`)" if dim is not None else "")
        return out_of_range(where, rank, shown, what)
    return None


def _probe_rows_problem(data: dict, *keys: str) -> str | None:
    for key in keys:
        for i, r in _items(data, key):
            if "effective_rank" in r:
                problem = _rank_problem(f"{key}[{i}].effective_rank", r["effective_rank"], r.get("latent_dim"),
                                        f"{key}[{i}].latent_dim")
                if problem:
                    return problem
    return None


def _rollout_problem(data: dict) -> str | None:
    """Per-horizon rollout rows: ΔR² = teacher R² − blind R²; retrieval is a share of the first
    n_candidates evaluation examples (`uwm.probes.top1_retrieval`)."""
    cfg = data.get("config") or {}
    n_c = cfg.get("n_candidates")
    if _num(cfg.get("chance")) and isinstance(n_c, int) and not _close(cfg["chance"], 1 / n_c):
        return f"has the chance rate {number(cfg['chance'])} at `config.chance`, not 1/n_candidates = {number(1 / n_c)}"
    n_ev = cfg.get("n_eval_rollout", cfg.get("n_eval"))  # fewer evaluation examples: fewer candidates
    if isinstance(n_c, int) and isinstance(n_ev, int) and n_ev < n_c:
        n_c = n_ev
    for i, r in _items(data, "rows"):
        teacher, blind = r.get("teacher_r2") or {}, r.get("blind_r2") or {}
        for k, delta in (r.get("delta_r2") or {}).items():
            t, b = teacher.get(k), blind.get(k)
            if _num(t) and _num(b) and abs(delta - (t - b)) > 4 * EPS64 * (abs(t) + abs(b)):
                return (f"has ΔR² {number(delta)} at `rows[{i}].delta_r2.{k}`, not teacher_r2 − blind_r2 = "
                        f"{number(t - b)}")
        if isinstance(n_c, int):
            for key in ("retrieval", "retrieval_no_predictor"):
                for k, v in (r.get(key) or {}).items():
                    if abs(v * n_c - round(v * n_c)) > 1e-9 * n_c:
                        return (f"has the retrieval share {number(v)} at `rows[{i}].{key}.{k}`, which is no whole "
                                f"number of its {n_c} candidates (`config.n_candidates`)")
    return None


def _theorem_problem(data: dict) -> str | None:
    rows_by_d: dict = {}
    for i, r in _items(data, "rows"):
        d, where = r.get("d"), f"rows[{i}]"
        rows_by_d.setdefault(d, []).append(r)
        for key in ("rank_rho", "rank_sigma"):
            if key in r and not 1 <= r[key] <= d:
                return out_of_range(f"{where}.{key}", r[key], f"[1, {d}]", f"the rank of a {d} × {d} matrix (`{where}.d`)")
        for key in ("purity_rho", "purity_sigma"):  # computed in float64
            if key in r and not 1 / d - slack(1 / d, F64) <= r[key] <= 1 + F64:
                return out_of_range(f"{where}.{key}", r[key], f"[{_frac(d)}, 1]",
                                    f"the purity of a {d}-dimensional density matrix (`{where}.d`)")
        num, closed = r.get("numerical_min"), r.get("closed_form")
        if _num(num) and _num(closed):
            if not _close(r["abs_err"], abs(num - closed)):
                return f"has abs_err {number(r['abs_err'])} at `{where}.abs_err`, not |numerical_min − closed_form| = {number(abs(num - closed))}"
            if not _close(r["gap"], num - closed):
                return f"has the gap {number(r['gap'])} at `{where}.gap`, not numerical_min − closed_form = {number(num - closed)}"
        if _num(r.get("aligned_loss")) and _num(closed) and _num(r.get("aligned_abs_err")):
            want = abs(r["aligned_loss"] - closed)
            if not _close(r["aligned_abs_err"], want):
                return f"has aligned_abs_err {number(r['aligned_abs_err'])} at `{where}.aligned_abs_err`, not |aligned_loss − closed_form| = {number(want)}"
        starts = r.get("start_losses")
        if isinstance(starts, list) and isinstance(r.get("n_starts"), int) and len(starts) != r["n_starts"]:
            return f"has {len(starts)} start losses at `{where}.start_losses` for the {r['n_starts']} starts of `{where}.n_starts`"
        if isinstance(starts, list) and starts and _num(num) and not _close(num, min(starts)):
            return f"has numerical_min {number(num)} at `{where}.numerical_min`, not the smallest of its start losses, {number(min(starts))}"
        if isinstance(r.get("n_starts_at_min"), int) and isinstance(r.get("n_starts"), int) and r["n_starts_at_min"] > r["n_starts"]:
            return out_of_range(f"{where}.n_starts_at_min", r["n_starts_at_min"], f"[0, {r['n_starts']}]",
                                f"a count of the {r['n_starts']} starts (`{where}.n_starts`)")
        if _num(r.get("haar_loss_min")) and _num(r.get("haar_loss_mean")) and r["haar_loss_min"] > r["haar_loss_mean"] * (1 + F64):
            return f"has haar_loss_min {number(r['haar_loss_min'])} at `{where}.haar_loss_min`, above the mean {number(r['haar_loss_mean'])} of the same losses"
    for i, s in _items(data, "summary"):
        where, rs = f"summary[{i}]", rows_by_d.get(s.get("d"), [])
        rng = s.get("closed_form_range")
        if isinstance(rng, list) and len(rng) == 2 and rng[0] > rng[1]:
            return f"has the interval [{number(rng[0])}, {number(rng[1])}] at `{where}.closed_form_range`, whose low end is above its high end"
        if isinstance(s.get("n_pairs"), int) and rs and s["n_pairs"] != len(rs):
            return f"has n_pairs {s['n_pairs']} at `{where}.n_pairs`, but `rows` holds {len(rs)} pairs of d = {s['d']}"
        errs = [r["abs_err"] for r in rs if _num(r.get("abs_err"))]
        if _num(s.get("max_abs_err")) and errs and not _close(s["max_abs_err"], max(errs)):
            return f"has max_abs_err {number(s['max_abs_err'])} at `{where}.max_abs_err`, not the largest abs_err of its rows, {number(max(errs))}"
    orbit = data.get("orbit") or {}
    vectors = [(k, orbit.get(k)) for k in ("rho", "sigma", "projection", "optimum")]
    vectors += [(f"samples[{j}]", v) for j, v in enumerate(orbit.get("samples") or [])]
    for k, v in vectors:
        if isinstance(v, list) and len(v) == 3 and math.sqrt(sum(x * x for x in v)) > 1 + F64:
            return out_of_range(f"orbit.{k}", math.sqrt(sum(x * x for x in v)), "[0, 1]",
                                "the length of a qubit's Bloch vector")
    return None


def _state_limits(d: int | None) -> dict:
    """key: (low, high, shown) of the per-step quantities of a d-dimensional density matrix (the
    bounds d does not fix when the file records no d)."""
    lo, log_d, f = (None, None, "1/d") if d is None else (1 / d, math.log(d), _frac(d))
    return {"purity": (lo or 0, 1, f"[{f}, 1]"),
            "entropy": (0, log_d, f"[0, log {d or 'd'}]"),
            "largest_eigenvalue": (lo or 0, 1, f"[{f}, 1]"),
            "min_eigenvalue": (0, lo or 1, f"[0, {f}]"),
            "purity_drift": (0, 1 - (lo or 0), f"[0, 1 − {f}]"),
            "entropy_drift": (0, log_d, f"[0, log {d or 'd'}]")}


_OF = {"purity": "the purity", "entropy": "the von Neumann entropy", "largest_eigenvalue": "the largest eigenvalue",
       "min_eigenvalue": "the smallest eigenvalue", "purity_drift": "the change of the purity",
       "entropy_drift": "the change of the entropy"}


def _invariants_problem(data: dict) -> str | None:
    """Per-step invariants of rolled-out states (float32 rollouts: F32 slack at both ends, as
    rounding can push an eigenvalue below 0 or a purity below 1/d)."""
    steps = data.get("steps")
    dims = _dims(data)
    d_sys, d = (dims[0], dims[0] * dims[1]) if dims else (None, None)
    src = "`config.train.uwm` d_sys × d_env" if dims else "d not recorded in `config.train.uwm`"
    joint = _state_limits(d)
    reduced = _state_limits(d_sys)
    checks = [(key, joint[key], f"{_OF[key]} of a {d or 'd'}-dimensional density matrix ({src})")
              for key in joint]
    checks += [(f"reduced_{key}", reduced[key], f"{_OF[key]} of the {d_sys or 'd_sys'}-dimensional reduced state "
                f"({'`config.train.uwm.d_sys`' if dims else src})") for key in ("purity", "entropy")]
    for i, r in _items(data, "rows"):
        per = r.get("per_step") or {}
        for key, values in per.items():
            if isinstance(steps, list) and isinstance(values, list) and len(values) != len(steps):
                return f"has {len(values)} values at `rows[{i}].per_step.{key}` for the {len(steps)} steps of `steps`"
        for key in ("spectrum_drift", "purity_drift", "entropy_drift"):
            values = per.get(key)
            if f"max_{key}" in r and isinstance(values, list) and values and r[f"max_{key}"] != max(values):
                return (f"has max_{key} {number(r[f'max_{key}'])} at `rows[{i}].max_{key}`, not the largest value of "
                        f"`rows[{i}].per_step.{key}`, {number(max(values))}")
        for key, (low, high, shown), what in checks:
            for j, v in enumerate(per.get(key) or []):
                if v < low - slack(low, F32) or (high is not None and v > high + slack(high, F32)):
                    return out_of_range(f"rows[{i}].per_step.{key}[{j}]", v, shown, what)
        for key, limit in (("max_purity_drift", "purity_drift"), ("max_entropy_drift", "entropy_drift")):
            low, high, shown = joint[limit]
            if _num(r.get(key)) and high is not None and r[key] > high + slack(high, F32):
                return out_of_range(f"rows[{i}].{key}", r[key], shown,
                                    f"{_OF[limit]} of a {d}-dimensional density matrix ({src})")
    return None


def _action_binding_problem(data: dict) -> str | None:
    task = data.get("task") or {}
    cc, n = task.get("class_counts"), task.get("n")
    if isinstance(cc, list) and isinstance(n, int) and sum(cc) != n:
        return f"has class counts summing to {sum(cc)} at `task.class_counts`, not the {n} examples of `task.n`"
    for i, r in _items(data, "rows"):
        curve = r.get("ratio_curve")
        if isinstance(curve, list) and curve:
            steps = [p[0] for p in curve]
            if any(b <= a for a, b in zip(steps, steps[1:])):
                return f"has training steps out of order in `rows[{i}].ratio_curve`"
            if _num(r.get("h1_h0_ratio_init")) and steps[0] == 0 and not _close(curve[0][1], r["h1_h0_ratio_init"]):
                return (f"has h1_h0_ratio_init {number(r['h1_h0_ratio_init'])} at `rows[{i}].h1_h0_ratio_init`, not the "
                        f"ratio at step 0 of `rows[{i}].ratio_curve`, {number(curve[0][1])}")
    return _indicator_problem(data, "indicator")


def _mean_score(rs: list[dict]) -> float:
    return sum(0.0 if r.get("collapsed") else r["probe_r2"] for r in rs) / len(rs)


def _lstm_tuning_problem(data: dict) -> str | None:
    values = {}
    for i, t in _items(data, "trials"):
        per = [r for r in t.get("per_seed") or [] if isinstance(r, dict)]
        values[t.get("number")] = t.get("value")
        if per and all("collapsed" in r for r in per) and not _close(t["value"], _mean_score(per), len(per)):
            return (f"has the objective {number(t['value'])} at `trials[{i}].value`, not the mean over its seeds of the "
                    f"probe R² (a collapsed seed counting 0), {number(_mean_score(per))}")
    chosen = data.get("chosen") or {}
    if chosen.get("trial") in values and _num(values[chosen["trial"]]) and not _close(chosen["objective"], values[chosen["trial"]]):
        return (f"has the objective {number(chosen['objective'])} at `chosen.objective`, not the value of the chosen trial "
                f"{chosen['trial']}, {number(values[chosen['trial']])}")
    imp = data.get("importances") or {}
    if imp and all(_num(v) for v in imp.values()) and abs(sum(imp.values()) - 1) > 1e-9:
        return f"has parameter importances summing to {number(sum(imp.values()))} at `importances`, not 1"
    return _probe_rows_problem(data, "rows") or next(
        (f"in `trials[{i}]`: {p}" for i, t in _items(data, "trials") if (p := _probe_rows_problem(t, "per_seed"))), None)


def _protocol_validation_problem(data: dict) -> str | None:
    scores = data.get("scores") or {}
    for tying, score in scores.items():
        rs = [r for _, r in _items(data, "rows") if r.get("filter_tying") == tying]
        if rs and not _close(score, _mean_score(rs), len(rs)):
            return (f"has the score {number(score)} at `scores.{tying}`, not the mean over its rows of the probe R² "
                    f"(a collapsed seed counting 0), {number(_mean_score(rs))}")
    chosen = data.get("chosen") or {}
    if chosen.get("filter_tying") in scores and not _close(chosen["score"], scores[chosen["filter_tying"]]):
        return (f"has the score {number(chosen['score'])} at `chosen.score`, not that of `scores.{chosen['filter_tying']}`, "
                f"{number(scores[chosen['filter_tying']])}")
    return _probe_rows_problem(data, "rows")


def _context_probe_problem(data: dict) -> str | None:
    for test, w in (data.get("welch") or {}).items():
        if isinstance(w, dict) and (w.get("t") is None) != (w.get("p") is None):
            return f"has only one of t and p at `welch.{test}` (both are null without a test, both numbers with one)"
    return None


def _belief_problem(data: dict) -> str | None:
    for split, ex in ((data.get("config") or {}).get("excluded") or {}).items():
        if not isinstance(ex, dict):
            continue
        where, n, of = f"config.excluded.{split}", ex.get("n"), ex.get("of")
        if isinstance(n, int) and isinstance(of, int) and n > of:
            return out_of_range(f"{where}.n", n, f"[0, {of}]", f"a count of the {of} sequences of `{where}.of`")
        index = ex.get("index")
        if isinstance(index, list) and isinstance(n, int) and len(index) != n:
            return f"lists {len(index)} sequences at `{where}.index` for the {n} of `{where}.n`"
        if isinstance(index, list) and isinstance(of, int) and any(j >= of for j in index):
            return f"lists a sequence at `{where}.index` beyond the {of} of `{where}.of`"
        why = list((ex.get("by_reason") or {}).values())
        if why and isinstance(n, int) and not max(why) <= n <= sum(why):
            return (f"has {n} excluded sequences at `{where}.n`, which its reasons (`{where}.by_reason`, a sequence "
                    f"may have several) do not allow: from {max(why)} to {sum(why)}")
    return None


def _testbeds_problem(data: dict) -> str | None:
    tbs = data.get("testbeds") or {}
    for t, e in tbs.items():
        if e.get("label") not in (e.get("label_candidates") or {}):
            return f"chose label {e.get('label')!r} at `testbeds.{t}.label`, which is not one of its candidates"
        rules = e.get("termination_candidates")
        if rules and e.get("training_testbed") not in rules:
            return f"trains on {e.get('training_testbed')!r} at `testbeds.{t}.training_testbed`, not one of its termination candidates"
    for i, r in enumerate(data.get("rows") or []):
        where = f"rows[{i}]"
        if r.get("testbed") not in tbs:
            return f"has testbed {r.get('testbed')!r} at `{where}.testbed`, which `testbeds` does not describe"
        no_a0 = (tbs[r["testbed"]].get("diagnostics") or {}).get("a0", 0) is None
        none = ((r.get("indicator") or {}).get("conditions") or {}).get("none", 0)
        if no_a0 != (none is None):
            return (f"has {'no' if none is None else 'a'} `{where}.indicator.conditions.none` on a testbed "
                    f"{'without' if no_a0 else 'with'} a \"do nothing\" action")
        for k, d in (r.get("delta_r2") or {}).items():
            te, bl = (r.get("teacher_r2") or {}).get(k), (r.get("blind_r2") or {}).get(k)
            if _num(d) and _num(te) and _num(bl) and not math.isclose(d, te - bl, rel_tol=1e-9, abs_tol=1e-12):
                return f"has ΔR² {d} at `{where}.delta_r2.{k}`, not teacher − blind = {te - bl}"
    return None


def _runs_problem(data: dict) -> str | None:
    s, rs = data.get("summary") or {}, data.get("rows") or []
    if all(isinstance(s.get(k), int) for k in ("runs", "trained", "cached")) and s["trained"] + s["cached"] != s["runs"]:
        return f"has {s['trained']} trained and {s['cached']} cached runs in `summary`, not the {s['runs']} of `summary.runs`"
    if rs and isinstance(s.get("runs"), int) and len(rs) != s["runs"]:
        return f"has {len(rs)} `rows` for the {s['runs']} runs of `summary.runs`"
    times = [r["wall_time_s"] for r in rs if isinstance(r, dict) and _num(r.get("wall_time_s"))]
    if rs and _num(s.get("training_time_s_summed")) and not _close(s["training_time_s_summed"], sum(times), len(times)):
        return (f"has training_time_s_summed {number(s['training_time_s_summed'])} at `summary`, not the sum of the rows' "
                f"wall times, {number(sum(times))}")
    if _num(s.get("training_wall_time_s")) and _num(s.get("wall_time_s")) and s["training_wall_time_s"] > s["wall_time_s"]:
        return (f"has a training wall time of {number(s['training_wall_time_s'])} s at `summary.training_wall_time_s`, "
                f"longer than the whole run's {number(s['wall_time_s'])} s")
    return None


def _bench_problem(data: dict) -> str | None:
    import statistics

    med, samples = data.get("median") or {}, data.get("samples") or {}
    for k, vs in samples.items():
        if vs and _num(med.get(k)) and not _close(med[k], statistics.median(vs)):
            return f"has the median {number(med[k])} at `median.{k}`, not the median of `samples.{k}`, {number(statistics.median(vs))}"
    u, lstm, ratio = med.get("uwm_ms_per_step"), med.get("lstm_ms_per_step"), med.get("ratio_uwm_over_lstm")
    if _num(u) and _num(lstm) and lstm and _num(ratio) and not _close(ratio, u / lstm):
        return f"has the ratio {number(ratio)} at `median.ratio_uwm_over_lstm`, not uwm_ms_per_step / lstm_ms_per_step = {number(u / lstm)}"
    return None


def _paper_problem(data: dict) -> str | None:
    for i, r in _items(data, "rows"):
        rng = r.get("range")
        if isinstance(rng, list) and len(rng) == 2 and rng[0] > rng[1]:
            return f"has the interval [{number(rng[0])}, {number(rng[1])}] at `rows[{i}].range`, whose low end is above its high end"
        v = r.get("value")
        if r.get("kind") == "count" and v is not None and not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
            return out_of_range(f"rows[{i}].value", v, "[0, ∞) (an integer)", "a count")
    return None


def _multiverse_problem(data: dict) -> str | None:
    default = data.get("default") or {}
    envelope = {k: data.get(k) for k in ("profile", "provenance")}
    for i, u in _items(data, "universes"):
        for k, v in (u.get("differs") or {}).items():
            if (u.get("choices") or {}).get(k, v) != v or default.get(k) == v:
                return (f"has `universes[{i}].differs.{k}` = {v!r}, which is not a choice of `universes[{i}].choices` "
                        f"that differs from `default`")
        for name, sub in (u.get("data") or {}).items():
            problem = bounds_problem(name, {"experiment": name, **envelope, **sub})
            if problem:
                return f"in `universes[{i}].data.{name}` ({u.get('label')}): {problem}"
    return None


def _regime_universe_problem(data: dict) -> str | None:
    """The calibrated universe's payloads, within their experiments' ranges; its label names the regime."""
    u = data.get("universe")
    if not isinstance(u, dict):
        return None
    if u.get("differs", {}).get("regime") != "calibrated" or "regime" not in str(u.get("label")):
        return f"has `universe.differs` {u.get('differs')!r} without regime = calibrated, or a label without it"
    envelope = {k: data.get(k) for k in ("profile", "provenance")}
    for name, sub in (u.get("data") or {}).items():
        problem = bounds_problem(name, {"experiment": name, **envelope, **sub})
        if problem:
            return f"in `universe.data.{name}` ({u.get('label')}): {problem}"
    return None


BOUNDS: dict[str, tuple[Callable[[dict], str | None], ...]] = {
    "theorem": (_theorem_problem,),
    "invariants": (_invariants_problem,),
    "collapse": (lambda d: _probe_rows_problem(d, "rows", "sweep", "lstm_protocols"),),
    "context_probe": (_context_probe_problem,),
    "blind_rollout": (_rollout_problem,),
    "action_binding": (_action_binding_problem,),
    "ablations": (lambda d: _indicator_problem(d, "rows"),),
    "lstm_tuning": (_lstm_tuning_problem,),
    "protocol_validation": (_protocol_validation_problem,),
    "predictors": (_rollout_problem, lambda d: _indicator_problem(d, "indicator")),
    "belief": (_belief_problem,),
    "testbeds": (_testbeds_problem,),
    "multiverse": (_multiverse_problem,),
    "regime": (_regime_universe_problem,),
    "paper_reported": (_paper_problem,),
    "runs": (_runs_problem,),
    "bench": (_bench_problem,),
}
"""name: the checks of `bounds_problem`, each data -> clause or None."""


def bounds_problem(name: str, data: dict) -> str | None:
    """The first value of a schema-valid, seed-consistent file outside the range its definition
    allows, or the first relation between fields that cannot hold; None when there is none."""
    for check in BOUNDS.get(name, ()):
        problem = check(data)
        if problem:
            return problem
    return None


def profile_problem(data: dict, expected: str | None) -> str | None:
    """A clause when the file's profile is not the one the data folder is used as."""
    prof = data.get("profile")
    if expected is None or prof is None or prof == expected:
        return None
    return (f"is a {prof}-profile file in a {expected}-profile data folder"
            + (" (set PROFILE=smoke to use smoke data)" if prof == "smoke" else ""))



def _nonfinite(x, path=()):
    if isinstance(x, float) and not math.isfinite(x):
        return path, x
    items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, (list, tuple)) else ()
    for k, v in items:
        hit = _nonfinite(v, (*path, k))
        if hit:
            return hit
    return None


_VERDICTS: "collections.OrderedDict[bytes, str | None]" = collections.OrderedDict()
"""`value_problem`'s verdicts by the content of the dict they judged (`_content_key`). A
notebook hands the same file to twenty guarded builders, each of which asked jsonschema again
(0.1–0.6 s a time, most of a notebook's run); an edited dict has another content, so it is
judged again."""
_VERDICTS_KEPT = 256


def value_problem(data) -> str | None:
    """What a figure, table or audit rule must refuse in an already-loaded data dict: a
    non-finite number, a value of the wrong type (a numeric string, a string for a subtree) or
    a key one seed of a group lacks. Required keys are not asked for (callers may get partial
    dicts); `uwm.datafile.load` checks everything. The same content is judged once (`_VERDICTS`)."""
    if not isinstance(data, dict):
        return None
    key = _content_key(data)
    if key in _VERDICTS:
        _VERDICTS.move_to_end(key)
        return _VERDICTS[key]
    problem = _judge(data)
    _VERDICTS[key] = problem
    if len(_VERDICTS) > _VERDICTS_KEPT:
        _VERDICTS.popitem(last=False)
    return problem


def _content_key(data: dict) -> bytes:
    """A hash of `data`'s content: of its pickle, which tells a tuple from a list, 1 from 1.0
    and "1" from both, ten times faster than its `repr`; of the repr for what does not pickle."""
    try:
        raw = pickle.dumps(data, protocol=5)
    except Exception:  # noqa: BLE001 - any unpicklable content: the slower, equally exact key
        raw = repr(data).encode()
    return hashlib.blake2b(raw, digest_size=16).digest()


def _judge(data: dict) -> str | None:
    hit = _nonfinite(data)
    if hit:
        return f"has the non-finite number {hit[1]} at `{json_path(hit[0])}`"
    name = data.get("experiment")
    validator = VALIDATORS.get(name)
    if validator is None:
        return None
    errors = [e for e in validator.iter_errors(data) if e.validator in ("type", "oneOf")]
    if errors:
        return describe(min(errors, key=lambda e: len(e.absolute_path)))
    try:
        return consistency_problem(name, data)
    except (KeyError, TypeError):  # a partial dict without seeds: nothing to compare
        return None


class BadValue(ValueError):
    """A figure, table or audit function was given a value it must not silently drop."""


def refuse_bad_values(fn):
    """Wrap `fn(data, ...)` so that it raises `BadValue` (one sentence) instead of drawing,
    tabulating or judging around a bad value."""
    @functools.wraps(fn)
    def guarded(data, *args, **kwargs):
        problem = value_problem(data)
        if problem:
            raise BadValue(f"{fn.__name__}: the {data.get('experiment', '?')} data {problem}")
        return fn(data, *args, **kwargs)
    return guarded


guarded = refuse_bad_values
"""The decorator of every figure, table and prose builder that takes a data file's dict first
(`@schemas.guarded`, outermost): it draws, tabulates or writes nothing around a bad value."""


def unguarded(reason: str):
    """Mark a public `fn(data, ...)` as deliberately left without the guard, and say why: a
    helper that guarded builders call on data they have checked, where a second check would
    walk the whole file again at every call. The mark changes nothing at run time; the test of
    the guards accepts an unguarded builder only with it."""
    def mark(fn):
        fn.unguarded = reason
        return fn
    return mark
