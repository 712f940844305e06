"""Experiment 12 · testbeds (ours): its figure and tables (helpers shared by all in `uwm.plots`).

Every builder reads the testbeds' data file and, where it shows the spring beside them, the
spring's own files (`SPRING_FILES`, as loaded by `experiments.load_optional`: None when absent).
The spring's counterpart of each statistic is read from the run of its notebooks closest to the
testbeds' one (`SPRING_SOURCES`); a model or a quantity the spring's files do not have is shown as absent,
never filled in from another run.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import numbers, schemas, style
from ...plots import (categorical_axis, cond_label, count_cell, figure_legend, finite_values, interval_cell,
    label, lookup, MISSING, model_entries, offsets, parameter_count, points, reference_handle, series, subplots,
    summary_entries, symlog_axis)

TESTBEDS = ("ring", "cartpole", "pendulum")
"""The testbeds, in the order of every table (`compute.TESTBEDS`; not imported: compute needs torch)."""
SPRING = "spring"
NAMES = {SPRING: "spring", "ring": "ring walker", "cartpole": "CartPole (position only)",
         "pendulum": "Pendulum (position only)"}
"""Display names of the testbeds (the spring first, from its own files)."""
SHORT = {SPRING: "spring", "ring": "ring", "cartpole": "CartPole", "pendulum": "Pendulum"}
"""The testbeds' names in the figure's panel titles."""
MODELS = ("uwm", "lstm", "gru", "ortho")
MODEL_NAMES = {"uwm": "UWM-JEPA", "lstm": "LSTM-JEPA (tuned)", "gru": "GRU", "ortho": "Ortho-RNN"}
CONDITIONS = ("correct", "none", "shuffled_batch", "wrong")
HORIZONS = ("1", "3", "5")
ABSENT = "absent"
"""A table cell (and a figure's note) where a condition does not exist on a testbed (CartPole has
no "do nothing" action)."""
NOT_DEFINED = "n/a (vector latent)"
"""The density-matrix cells of a vector latent: it has no purity or entropy, and the table says so."""
LABEL_NAMES = {("ring", "first_half"): "walker in the first half of the ring",
               ("cartpole", "theta_dot"): "sign of the pole's angular velocity",
               ("cartpole", "x_dot"): "sign of the cart's velocity",
               ("pendulum", "theta_dot"): "sign of the angular velocity",
               (SPRING, "v"): "sign of v"}
"""The indicator's candidate labels at t + K as the tables name them (protocol §13)."""
TERMINATION_NAMES = {"cartpole": "continue", "cartpole_reject": "reject"}
"""CartPole's termination rules (training testbeds) by the name protocol §13 gives them."""

SPRING_FILES = ("context_probe", "blind_rollout", "action_binding")
"""The spring's data files this notebook reads beside its own (notebooks 03, 04 and 05)."""
SPRING_SOURCES = {
    "context_r2": ("context_probe", "rows", {"uwm": "uwm", "lstm": "lstm", "gru": "gru", "ortho": "ortho"}),
    "rollout": ("blind_rollout", "rows", {"uwm": "uwm", "lstm": "lstm_mlp"}),
    "indicator": ("action_binding", "indicator", {"uwm": "uwm_teacher"}),
}
"""Where the spring's counterpart of each statistic comes from: (file, rows, {our model: its
model}). The context probe: notebook 03's encoders (the same teacher-target runs as here). The
blind rollout: notebook 04's action-free runs, the LSTM-JEPA with its plain MLP predictor (the
testbeds' one; the spring has no GRU or orthogonal-RNN rollout). The indicator: notebook 05's
teacher-forced UWM-JEPA, the testbeds' training target; the spring trains its LSTM-JEPA for the
indicator on counterfactual targets only, so it has no counterpart there."""
ROLLOUT_KEYS = ("teacher_r2", "blind_r2", "delta_r2", "retrieval", "retrieval_no_predictor")


# --------------------------------------------------------------------------- what the data hold

def _testbeds(data) -> list:
    have = list((data.get("testbeds") or {}))
    return [t for t in TESTBEDS if t in have] + [t for t in have if t not in TESTBEDS]


