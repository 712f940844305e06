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
"""
from __future__ import annotations

import functools
import inspect
import math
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
COUNTS = {"type": "array", "items": INT, "minItems": 1}
NUMS = {"type": "array", "items": NUM}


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


PER_K = obj(values=NUM, min_props=1)
"""{"1": 0.9, "3": 0.8, ...}: one number per horizon."""
SEEDS = {"type": "array", "items": INT, "minItems": 1, "uniqueItems": True}
PARAMS = {"oneOf": [INT, obj({"total": INT}, ["total"], values=INT)]}
READOUT = obj({"accuracy": NUM, "predicted_counts": COUNTS, "mean_abs_margin": NUM,
               "latent_distance_to_target": NUM}, ["accuracy"])
INDICATOR_ROW = {"parameters": PARAMS, "n_train": INT, "n_eval": INT, "class_counts": COUNTS,
                 "majority_accuracy": NUM, "target": READOUT, "target_effective_rank": NUM,
                 "target_latent_spread": NUM, "final_loss": NUM,
                 "conditions": obj(values=READOUT, min_props=1)}
PROBE = {"final_loss": NUM, "probe_r2": NUM, "effective_rank": NUM, "pairwise_distance": NUM,
         "latent_dim": INT, "collapsed": BOOL, "parameters": PARAMS}


CHECKS = obj({"stop_gradient": obj({"ok": BOOL, "text": STR, "n_models": INT}, ["ok", "text"])})
"""Implementation checks made on the trained models where the runs are made (`uwm.evaluate`),
for the audit to judge without building a model."""


def experiment(props: dict, required=()) -> dict:
    """The envelope every `python -m uwm run` file shares, plus the experiment's own keys."""
    base = {"experiment": STR, "profile": STR, "seeds": SEEDS, "config": {"type": "object"},
            "provenance": obj({"seeds": {"type": "array", "items": INT}, "profile": STR,
                               "git_commit": STR, "wall_time_s": NUM}),
            "checks": CHECKS}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
            "properties": {**base, **props},
            "required": ["experiment", "profile", "provenance", "rows", *required]}


