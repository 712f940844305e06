"""Every bad data file a new user tried (issue 15), and more: one sentence, exit status 2.

Each case copies the committed data/ into a tmp folder, breaks one file, and runs
`python -m uwm check-data` (what `make figures` runs before any notebook) in-process. The message
must name the file, the JSON path where there is one, and what is wrong, on one line.
`CASES` is also the table of the issue's closing note (`python tests/test_bad_input.py`).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import pytest

from uwm import cli, datafile, paths


def _j(f, name):
    return json.loads((f / f"{name}.json").read_text())


def _put(f, name, obj):
    (f / f"{name}.json").write_text(json.dumps(obj))


def edit(name, fn):
    """A case that loads data/NAME.json, applies `fn` to it and writes it back."""
    def apply(folder):
        obj = _j(folder, name)
        fn(obj)
        _put(folder, name, obj)
    return apply


def _set(path, value):
    def fn(obj):
        *head, last = path
        node = obj
        for p in head:
            node = node[p]
        node[last] = value
    return fn


def _del(path):
    def fn(obj):
        *head, last = path
        node = obj
        for p in head:
            node = node[p]
        del node[last]
    return fn


def _smoke_collapse(folder):
    src = paths.BUILD / "smoke" / "data" / "collapse.json"
    obj = _j(folder, "collapse")
    if src.is_file():  # a real smoke file when `make smoke` has run; else the same, relabelled
        obj = json.loads(src.read_text())
    obj["profile"] = obj["provenance"]["profile"] = "smoke"
    _put(folder, "collapse", obj)


def _duplicate_row(obj):
    obj["rows"].append(dict(obj["rows"][0]))


def _drop_seed_of_one_model(obj):
    obj["rows"] = [r for r in obj["rows"] if not (r["model"] == "lstm" and r["seed"] == 123)]


def _variant_on_second_seed(obj):
    r = next(r for r in obj["rows"] if r["protocol"] == "cf_lr3e-4")
    r["seed"] = obj["seeds"][1]


def _huge(folder):
    with open(folder / "theorem.json", "r+b") as f:  # sparse: no disk space used
        f.truncate(datafile.MAX_BYTES + 2**20)


def _symlink_loop(folder):
    (folder / "collapse.json").unlink()
    os.symlink("collapse.json", folder / "collapse.json")


def _dangling(folder):
    (folder / "collapse.json").unlink()
    os.symlink("nowhere.json", folder / "collapse.json")


def _directory(folder):
    (folder / "blind_rollout.json").unlink()
    (folder / "blind_rollout.json").mkdir()


def _text(name, old, new):
    def apply(folder):
        p = folder / f"{name}.json"
        text = p.read_text()
        assert old in text
        p.write_text(text.replace(old, new, 1))
    return apply


def _nested(folder):
    (folder / "invariants.json").write_text("[" * 100_000 + "]" * 100_000)


def _runs_nan(folder):
    p = folder / "runs.json"
    obj = _j(folder, "runs")
    obj["summary"]["wall_time_s"] = "NaN"
    p.write_text(json.dumps(obj).replace('"NaN"', "NaN"))


AB = "data/action_binding.json"
CASES = [
    # the cases
    ("deleted per-seed key rows[0].h1_h0_ratio", edit("action_binding", _del(["rows", 0, "h1_h0_ratio"])),
     f"{AB} lacks the required key `rows[0].h1_h0_ratio`"),
    ("the same value as a numeric string", edit("action_binding", _set(["rows", 0, "h1_h0_ratio"], "0.559")),
     f"{AB} has the string '0.559' at `rows[0].h1_h0_ratio` where a number is expected"),
    ("NaN in that value", edit("action_binding", _set(["rows", 0, "h1_h0_ratio"], math.nan)),
     f"{AB} has the non-finite number NaN at `rows[0].h1_h0_ratio`"),
    ("Infinity in battery[0].hs_distance.correct",
     edit("action_binding", _set(["battery", 0, "hs_distance", "correct"], math.inf)),
     f"{AB} has the non-finite number Infinity at `battery[0].hs_distance.correct`"),
    ("wrong-typed subtree indicator[0].conditions = \"oops\"",
     edit("action_binding", _set(["indicator", 0, "conditions"], "oops")),
     f"{AB} has the string 'oops' at `indicator[0].conditions` where an object is expected"),
    ("task = \"oops\" (only a notebook read it)", edit("action_binding", _set(["task"], "oops")),
     f"{AB} has the string 'oops' at `task` where an object is expected"),
    ("smoke-profile collapse.json copied into data/", _smoke_collapse,
     "data/collapse.json is a smoke-profile file in a paper-profile data folder (set PROFILE=smoke"),
    ("directory in place of a data file", _directory, "data/blind_rollout.json is a directory, not a file"),
    # our own
    ("a row duplicated", edit("collapse", _duplicate_row),
     "data/collapse.json has `rows[50]` duplicating `rows[0]` (uwm 42)"),
    ("a seed missing for one model only", edit("collapse", _drop_seed_of_one_model),
     "data/collapse.json has no `rows` row for lstm with seed 123 (every model needs the seeds [42, 123, 456, 789, 2024, 1, 2, 3, 4, 5])"),
    ("a row's seed not among `seeds`", edit("context_probe", _set(["rows", 0, "seed"], 7)),
     "data/context_probe.json has seed 7 at `rows[0].seed`, which is not in `seeds`"),
    ("a single-seed variant on another seed", edit("action_binding", _variant_on_second_seed),
     f"{AB} has no `rows` row for uwm cf_lr3e-4 with seed 42"),
    ("wrong `experiment` field", edit("collapse", _set(["experiment"], "context_probe")),
     "data/collapse.json has experiment 'context_probe' instead of 'collapse'"),
    ("a huge file (101 MB)", _huge, "data/theorem.json is 101 MB, more than the 100 MB a data file may hold"),
    ("a symlink loop", _symlink_loop, "data/collapse.json is a symlink loop"),
    ("a symlink to nothing", _dangling, "data/collapse.json is a symlink to a missing file"),
    ("a number overflowing to infinity (1e999)", _text("blind_rollout", '"seed": 42', '"seed": 42, "x": 1e999'),
     "data/blind_rollout.json has the non-finite number 1e999 at `provenance.config.train.x`"),
    ("a key repeated in one object", _text("collapse", '"seed": 42', '"seed": 42, "seed": 43'),
     "data/collapse.json repeats the key `seed` in one object"),
    ("a boolean where a number belongs", edit("collapse", _set(["sweep", 2, "probe_r2"], True)),
     "data/collapse.json has a boolean at `sweep[2].probe_r2` where a number is expected"),
    ("null in a metric", edit("ablations", _set(["supervised", 4, "correct"], None)),
     "data/ablations.json has null at `supervised[4].correct` where a number is expected"),
    ("an empty `seeds` list", edit("invariants", _set(["seeds"], [])), "data/invariants.json has an empty `seeds`"),
    ("a nested value deleted on one seed", edit("blind_rollout", _del(["rows", 4, "retrieval", "5"])),
     "data/blind_rollout.json lacks `rows[4].retrieval.5`, which the other seeds of uwm carry"),
    ("a parameter count as a string", edit("context_probe", _set(["rows", 2, "parameters"], "2048")),
     "data/context_probe.json has the string '2048' at `rows[2].parameters`, which is neither"),
    ("a horizon listed that no row has", edit("blind_rollout", lambda o: o["horizons"].append(99)),
     "data/blind_rollout.json has no horizon 99 in `rows[0].teacher_r2`, though `horizons` lists it"),
    ("nested 100 000 deep", _nested, "data/invariants.json is nested too deeply to be a data file"),
    ("NaN in the cost file runs.json", _runs_nan, "data/runs.json has the non-finite number NaN at `summary.wall_time_s`"),
    ("the reference numbers with a string mean", edit("paper_reported", _set(["rows", 3, "mean"], "0.9")),
     "data/paper_reported.json has the string '0.9' at `rows[3].mean` where a number or null is expected"),
]


def _counts_sum_1145(obj):
    obj["indicator"][0]["conditions"]["correct"]["predicted_counts"] = [645, 500]


def _add(path, delta):
    def fn(obj):
        *head, last = path
        node = obj
        for p in head:
            node = node[p]
        node[last] += delta
    return fn


def _reversed_range(path):
    def fn(obj):
        node = obj
        for p in path:
            node = node[p]
        node.reverse()
    return fn


def _trial_value(obj):
    obj["trials"][3]["value"] = 0.9


def _universe_accuracy(obj):
    obj["universes"][0]["data"]["action_binding"]["indicator"][0]["conditions"]["correct"]["accuracy"] = 1.7


ACC = "indicator[0].conditions.correct.accuracy"
VALUE_CASES = [
    # issue 24: well-typed values that cannot be true, each passed check-data before
    ("accuracy 1.7", edit("action_binding", _set(["indicator", 0, "conditions", "correct", "accuracy"], 1.7)),
     f"{AB} has 1.7 at `{ACC}`, outside [0, 1], the range of an accuracy"),
    ("predicted class counts summing to 1145 of 500 examples", edit("action_binding", _counts_sum_1145),
     f"{AB} has predicted class counts summing to 1145 at `indicator[0].conditions.correct.predicted_counts`, "
     "not the 500 examples of `indicator[0].n_eval`"),
    ("a negative HS distance", edit("action_binding", _set(["battery", 0, "hs_distance", "correct"], -0.3)),
     f"{AB} has -0.3 at `battery[0].hs_distance.correct`, outside [0, √2], the range of the HS distance"),
    ("an HS distance of 1e308", edit("action_binding", _set(["battery", 0, "hs_distance", "correct"], 1e308)),
     f"{AB} has 1e+308 at `battery[0].hs_distance.correct`, outside [0, √2], the range of the HS distance"),
    ("purity 3.0", edit("invariants", _set(["rows", 0, "per_step", "purity", 0], 3.0)),
     "data/invariants.json has 3.0 at `rows[0].per_step.purity[0]`, outside [1/16, 1], the range of the purity "
     "of a 16-dimensional density matrix"),
    ("a negative effective rank", edit("collapse", _set(["rows", 0, "effective_rank"], -2.0)),
     "data/collapse.json has -2.0 at `rows[0].effective_rank`, outside {0} ∪ [1, 63], the range of an effective "
     "rank of a 63-dimensional latent (`rows[0].latent_dim`)"),
    ("held-out R² 1.5", edit("context_probe", _set(["rows", 0, "probe_r2"], 1.5)),
     "data/context_probe.json has 1.5 at `rows[0].probe_r2`, outside (-∞, 1], the range of an R²"),
    # our own: what a types-only schema misses
    ("class counts summing to 519 of 500", edit("action_binding", _set(["indicator", 0, "class_counts"], [300, 219])),
     f"{AB} has class counts summing to 519 at `indicator[0].class_counts`, not the 500 examples"),
    ("a share of 1.2", edit("action_binding", _set(["task", "oracle_flip_share", "wrong"], 1.2)),
     f"{AB} has 1.2 at `task.oracle_flip_share.wrong`, outside [0, 1], the range of a share"),
    ("a negative norm ratio", edit("action_binding", _set(["rows", 0, "h1_h0_ratio"], -0.5)),
     f"{AB} has -0.5 at `rows[0].h1_h0_ratio`, outside [0, 3.4e38], the range of a norm"),
    ("a commutator ratio above √2", edit("action_binding", _set(["battery", 0, "commutator_ratio"], 1.5)),
     f"{AB} has 1.5 at `battery[0].commutator_ratio`, outside [0, √2], the range of a normalised commutator"),
    ("purity below 1/16", edit("invariants", _set(["rows", 1, "per_step", "purity", 5], 0.05)),
     "data/invariants.json has 0.05 at `rows[1].per_step.purity[5]`, outside [1/16, 1]"),
    ("reduced purity below 1/8", edit("invariants", _set(["rows", 0, "per_step", "reduced_purity", 2], 0.1)),
     "data/invariants.json has 0.1 at `rows[0].per_step.reduced_purity[2]`, outside [1/8, 1], the range of the "
     "purity of the 8-dimensional reduced state"),
    ("entropy above log 16", edit("invariants", _set(["rows", 0, "per_step", "entropy", 2], 2.9)),
     "data/invariants.json has 2.9 at `rows[0].per_step.entropy[2]`, outside [0, log 16]"),
    ("a rank above 16 for d = 16", edit("theorem", _set(["rows", 400, "rank_rho"], 17)),
     "data/theorem.json has 17 at `rows[400].rank_rho`, outside [1, 16], the range of the rank of a 16 × 16 matrix"),
    ("an effective rank above the latent's 63 dimensions", edit("collapse", _set(["rows", 0, "effective_rank"], 70.0)),
     "data/collapse.json has 70.0 at `rows[0].effective_rank`, outside {0} ∪ [1, 63]"),
    ("a p-value of 1.2", edit("context_probe", _set(["welch", "uwm_vs_lstm", "p"], 1.2)),
     "data/context_probe.json has 1.2 at `welch.uwm_vs_lstm.p`, outside [0, 1], the range of a p-value"),
    ("an interval whose low end is above its high end",
     edit("theorem", _reversed_range(["summary", 0, "closed_form_range"])),
     "data/theorem.json has the interval [0.3343219935753637, 5.009483727535057e-09] at "
     "`summary[0].closed_form_range`, whose low end is above its high end"),
    ("the paper's range reversed", edit("paper_reported", _set(["rows", 89, "range"], [5, 3])),
     "data/paper_reported.json has the interval [5, 3] at `rows[89].range`, whose low end is above its high end"),
    ("a teacher R² of 1.3", edit("blind_rollout", _set(["rows", 0, "teacher_r2", "1"], 1.3)),
     "data/blind_rollout.json has 1.3 at `rows[0].teacher_r2.1`, outside (-∞, 1], the range of an R²"),
    ("a retrieval accuracy of -0.1", edit("blind_rollout", _set(["rows", 0, "retrieval", "1"], -0.1)),
     "data/blind_rollout.json has -0.1 at `rows[0].retrieval.1`, outside [0, 1], the range of a share"),
    ("ΔR² that is not teacher R² − blind R²", edit("blind_rollout", _add(["rows", 0, "delta_r2", "3"], 0.1)),
     "data/blind_rollout.json has ΔR² "),
    ("an accuracy that is no whole number of 500 examples",
     edit("action_binding", _set(["indicator", 0, "conditions", "correct", "accuracy"], 0.6911)),
     f"{AB} has the accuracy 0.6911 at `{ACC}`, which is no whole number of the 500 examples"),
    ("an accuracy its one-class predictions cannot give",
     edit("action_binding", _set(["indicator", 21, "conditions", "correct", "accuracy"], 0.6)),
     f"{AB} has the accuracy 0.6 at `indicator[21].conditions.correct.accuracy` (300 of 500 correct), which its "
     "predicted and true class counts allow only from 0.488 to 0.488"),
    ("a majority share that is not the largest class's",
     edit("ablations", _set(["rows", 0, "majority_accuracy"], 0.6)),
     "data/ablations.json has the majority-class share 0.6 at `rows[0].majority_accuracy`, not max(class_counts)/n"),
    ("a negative class count", edit("ablations", _set(["rows", 0, "class_counts", 0], -3)),
     "data/ablations.json has -3 at `rows[0].class_counts[0]`, outside [0, ∞), the range of a count"),
    ("a supervised accuracy of 1.01", edit("ablations", _set(["supervised", 0, "correct"], 1.01)),
     "data/ablations.json has 1.01 at `supervised[0].correct`, outside [0, 1], the range of an accuracy"),
    ("a rank correlation of 1.5 (belief)", edit("belief", _set(["rows", 0, "entropy_spearman_reduced", "0"], 1.5)),
     "data/belief.json has 1.5 at `rows[0].entropy_spearman_reduced.0`, outside [-1, 1], the range of a rank correlation"),
    ("a coverage of 1.1 (belief)", edit("belief", _set(["rows", 0, "coverage", "0", "all"], 1.1)),
     "data/belief.json has 1.1 at `rows[0].coverage.0.all`, outside [0, 1], the range of a share"),
    ("a trial objective that is not its seeds' mean", edit("lstm_tuning", _trial_value),
     "data/lstm_tuning.json has the objective 0.9 at `trials[3].value`, not the mean over its seeds"),
    ("a chosen score that is not its reading's", edit("protocol_validation", _set(["chosen", "score"], 0.5)),
     "data/protocol_validation.json has the score 0.5 at `chosen.score`, not that of `scores.none`"),
    ("abs_err that is not |numerical − closed form|", edit("theorem", _set(["rows", 0, "abs_err"], 0.1)),
     "data/theorem.json has abs_err 0.1 at `rows[0].abs_err`, not |numerical_min − closed_form|"),
    ("an impossible value inside one universe", edit("multiverse", _universe_accuracy),
     "data/multiverse.json in `universes[0].data.action_binding` (obs_phase=2): has 1.7 at "
     f"`{ACC}`, outside [0, 1]"),
    ("a negative parameter count", edit("predictors", _set(["rows", 0, "parameters"], -5)),
     "data/predictors.json has -5 at `rows[0].parameters`, outside [1, ∞)"),
    ("runs that do not add up (cost file)",  # whatever the committed counts are
     edit("runs", lambda o: o["summary"].update(trained=2, cached=5, runs=9)),
     "data/runs.json has 2 trained and 5 cached runs in `summary`, not the 9 of `summary.runs`"),
    ("a timing ratio that is not the medians' (cost file)", edit("bench", _set(["median", "ratio_uwm_over_lstm"], 3.0)),
     "data/bench.json has the ratio 3.0 at `median.ratio_uwm_over_lstm`, not uwm_ms_per_step / lstm_ms_per_step"),
]


@pytest.fixture
def data(tmp_path, monkeypatch):
    """A copy of the committed data/, standing in for it (messages say data/NAME.json)."""
    monkeypatch.setattr(paths, "ROOT", tmp_path)
    monkeypatch.setattr(paths, "DATA", tmp_path / "data")
    monkeypatch.delenv("PROFILE", raising=False)
    monkeypatch.delenv("UWM_PROFILE", raising=False)
    shutil.copytree(_REPO / "data", tmp_path / "data")
    return tmp_path / "data"


_REPO = paths.ROOT


def check(folder, capsys) -> tuple[int, list[str]]:
    code = cli.main(["check-data", "--data", str(folder)])
    return code, capsys.readouterr().err.strip().splitlines()


def test_committed_data_passes(data, capsys):
    assert check(data, capsys) == (0, [])


@pytest.mark.parametrize("what, breaks, message", CASES, ids=[c[0] for c in CASES])
def test_bad_file_is_one_sentence_exit_2(data, capsys, what, breaks, message):
    breaks(data)
    code, lines = check(data, capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(message), lines[0]
    assert lines[0].endswith(".") and "Traceback" not in lines[0]


@pytest.mark.parametrize("what, breaks, message", VALUE_CASES, ids=[c[0] for c in VALUE_CASES])
def test_impossible_value_is_one_sentence_exit_2(data, capsys, what, breaks, message):
    """Issue 24: a value outside the range its definition allows, or fields that contradict each
    other, are refused like a structural error: the file, the JSON path, the value and the range."""
    breaks(data)
    code, lines = check(data, capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(message), lines[0]
    assert lines[0].endswith(".") and "Traceback" not in lines[0]


def test_audit_refuses_an_impossible_value_instead_of_no_data(data, capsys):
    """Issue 24: the audit on an accuracy of 1.7 exited 0 with indicator-uwm-cf at "no data"."""
    edit("action_binding", _set(["indicator", 0, "conditions", "correct", "accuracy"], 1.7))(data)
    code = cli.main(["audit", "--data", str(data)])
    out = capsys.readouterr()
    assert code == 2 and out.out == "" and "no data" not in out.err
    assert out.err.strip().splitlines() == [
        f"{AB} has 1.7 at `{ACC}`, outside [0, 1], the range of an accuracy (a share of the examples); "
        "regenerate it with `make data-action_binding`."]


def test_smoke_file_is_accepted_with_profile_smoke(data, capsys, monkeypatch):
    _smoke_collapse(data)
    monkeypatch.setenv("PROFILE", "smoke")
    code, lines = check(data, capsys)
    assert "collapse.json" not in " ".join(lines)  # the smoke file is fine; the paper ones are not
    assert all("is a paper-profile file in a smoke-profile data folder" in ln for ln in lines) and code == 2


def test_more_seeds_and_new_fields_are_accepted(data, capsys):
    """Data files will grow to 10 seeds and new per-row fields: the schemas must not mind."""
    for name in ("collapse", "context_probe", "blind_rollout", "invariants", "action_binding", "ablations"):
        obj = _j(data, name)
        extra = [1000 + i for i in range(7)]
        for key, rows in list(obj.items()):
            if isinstance(rows, list) and rows and isinstance(rows[0], dict) and "seed" in rows[0]:
                first = obj["seeds"][0]
                full = {tuple(sorted((k, str(v)) for k, v in r.items() if k in ("model", "protocol", "hidden", "lr",
                                                                                   "regulariser", "dtype")))
                        for r in rows if r["seed"] != first}
                new = []
                for r in rows:
                    ident = tuple(sorted((k, str(v)) for k, v in r.items() if k in ("model", "protocol", "hidden",
                                                                                      "lr", "regulariser", "dtype")))
                    if r["seed"] == first and ident in full:  # multi-seed groups get the new seeds
                        new += [{**r, "seed": s, "brand_new_metric": 0.5} for s in extra]
                    r["brand_new_metric"] = 0.5
                rows += new
        obj["seeds"] = obj["seeds"] + extra
        obj["provenance"]["seeds"] = obj["seeds"]
        obj["new_top_level_block"] = {"anything": [1, 2, 3]}
        _put(data, name, obj)
    assert check(data, capsys) == (0, [])


def test_make_figures_stops_before_any_notebook(tmp_path):
    """`make figures` on a broken data folder: check-data's sentence, exit 2, figures untouched."""
    bad = tmp_path / "data"
    shutil.copytree(_REPO / "data", bad)
    edit("action_binding", _set(["battery", 0, "hs_distance", "correct"], math.inf))(bad)
    figs = tmp_path / "figures"
    shutil.copytree(_REPO / "figures", figs)
    before = {p.name: p.read_bytes() for p in figs.iterdir()}
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    r = subprocess.run(["make", "--no-print-directory", "figures", f"DATA={bad}", f"FIGURES={figs}",
                        f"BUILD={tmp_path / 'build'}"], cwd=_REPO, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 2
    assert "action_binding.json has the non-finite number Infinity at `battery[0].hs_distance.correct`" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "build").exists()
    assert {p.name: p.read_bytes() for p in figs.iterdir()} == before


if __name__ == "__main__":  # the table of the closing note: case | exit status | message
    import contextlib
    import io
    import tempfile

    print("| case | exit | message |\n|---|---|---|")
    for what, breaks, _ in CASES + VALUE_CASES:
        with tempfile.TemporaryDirectory() as t:
            root = paths.ROOT
            paths.ROOT, paths.DATA = __import__("pathlib").Path(t), __import__("pathlib").Path(t) / "data"
            shutil.copytree(root / "data", paths.DATA)
            breaks(paths.DATA)
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                code = cli.main(["check-data", "--data", str(paths.DATA)])
            paths.ROOT = root
            print(f"| {what} | {code} | {err.getvalue().strip().replace('|', '/')} |")
    sys.exit(0)