def _models(data) -> list:
    ms = list(lookup(data, "config", "models") or MODELS)
    return [m for m in ms if any(r.get("model") == m for r in data["rows"])]


@schemas.guarded
def testbeds(data: dict) -> list:
    """The testbeds of the data file, in `TESTBEDS` order."""
    return _testbeds(data)


@schemas.guarded
def models(data: dict) -> list:
    """The models of the data file, in the configuration's order."""
    return _models(data)


def model_name(m) -> str:
    return MODEL_NAMES.get(m, label(m))


def testbed_name(t) -> str:
    return NAMES.get(t, str(t).replace("_", " "))


def label_name(testbed, which) -> str:
    return LABEL_NAMES.get((testbed, which), str(which).replace("_", " "))


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def horizons(data) -> list:
    """The blind rollout's horizons k, as the rows key them."""
    return [str(k) for k in (lookup(data, "config", "horizons") or HORIZONS)]


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def conditions(data) -> list:
    """The action conditions of the indicator, in the configuration's order."""
    return list(lookup(data, "config", "conditions") or CONDITIONS)


def spring_files(spring) -> dict:
    """The spring's files of `SPRING_FILES` from `spring` ({name: loaded file or None}), None
    where absent; a file that holds a bad value is refused (`schemas.BadValue`)."""
    spring = dict(spring or {})
    for name, d in spring.items():
        problem = schemas.value_problem(d) if d else None
        if problem:
            raise schemas.BadValue(f"the spring's {name} data {problem}")
    return {name: spring.get(name) for name in SPRING_FILES}


def _spring_path(key, sub) -> tuple[str, tuple] | None:
    """(source of `SPRING_SOURCES`, path in its rows) of testbeds quantity key/sub."""
    if key == "context_r2":
        return "context_r2", ("probe_r2",)
    if key in ROLLOUT_KEYS:
        return "rollout", (key, *sub)
    if key == "indicator":
        if sub == ("target",):
            return "indicator", ("target", "accuracy")
        if sub and sub[0] == "conditions":
            return "indicator", ("conditions", *sub[1:], "accuracy")
    if key == "parameters":
        return "context_r2", ("parameters",)
    return None


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def seed_values(data, spring, testbed, model, key, *sub):
    """The per-seed values of quantity key/sub of `model` on `testbed` (the spring: from its own
    files), as a float array; None when the model or the quantity is absent there (a model not
    run, a condition that does not exist, a file not there). A value some seeds lack raises."""
    if testbed == SPRING:
        where = _spring_path(key, sub)
        if where is None:
            return None
        source, path = where
        name, rows_key, mapping = SPRING_SOURCES[source]
        d = spring.get(name)
        if not d or model not in mapping:
            return None
        rows = [r for r in d.get(rows_key, []) if r.get("model") == mapping[model]]
    else:
        rows, path = [r for r in data["rows"] if r.get("testbed") == testbed and r.get("model") == model], (key, *sub)
    if not rows:
        return None
    raw = [lookup(r, *path) for r in rows]
    if key == "parameters":
        raw = [parameter_count(v) for v in raw]
    v = finite_values(raw)
    return v if v.size else None


def _cell(values) -> str:
    """"mean [95 % bootstrap interval]" over seeds; "—" for a quantity absent."""
    return MISSING if values is None else interval_cell(values)


def _spring_has(spring, name) -> bool:
    return bool(spring.get(name))


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def columns(data, spring) -> list:
    """The testbeds of the headline figure and tables: the spring first when any of its files is there."""
    return ([SPRING] if any(spring.values()) else []) + _testbeds(data)


# --------------------------------------------------------------------------- the headline figure

def _note(ax, text, x=0.98, y=0.97, ha="right", va="top", **kw):
    ax.text(x, y, text, transform=ax.transAxes, ha=ha, va=va, fontsize=style.FONT["note"],
            color=style.GREYS["dark"], **kw)


def _absent_models(data, spring, testbed, key, *sub) -> list:
    return [m for m in _models(data) if seed_values(data, spring, testbed, m, key, *sub) is None]