SCHEMAS: dict[str, dict] = {
    "theorem": experiment({
        "rows": rows(obj({"d": INT, "pair": INT, "seed": INT, "kind": STR, "closed_form": NUM,
                          "numerical_min": NUM, "aligned_loss": NUM, "abs_err": NUM, "rel_err": NUM,
                          "gap": NUM, "aligned_abs_err": NUM, "n_starts": INT, "start_losses": NUMS,
                          "iterations": {"type": "array", "items": INT}, "haar_loss_min": NUM,
                          "s2_closed_form": NUM, "s2_aligned_loss": NUM, "s2_numerical_min": NUM},
                         ["d", "seed", "abs_err", "gap"])),
        "summary": {"type": "array", "items": obj({"d": INT, "n_pairs": INT, "max_abs_err": NUM,
                                                     "held": BOOL}, ["d"])},
        "orbit": obj({"d": INT, "rho": NUMS, "sigma": NUMS, "projection": NUMS, "optimum": NUMS,
                      "samples": {"type": "array", "items": NUMS}, "sample_loss": NUMS,
                      "closed_form": NUM}),
        "config": obj({"tolerances": obj(values=NUM)}),
    }, ["config", "summary", "orbit"]),
    "invariants": experiment({
        "steps": {"type": "array", "items": INT},
        "rows": rows(obj({"seed": INT, "dtype": STR, "n_states": INT, "max_spectrum_drift": NUM,
                          "max_purity_drift": NUM, "max_entropy_drift": NUM, "h1_h0_ratio": NUM,
                          "per_step": obj(values=NUMS)},
                         ["seed", "dtype", "max_spectrum_drift", "max_purity_drift"])),
        "config": obj({"n_states": INT, "n_steps": INT}),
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
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "probe_r2": NUM,
                          "untrained_probe_r2": NUM, "probe_r2_x_now": NUM, "probe_r2_v_now": NUM},
                         ["model", "seed", "probe_r2"])),
        # t and p are null with a single seed (no test possible), as compute writes them
        "welch": obj(values=obj({"t": {"type": ["number", "null"]}, "p": {"type": ["number", "null"]}})),
        "token_baselines": obj(values=NUM),
        "config": obj({"window": INT}),
    }, ["config", "welch"]),
    "blind_rollout": experiment({
        "horizons": {"type": "array", "items": INT, "minItems": 1},
        "retrieval_horizons": {"type": "array", "items": INT},
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "final_loss": NUM,
                          **{k: PER_K for k in ("teacher_r2", "blind_r2", "delta_r2", "retrieval",
                                                "retrieval_no_predictor", "blind_target_distance",
                                                "blind_fit_r2", "orbit_teacher_r2", "orbit_blind_r2",
                                                "spectrum_gap", "hs_sq")}},
                         ["model", "seed", "delta_r2", "blind_r2", "teacher_r2"])),
    }, ["config", "horizons", "retrieval_horizons"]),
    "action_binding": experiment({
        "rows": rows(obj({"model": STR, "protocol": STR, "seed": INT, "h1_h0_ratio": NUM,
                          "h1_h0_ratio_init": NUM, "commutator_ratio": NUM, "h1_init_scale": NUM,
                          "weight_decay": NUM, "parameters": PARAMS, "final_loss": NUM,
                          "ratio_curve": {"type": "array", "items": NUMS}},
                         ["model", "protocol", "seed", "h1_h0_ratio"])),
        "indicator": rows(obj({"model": STR, "seed": INT, **INDICATOR_ROW}, ["model", "seed", "conditions"])),
        "battery": {"type": "array", "items": obj({"model": STR, "seed": INT, "commutator_ratio": NUM,
                                                     "hs_distance": obj(values=NUM, min_props=1)},
                                                    ["model", "seed", "hs_distance"])},
        "task": obj({"oracle_flip_share": obj(values=NUM), "n": INT, "class_counts": COUNTS,
                     "last_token_accuracy": NUM}),
        "config": obj({"n_eval": INT, "n_train": INT, "cf_variants": obj(),
                       "actions": {"type": "array", "items": INT, "minItems": 1}}),
    }, ["config", "indicator", "battery", "task"]),
    "ablations": experiment({
        "rows": rows(obj({"hidden": INT, "lr": NUM, "seed": INT, **INDICATOR_ROW},
                         ["hidden", "lr", "seed", "conditions"])),
        "supervised": rows(obj({"hidden": INT, "seed": INT, "parameters": PARAMS, "final_loss": NUM,
                                "correct": NUM, "wrong": NUM, "majority_accuracy": NUM},
                               ["hidden", "seed", "correct", "wrong"])),
        "full_state": rows(obj({"model": STR, "seed": INT, "target_mean_r2": NUM, "blind_mean_r2": NUM,
                                "per_component": obj(values=obj(values=NUM)),
                                "blind_velocity_sign_accuracy": NUM, "target_velocity_sign_accuracy": NUM},
                               ["model", "seed", "blind_mean_r2", "blind_velocity_sign_accuracy"])),
        "config": obj({"n_eval": INT, "n_train": INT}),
    }, ["config", "supervised", "full_state"]),
    "lstm_tuning": experiment({
        "validation_seeds": SEEDS, "reporting_seeds": SEEDS,
        "trials": rows(obj({"number": INT, "state": STR, "params": obj(), "value": NUM, "recipe": obj(),
                            "per_seed": rows(obj({"seed": INT, **PROBE}, ["seed", "probe_r2"]))},
                           ["number", "params", "value", "recipe", "per_seed"])),
        "rows": rows(obj({"trial": INT, "seed": INT, **PROBE}, ["trial", "seed", "probe_r2"])),
        "importances": obj(),
        "chosen": obj({"protocol": {"enum": ["authors", "tuned"]}, "trial": INT, "overrides": obj(),
                       "objective": NUM, "authors_objective": NUM},
                      ["protocol", "trial", "overrides", "objective", "authors_objective"]),
    }, ["config", "trials", "chosen", "validation_seeds", "reporting_seeds"]),
    "protocol_validation": experiment({
        "validation_seeds": SEEDS,
        "rows": rows(obj({"filter_tying": STR, "seed": INT, **PROBE}, ["filter_tying", "seed", "probe_r2"])),
        "scores": obj(values=NUM, min_props=1),
        "chosen": obj({"filter_tying": {"enum": ["none", "h0", "unitary"]}, "score": NUM},
                      ["filter_tying", "score"]),
    }, ["config", "scores", "chosen", "validation_seeds"]),
    "predictors": experiment({
        "models": {"type": "array", "items": STR, "minItems": 1},
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "final_loss": NUM,
                          "action_ratio": {"type": ["number", "null"]},
                          **{k: PER_K for k in ("teacher_r2", "blind_r2", "delta_r2", "retrieval",
                                                "retrieval_no_predictor", "spectrum_gap", "hs_sq")}},
                         ["model", "seed", "parameters", "delta_r2", "retrieval"])),
        "indicator": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS,
                               "action_ratio": {"type": ["number", "null"]}, **INDICATOR_ROW},
                              ["model", "seed", "parameters", "conditions"])),
        "config": obj({"models": obj(min_props=1), "n_eval": INT, "n_train": INT}),
    }, ["config", "models", "indicator"]),
    "belief": experiment({
        "posterior": obj(values=obj({"coverage_90": obj(values=NUM), "mean_std_v": NUM,
                                     "mean_entropy": NUM, "posterior_mean_v_r2": NUM},
                                    ["coverage_90", "mean_std_v"]), min_props=1),
        "rows": rows(obj({"model": STR, "seed": INT, "parameters": PARAMS, "latent": STR,
                          "mean_v_r2": PER_K, "std_v_r2": PER_K, "v_r2": PER_K,
                          "entropy_spearman_joint": obj(values={"type": ["number", "null"]}),
                          "entropy_spearman_reduced": obj(values={"type": ["number", "null"]}),
                          "coverage": obj(values=obj(values=NUM))},
                         ["model", "seed", "mean_v_r2", "std_v_r2", "coverage"])),
        "config": obj({"models": {"type": "array", "items": STR}, "n_eval": INT, "n_train": INT}),
    }, ["config", "posterior"]),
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
                                          "where": STR, "source": STR, "n_seeds": INT,
                                          "value": {"type": ["number", "array", "null"], "items": NUM},
                                          "mean": {"type": ["number", "null"]},
                                          "std": {"type": ["number", "null"]}},
                                         ["id"]))},
    },
    "runs": {
        "type": "object", "required": ["summary", "rows"],
        "properties": {"summary": obj({"runs": INT, "trained": INT, "cached": INT, "wall_time_s": NUM,
                                       "training_wall_time_s": NUM, "training_time_s_summed": NUM,
                                       "experiment_wall_time_s": obj(values=NUM)}),
                       "rows": {"type": "array", "items": obj({"key": STR, "model": STR, "seed": INT,
                                                               "steps": INT, "cached": BOOL, "wall_time_s": NUM,
                                                               "used_by": {"type": "array", "items": STR}},
                                                              ["key", "wall_time_s"])}},
    },
    "bench": {
        "type": "object", "required": ["median"],
        "properties": {"median": obj(values=NUM), "samples": obj(values=NUMS),
                       "phases_ms": obj(values=obj(values=NUM))},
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
    if v in ("minItems", "minProperties"):
        return f"has an empty `{where}`"
    if v == "uniqueItems":
        return f"repeats a value in `{where}`"
    if v == "oneOf":
        return f"has {_kind(inst)} at `{where}`, which is neither an integer nor a parameter-count object"
    return f"fails the schema at `{where}` ({v})"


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
    """Each universe's payload of each experiment, checked as that experiment's own file."""
    envelope = {k: data.get(k) for k in ("profile", "provenance")}
    for i, u in enumerate(data.get("universes", [])):
        for name, sub in u["data"].items():
            full = {"experiment": name, **envelope, **sub}
            problem = schema_problem(name, full) or consistency_problem(name, full)
            if problem:
                return f"in `universes[{i}].data.{name}` ({u['label']}): {problem}"
    return None


def consistency_problem(name: str, data: dict) -> str | None:
    """The first seed, duplicate or missing-key inconsistency of a schema-valid file, or None."""
    if name == "multiverse":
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


def value_problem(data) -> str | None:
    """What a figure, table or audit rule must refuse in an already-loaded data dict: a
    non-finite number, a value of the wrong type (a numeric string, a string for a subtree) or
    a key one seed of a group lacks. Required keys are not asked for (callers may get partial
    dicts); `uwm.datafile.load` checks everything."""
    if not isinstance(data, dict):
        return None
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


def guard_module(namespace: dict) -> None:
    """Apply `refuse_bad_values` to every public function of a module whose first parameter
    is `data` (call at the end of the module: `guard_module(globals())`)."""
    for name, fn in list(namespace.items()):
        if (inspect.isfunction(fn) and not name.startswith("_") and fn.__module__ == namespace["__name__"]
                and next(iter(inspect.signature(fn).parameters), None) == "data"):
            namespace[name] = refuse_bad_values(fn)