def _context_panel(ax, data, spring, testbed, ms):
    for i, m in enumerate(ms):
        v = seed_values(data, spring, testbed, m, "context_r2")
        if v is not None:
            points(ax, i, v, m, width=0.45, size=3.5)
    ax.axhline(0, **style.REFERENCE["zero"])
    categorical_axis(ax, [label(m) for m in ms], rotation=40)
    ax.set_xlim(-0.6, len(ms) - 0.4)
    ax.set_ylabel("context probe $R^2$")
    gone = _absent_models(data, spring, testbed, "context_r2")
    if gone:
        _note(ax, "not run: " + ", ".join(label(m) for m in gone))


def _rollout_panel(ax, data, spring, testbed, ms, ks):
    offs = dict(zip(ms, offsets(len(ms), 0.9)))
    drawn = []
    for m in ms:
        per_k = [seed_values(data, spring, testbed, m, "delta_r2", k) for k in ks]
        if any(v is None for v in per_k):
            continue
        drawn.append(series(ax, [int(k) for k in ks], np.asarray(per_k).T.tolist(), m, how="median",
                            offset=offs[m]))
    ax.axhline(0, **style.REFERENCE["zero"])
    symlog_axis(ax, np.concatenate([d.ravel() for d in drawn]) if drawn else [0.0])
    ax.set_xticks([int(k) for k in ks])
    ax.set_xlim(int(ks[0]) - 1, int(ks[-1]) + 1)
    ax.set_ylabel("$\\Delta R^2$ (lower is better)")
    gone = _absent_models(data, spring, testbed, "delta_r2", ks[0])
    if gone:
        _note(ax, "not run: " + ", ".join(label(m) for m in gone), y=0.03, va="bottom")


def _indicator_panel(ax, data, spring, testbed, ms, conds) -> bool:
    """Indicator accuracy per column (the target-latent readout, then each condition) and model,
    with the majority class of the evaluation set; a condition absent on the testbed says so.
    Returns whether a majority line was drawn."""
    cols = ["target", *conds]
    offs = dict(zip(ms, offsets(len(ms), 0.8)))
    accs = []
    for m in ms:
        for j, c in enumerate(cols):
            v = seed_values(data, spring, testbed, m, "indicator", *(("target",) if c == "target" else ("conditions", c)))
            if v is not None:
                points(ax, j + offs[m], v, m, width=0.16, size=3.0)
                accs += list(v)
    for j, c in enumerate(cols):
        if c != "target" and all(seed_values(data, spring, testbed, m, "indicator", "conditions", c) is None for m in ms):
            if testbed != SPRING or _spring_has(spring, "action_binding"):
                ax.text(j, 0.5, ABSENT, transform=ax.get_xaxis_transform(), rotation=90, ha="center", va="center",
                        fontsize=style.FONT["note"], color=style.GREYS["dark"])
    maj = majority(data, spring, testbed)
    if maj is not None:
        ax.axhline(maj, **style.REFERENCE["majority"])
        accs.append(maj)
    ax.axvline(0.5, **style.REFERENCE["level"])  # the target-latent readout | the blind rollouts
    categorical_axis(ax, [cond_label(c) for c in cols], rotation=40)
    ax.set_xlim(-0.6, len(cols) - 0.4)
    if accs:
        ax.set_ylim(max(0.0, min(accs) - 0.05), min(1.0, max(accs) + 0.05) + 0.01)
    ax.set_ylabel("indicator accuracy")
    gone = [m for m in ms if all(seed_values(data, spring, testbed, m, "indicator", *s) is None
                                 for s in [("target",)] + [("conditions", c) for c in conds])]
    if gone and accs:
        _note(ax, "not run: " + ", ".join(label(m) for m in gone))
    return maj is not None


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def majority(data, spring, testbed):
    """The majority-class accuracy of the indicator's evaluation set (the spring: the mean over
    the teacher-forced UWM-JEPA's evaluation sets); None when not recorded."""
    if testbed == SPRING:
        d = spring.get("action_binding")
        name, rows_key, mapping = SPRING_SOURCES["indicator"]
        rows = [r for r in (d or {}).get(rows_key, []) if r.get("model") == mapping["uwm"]]
        v = finite_values([r.get("majority_accuracy") for r in rows])
        return float(v.mean()) if v.size else None
    return lookup(data, "testbeds", testbed, "diagnostics", "leakage", "majority_accuracy")


SPRING_NOTEBOOKS = {"context_probe": "03", "blind_rollout": "04", "action_binding": "05"}
"""The notebooks that draw the spring's files (a figure names them, not the files' code names)."""


def _missing_file(ax, name):
    ax.set_xticks([])
    ax.set_yticks([])
    _note(ax, f"the data of notebook {SPRING_NOTEBOOKS.get(name, name)}\nare not in the data folder", x=0.5, y=0.5,
          ha="center", va="center")


@schemas.guarded
def fig_testbeds(data: dict, spring: dict | None = None) -> Figure:
    """Every testbed's headline statistics beside the spring's (one row each, the spring first
    when its files are given): A, the context probe's held-out R² per model (mean, 95 % bootstrap
    interval, every seed); B, ΔR² = teacher − blind at k = 1, 3, 5 (median, interquartile range,
    every seed, symlog axis: `style.UNBOUNDED_RULE`); C, indicator accuracy on the target latents
    and under each action condition, with the majority class (dashed). A model or condition a
    testbed lacks is named in the panel, never drawn."""
    spring = spring_files(spring)
    cols = columns(data, spring)
    ms, ks, conds = _models(data), horizons(data), conditions(data)
    fig, axes = subplots(style.TEXT_WIDTH, 1.7 * len(cols) + 0.55, len(cols), 3, width_ratios=[0.8, 1.0, 1.45])
    axes = axes.reshape(len(cols), 3)
    letters = iter("ABCDEFGHIJKLMNOPQRSTUVWXYZ")
    drew_majority = False
    for row, t in enumerate(cols):
        a, b, c = axes[row]
        for ax, source in ((a, "context_probe"), (b, "blind_rollout"), (c, "action_binding")):
            if t == SPRING and not _spring_has(spring, source):
                _missing_file(ax, source)
            elif ax is a:
                _context_panel(ax, data, spring, t, ms)
            elif ax is b:
                _rollout_panel(ax, data, spring, t, ms, ks)
            else:
                drew_majority |= _indicator_panel(ax, data, spring, t, ms, conds)
        name = SHORT.get(t, testbed_name(t))
        style.panel(a, next(letters), f"{name}: context")
        style.panel(b, next(letters), f"{name}: blind rollout")
        style.panel(c, next(letters), f"{name}: indicator")
        if row < len(cols) - 1:
            for ax in (a, b, c):
                ax.tick_params(labelbottom=False)
        else:
            b.set_xlabel("rollout horizon $k$")
    entries = model_entries(ms, label)
    if drew_majority:
        entries.append((reference_handle("majority"), "majority class"))
    figure_legend(fig, entries + summary_entries("mean", "median"), ncols=4)
    return fig


# --------------------------------------------------------------------------- tables

@schemas.guarded
def table_choices(data: dict):
    """Per testbed, protocol §13's open choices on the validation seeds' episodes: each candidate
    label (and CartPole's termination rules, on the chosen label) with its class balance, the
    majority class, and the held-out accuracy of a readout of the last token and of the last
    few tokens (the leakage the rule minimises); which one was chosen."""
    n_last = last_tokens(data)
    header = ["testbed", "choice", "candidate", "episodes", "class balance", "majority accuracy",
              "last-token accuracy", f"last-{n_last}-token accuracy", "chosen"]
    out = []
    for t in _testbeds(data):
        tb = data["testbeds"][t]
        for which, rec in (tb.get("label_candidates") or {}).items():
            out.append([testbed_name(t), "indicator label", label_name(t, which), *_leak_cells(rec),
                        "yes" if which == tb.get("label") else ""])
        for rule, rec in (tb.get("termination_candidates") or {}).items():
            out.append([testbed_name(t), "termination", TERMINATION_NAMES.get(rule, rule), *_leak_cells(rec),
                        "yes" if rule == tb.get("training_testbed") else ""])
    return header, out


@schemas.unguarded("the figure, tables and prose call it on data they have checked")
def last_tokens(data):
    """How many last observed tokens the leakage readout reads (`n_last` of the records)."""
    for tb in (data.get("testbeds") or {}).values():
        for rec in (tb.get("label_candidates") or {}).values():
            if rec.get("n_last") is not None:
                return rec["n_last"]
    return "n"


def _fmt(x) -> str:
    """A recorded number of the table (a string or a boolean raises; an absent one is "—")."""
    return numbers.fmt(numbers.number(x))


def _leak_cells(rec) -> list:
    return [str(rec.get("n", MISSING)), *(_fmt(rec.get(k)) for k in
                                          ("class_balance", "majority_accuracy", "last_token_accuracy",
                                           "last_tokens_accuracy"))]


@schemas.guarded
def table_task(data: dict, spring: dict | None = None):
    """Per testbed, the task without a model, on the indicator's evaluation episodes: the chosen
    label, its class balance and leakage, and the share of labels the testbed flips when the true
    actions are replaced under each condition ("absent" where the condition does not exist). The
    spring's row is notebook 05's task diagnostics (its oracle flip shares), when given."""
    spring = spring_files(spring)
    n_last = last_tokens(data)
    conds = [c for c in conditions(data) if c != "correct"]
    header = ["testbed", "label", "actions", "episodes", "class balance", "majority accuracy", "last-token accuracy",
              f"last-{n_last}-token accuracy", *(f"labels flipped: {cond_label(c)}" for c in conds)]
    out = []
    task = (spring.get("action_binding") or {}).get("task")
    if task:
        counts = task.get("class_counts") or []
        n = sum(counts) if counts else task.get("n")
        acts = lookup(spring["action_binding"], "config", "actions")
        out.append([testbed_name(SPRING), label_name(SPRING, "v"), actions_text(acts), str(n if n else MISSING),
                    _fmt(counts[1] / n) if len(counts) == 2 and n else MISSING,
                    _fmt(max(counts) / n) if counts and n else MISSING,
                    _fmt(task.get("last_token_accuracy")), MISSING,
                    *(_fmt(lookup(task, "oracle_flip_share", c)) if lookup(task, "oracle_flip_share", c)
                      is not None else ABSENT for c in conds)])
    for t in _testbeds(data):
        tb = data["testbeds"][t]
        diag = tb.get("diagnostics") or {}
        leak = diag.get("leakage") or {}
        flips = diag.get("flip_share") or {}
        out.append([testbed_name(t), label_name(t, tb.get("label")), actions_text(diag.get("action_values")),
                    str(leak.get("n", MISSING)),
                    *(_fmt(leak.get(k)) for k in ("class_balance", "majority_accuracy", "last_token_accuracy",
                                                         "last_tokens_accuracy")),
                    *(ABSENT if flips.get(c) is None else _fmt(flips[c]) for c in conds)])
    return header, out


def actions_text(values) -> str:
    """An action alphabet's values as a list ("−1, 0, 1"): settings of the testbed, not results."""
    if not isinstance(values, (list, tuple)) or not values:
        return MISSING
    return ", ".join(f"{numbers.number(v):g}".replace("-", "−") for v in values)


@schemas.guarded
def table_testbeds(data: dict, spring: dict | None = None):
    """Per testbed (the spring first, from its own files) and model: the context probe's R²,
    the indicator's accuracy on the target latents and under each action condition, and the
    parameter count; mean [95 % bootstrap interval] over seeds, "absent" for a condition the
    testbed lacks, "—" for a model or quantity not run there."""
    spring = spring_files(spring)
    conds = conditions(data)
    header = ["testbed", "model", "context R²", "indicator: target latent",
              *(f"indicator: {cond_label(c)}" for c in conds), "parameters"]
    out = []
    for t in columns(data, spring):
        for m in _models(data):
            cells = [_cell(seed_values(data, spring, t, m, "context_r2")),
                     _cell(seed_values(data, spring, t, m, "indicator", "target"))]
            for c in conds:
                v = seed_values(data, spring, t, m, "indicator", "conditions", c)
                absent = v is None and _condition_absent(data, spring, t, c)
                cells.append(ABSENT if absent else _cell(v))
            p = seed_values(data, spring, t, m, "parameters")
            out.append([testbed_name(t), model_name(m), *cells, MISSING if p is None else count_cell(p)])
    return header, out


def _condition_absent(data, spring, testbed, c) -> bool:
    """Condition `c` does not exist on `testbed` (no model has it there, and the file is there)."""
    if testbed == SPRING:
        return False
    return all(seed_values(data, spring, testbed, m, "indicator", "conditions", c) is None for m in _models(data))


@schemas.guarded
def table_rollout(data: dict, spring: dict | None = None):
    """Per testbed (the spring first: notebook 04's action-free runs), model and horizon k: the
    teacher and blind R² of the probe fitted on target latents, ΔR², top-1 retrieval of the
    predicted latent and its no-predictor baseline; mean [95 % bootstrap interval] over seeds,
    one row "—" for a model not run there."""
    spring = spring_files(spring)
    ks = horizons(data)
    header = ["testbed", "model", "k", "teacher R²", "blind R²", "ΔR²", "top-1 retrieval", "no-predictor retrieval"]
    out = []
    for t in columns(data, spring):
        for m in _models(data):
            vals = {k: [seed_values(data, spring, t, m, key, k) for key in ROLLOUT_KEYS] for k in ks}
            if all(v is None for k in ks for v in vals[k]):
                out.append([testbed_name(t), model_name(m), MISSING] + [MISSING] * len(ROLLOUT_KEYS))
                continue
            out += [[testbed_name(t), model_name(m), k, *(_cell(v) for v in vals[k])] for k in ks]
    return header, out


@schemas.guarded
def table_belief(data: dict):
    """On the ring, against the exact posterior (the forward algorithm), notebook 09's tests per
    model: the held-out R² of the linear probe from the context latent to the posterior over the
    cells (its mean) and to the posterior's Shannon entropy (its uncertainty), (UWM-JEPA) the
    Spearman correlation of S(ρ_S) with that entropy, and the calibration of a logistic readout of
    the cell beside the posterior's own (expected calibration error, log-loss); mean [95 %
    bootstrap interval] over seeds."""
    header = ["model", "R² of the posterior", "R² of its entropy", "Spearman S(ρ_S) vs posterior entropy",
              "readout ECE", "posterior ECE", "readout log-loss", "posterior log-loss"]
    out = []
    for m in _models(data):
        post = seed_values(data, {}, "ring", m, "belief", "posterior_r2")
        if post is None:
            continue
        cells = [_cell(post)]
        for path in (("entropy_r2",), ("entropy_spearman",), ("calibration", "readout_ece"),
                     ("calibration", "posterior_ece"), ("calibration", "readout_log_loss"),
                     ("calibration", "posterior_log_loss")):
            v = seed_values(data, {}, "ring", m, "belief", *path)
            cells.append(NOT_DEFINED if v is None else _cell(v))
        out.append([model_name(m), *cells])
    return header, out


FINGERPRINTS = ("purity", "reduced_purity", "distance_to_mixed", "effective_rank")
"""The regime fingerprints the data record (protocol §11): the joint state's purity Tr ρ², the
reduced state's, the HS distance to the maximally mixed state I/D (UWM-JEPA only) and the
effective rank of the context latents (every model)."""


@schemas.guarded
def table_fingerprints(data: dict):
    """Per testbed and model, the regime fingerprints of the context states on held-out episodes:
    purity of ρ and of ρ_S, HS distance to I/D, effective rank of the latents and the latent's
    size; mean [95 % bootstrap interval] over seeds; the density-matrix ones are UWM-JEPA's only."""
    header = ["testbed", "model", "purity Tr ρ²", "purity Tr ρ_S²", "distance to I/D", "effective rank", "latent size"]
    out = []
    for t in _testbeds(data):
        for m in _models(data):
            cells = []
            for key in FINGERPRINTS:
                v = seed_values(data, {}, t, m, "fingerprints", key)
                cells.append(NOT_DEFINED if v is None and key != "effective_rank" else _cell(v))
            size = seed_values(data, {}, t, m, "fingerprints", "latent_dim")
            out.append([testbed_name(t), model_name(m), *cells, MISSING if size is None else count_cell(size)])
    return header, out
