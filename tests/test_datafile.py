import io
import json
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fakedata import minimal
from uwm import datafile, paths, schemas
from uwm.datafile import DataFileError, check_all, check_main, load


def good(name="collapse", **extra):
    """A valid file (uwm.schemas); collapse rows also carry an `r2` and config a `steps`."""
    obj = minimal(name)
    if name == "collapse":
        obj["config"] = {"steps": 3}
        for r, v in zip(obj["rows"], (0.5, 0.6)):
            r["r2"] = v
    obj.update(extra)
    return obj


def write(folder, name, obj_or_text):
    text = obj_or_text if isinstance(obj_or_text, str) else json.dumps(obj_or_text)
    (folder / f"{name}.json").write_text(text)


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A fake repo root, so messages show "data/NAME.json"."""
    monkeypatch.setattr(paths, "ROOT", tmp_path)
    d = tmp_path / "data"
    d.mkdir()
    return d


def one_sentence(msg):
    assert "\n" not in msg and msg.endswith(".") and msg.count(". ") == 0, msg


def test_load_good(tmp_data):
    write(tmp_data, "collapse", good())
    assert load("collapse", tmp_data)["rows"][1]["r2"] == 0.6
    assert load("collapse", str(tmp_data), required=("config.steps", "rows[].r2"))["config"] == {"steps": 3}


def test_missing_message_is_exact(repo):
    with pytest.raises(DataFileError) as e:
        load("collapse", repo)
    assert str(e.value) == "data/collapse.json is missing; regenerate it with `make data-collapse`."
    assert e.value.name == "collapse" and e.value.path == repo / "collapse.json"
    assert not (repo / "collapse.json").exists()


def test_relative_data_dir_resolves_from_cwd(repo, monkeypatch):
    monkeypatch.chdir(repo.parent / "data")
    with pytest.raises(DataFileError, match=r"^data/theorem\.json is missing"):
        load("theorem", "../data")


def test_outside_repo_shows_path_as_given(tmp_data, monkeypatch):
    monkeypatch.setattr(paths, "ROOT", tmp_data / "elsewhere")
    with pytest.raises(DataFileError) as e:
        load("collapse", tmp_data)
    assert str(e.value).startswith(str(tmp_data / "collapse.json"))


def test_truncated_json_names_file_and_target(repo):
    text = json.dumps(good(), indent=1)
    write(repo, "collapse", text[: len(text) // 2])
    with pytest.raises(DataFileError) as e:
        load("collapse", repo)
    msg = str(e.value)
    assert msg.startswith("data/collapse.json is not valid JSON")
    assert "`make data-collapse`" in msg
    one_sentence(msg)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_any_truncation_is_a_datafileerror(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("trunc")
    text = json.dumps(good(), indent=1)
    cut = data.draw(st.integers(min_value=0, max_value=len(text) - 1))
    write(d, "collapse", text[:cut])
    with pytest.raises(DataFileError, match="make data-collapse"):
        load("collapse", d)


@pytest.mark.parametrize("content, fragment", [
    ("", "is empty"),
    ("\xff\xfe garbage", "not valid JSON"),
    ("[1, 2]", "holds a JSON list, not an object"),
    (good("theorem"), "has experiment 'theorem' instead of 'collapse'"),
    ({k: v for k, v in good().items() if k != "experiment"}, "has no `experiment` field"),
    ({k: v for k, v in good().items() if k != "provenance"}, "has no `provenance` block"),
    (good(provenance="x"), "has no `provenance` block"),
    ({k: v for k, v in good().items() if k != "rows"}, "has no `rows`"),
    (good(rows=[]), "has an empty `rows` list"),
    (good(rows={"a": 1}), "has `rows` of type dict, not a list"),
])
def test_malformed_files(repo, content, fragment):
    write(repo, "collapse", content)
    with pytest.raises(DataFileError) as e:
        load("collapse", repo)
    msg = str(e.value)
    assert msg.startswith("data/collapse.json ") and fragment in msg
    assert msg.endswith("regenerate it with `make data-collapse`.")
    one_sentence(msg)


def test_binary_file(repo):
    (repo / "collapse.json").write_bytes(b"\x80\x81\x82")
    with pytest.raises(DataFileError, match="not UTF-8"):
        load("collapse", repo)


@pytest.mark.parametrize("key", ["effective_rank", "config.lr", "rows[].p_value"])
def test_required_key_missing_is_named(repo, key):
    write(repo, "collapse", good())
    with pytest.raises(DataFileError, match=re.escape(f"lacks the required key `{key}`")):
        load("collapse", repo, required=(key,))


def test_required_rows_key_checks_every_row(repo):
    obj = good()
    obj["rows"][1].pop("r2")
    write(repo, "collapse", obj)
    with pytest.raises(DataFileError, match="`rows\\[\\].r2`"):
        load("collapse", repo, required=("rows[].r2",))


def test_registered_schema_is_enforced(repo):
    obj = good()
    for r in obj["rows"]:
        r.pop("effective_rank")
    write(repo, "collapse", obj)
    with pytest.raises(DataFileError, match=re.escape("lacks the required key `rows[0].effective_rank`")):
        load("collapse", repo)


def test_reference_file_rules(repo):
    with pytest.raises(DataFileError) as e:
        load("paper_reported", repo)
    assert str(e.value) == ("data/paper_reported.json is missing; "
                            "restore it from the repository (it is committed, not generated).")
    write(repo, "paper_reported", {"claims": []})  # no rows/provenance needed
    assert load("paper_reported", repo) == {"claims": []}


def test_regen_covers_every_experiment():
    """Every registered experiment's file names its make target (ours too: predictors, belief and
    regime said "restore it from the repository")."""
    from uwm import experiments
    assert datafile.REGEN == {n: f"make data-{n}" for n in experiments.REGISTRY}
    assert set(datafile.REGEN) <= set(schemas.SCHEMAS)
    # the paper's experiments' rows are grouped by seed; the multiverse's sit per universe, each
    # checked as its experiment's own file
    assert set(datafile.EXPERIMENTS) - {"multiverse"} <= set(schemas.GROUPS)


def test_render_traceback_is_the_sentence(repo):
    with pytest.raises(DataFileError) as e:
        load("ablations", repo)
    assert e.value._render_traceback_() == [str(e.value)]


def test_check_all_and_main(repo):
    for name in datafile.EXPERIMENTS:
        write(repo, name, good(name))
    write(repo, "paper_reported", {"x": 1})
    assert check_all(repo) == []
    assert check_main(repo, stream=io.StringIO()) == 0

    (repo / "collapse.json").write_text('{"experiment": "coll')
    (repo / "theorem.json").unlink()
    problems = check_all(repo)
    assert len(problems) == 2
    assert problems[0] == "data/theorem.json is missing; regenerate it with `make data-theorem`."
    assert problems[1].startswith("data/collapse.json is not valid JSON")
    assert check_all(repo, names=["ablations"]) == []
    out = io.StringIO()
    assert check_main(repo, stream=out) == 2
    assert out.getvalue().splitlines() == problems


def test_no_schema_uses_a_format_check():
    """uwm.schemas keeps jsonschema's "iri" format checker out (it costs a second per process);
    that is safe only while no schema asks for a "format"."""
    import json

    from uwm import schemas

    assert '"format"' not in json.dumps(schemas.SCHEMAS)


# ------------------------------------------------------------------ ranges and internal consistency (issue 24)

def _with(name, fn):
    obj = minimal(name)
    fn(obj)
    return obj


def _set_in(path, value):
    def fn(obj):
        node = obj
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = value
    return fn


@pytest.mark.parametrize("name, fn, fragment", [
    ("collapse", _set_in(["rows", 0, "probe_r2"], 1.2), "has 1.2 at `rows[0].probe_r2`, outside (-∞, 1], the range of an R²"),
    ("collapse", _set_in(["sweep", 1, "effective_rank"], 0.5),
     "has 0.5 at `sweep[1].effective_rank`, outside {0} ∪ [1, ∞), the range of an effective rank"),
    ("action_binding", _set_in(["indicator", 1, "conditions", "correct", "accuracy"], -0.1),
     "has -0.1 at `indicator[1].conditions.correct.accuracy`, outside [0, 1], the range of an accuracy"),
    ("ablations", _set_in(["supervised", 0, "wrong"], 2), "has 2 at `supervised[0].wrong`, outside [0, 1]"),
    ("blind_rollout", _set_in(["rows", 0, "delta_r2", "1"], 0.3),
     "has ΔR² 0.3 at `rows[0].delta_r2.1`, not teacher_r2 − blind_r2 = 0.09999999999999998"),
    ("invariants", _set_in(["steps", 1], -1), "has -1 at `steps[1]`, outside [0, ∞), the range of a count"),
    ("lstm_tuning", _set_in(["chosen", "objective"], 1.5), "has 1.5 at `chosen.objective`, outside (-∞, 1]"),
    ("protocol_validation", _set_in(["scores", "none"], 0.9),
     "has the score 0.9 at `scores.none`, not the mean over its rows of the probe R²"),
    ("theorem", _set_in(["rows", 0, "abs_err"], -1.0), "has -1.0 at `rows[0].abs_err`, outside [0, 2]"),
    ("context_probe", _set_in(["welch"], {"uwm_vs_lstm": {"t": 1.0, "p": -0.5}}),
     "has -0.5 at `welch.uwm_vs_lstm.p`, outside [0, 1], the range of a p-value"),
    ("context_probe", _set_in(["welch"], {"uwm_vs_lstm": {"t": 1.0, "p": None}}),
     "has only one of t and p at `welch.uwm_vs_lstm`"),
    ("predictors", _set_in(["indicator", 0, "conditions", "correct", "accuracy"], 1.1),
     "has 1.1 at `indicator[0].conditions.correct.accuracy`, outside [0, 1]"),
    ("predictors", _set_in(["rows", 1, "blind_r2", "1"], 0.2), "has ΔR² 0.1 at `rows[1].delta_r2.1`"),
    ("belief", _set_in(["posterior", "0", "coverage_90", "all"], 1.5), "has 1.5 at `posterior.0.coverage_90.all`"),
    ("belief", _set_in(["posterior", "0", "mean_std_v"], -0.1), "has -0.1 at `posterior.0.mean_std_v`, outside [0, ∞)"),
])
def test_impossible_values_are_refused_with_path_value_and_range(repo, name, fn, fragment):
    write(repo, name, _with(name, fn))
    with pytest.raises(DataFileError) as e:
        load(name, repo)
    msg = str(e.value)
    assert msg.startswith(f"data/{name}.json {fragment}"), msg
    assert not e.value.absent
    one_sentence(msg)


def _invariants(per_step, d=(8, 2)):
    obj = minimal("invariants")
    obj["config"] = {"train": {"uwm": {"d_sys": d[0], "d_env": d[1]}}, "n_steps": 1}
    obj["steps"] = list(range(len(next(iter(per_step.values())))))
    for r in obj["rows"]:
        r["per_step"] = {k: list(v) for k, v in per_step.items()}
    return obj


def test_float32_slack_is_the_documented_one(repo):
    """Bounds on float32 density quantities allow ROUNDING_CHAIN · d · eps32 (relative) and no
    more; exact quantities (accuracies, R²) allow nothing."""
    slack = schemas.ROUNDING_CHAIN * schemas.D_MODEL * 2.0 ** -23
    assert schemas.F32 == slack and 1e-4 < slack < 2e-4
    write(repo, "invariants", _invariants({"purity": [1 / 16 - slack / 2, 1 + slack / 2]}))
    load("invariants", repo)
    write(repo, "invariants", _invariants({"purity": [1 / 16 - 2 * slack, 1.0]}))
    with pytest.raises(DataFileError, match=re.escape("outside [1/16, 1], the range of the purity")):
        load("invariants", repo)
    write(repo, "collapse", _with("collapse", _set_in(["rows", 0, "probe_r2"], 1.0)))
    load("collapse", repo)
    write(repo, "collapse", _with("collapse", _set_in(["rows", 0, "probe_r2"], 1.0 + 2.0 ** -52)))
    with pytest.raises(DataFileError, match="the range of an R²"):
        load("collapse", repo)


def test_the_recorded_dimension_sets_the_range(repo):
    """Purity of the joint state in [1/16, 1], of the reduced state in [1/8, 1]; entropy in [0, log d]."""
    import math

    write(repo, "invariants", _invariants({"purity": [0.07], "reduced_purity": [0.13],
                                           "entropy": [math.log(16)], "reduced_entropy": [math.log(8)]}))
    load("invariants", repo)
    for per, fragment in (({"reduced_purity": [0.07]}, "outside [1/8, 1]"),
                          ({"reduced_entropy": [2.5]}, "outside [0, log 8]"),
                          ({"entropy": [2.9]}, "outside [0, log 16]")):
        write(repo, "invariants", _invariants(per))
        with pytest.raises(DataFileError, match=re.escape(fragment)):
            load("invariants", repo)
    write(repo, "invariants", _invariants({"purity": [0.07]}, d=(4, 2)))  # d = 8: 0.07 < 1/8
    with pytest.raises(DataFileError, match=re.escape("outside [1/8, 1], the range of the purity of a 8-dimensional")):
        load("invariants", repo)


def test_only_a_file_that_does_not_exist_is_absent(repo):
    """The audit's `no data` is for absent files only: anything present but refused is an error."""
    import os

    with pytest.raises(DataFileError) as e:
        load("collapse", repo)
    assert e.value.absent
    os.symlink("nowhere.json", repo / "collapse.json")
    with pytest.raises(DataFileError) as e:
        load("collapse", repo)
    assert not e.value.absent and "symlink to a missing file" in str(e.value)
    (repo / "collapse.json").unlink()
    write(repo, "collapse", "")
    with pytest.raises(DataFileError) as e:
        load("collapse", repo)
    assert not e.value.absent


def test_every_data_file_has_ranges_and_a_bounds_check():
    """Every file the package reads gets definitional bounds, not types only."""
    names = {p.stem for p in paths.DATA.glob("*.json")}
    names -= {n for n in names if n not in schemas.SCHEMAS}  # a file another change adds has its own
    assert {"theorem", "invariants", "collapse", "context_probe", "blind_rollout", "action_binding", "ablations",
            "lstm_tuning", "protocol_validation", "multiverse", "predictors", "belief", "bench", "runs",
            "paper_reported"} <= names
    for name in names:
        assert name in schemas.BOUNDS, name
        if name != "multiverse":  # its universes are checked as their experiments' own files
            assert '"x-range"' in json.dumps(schemas.SCHEMAS[name]), name


@pytest.mark.parametrize("name", [*datafile.EXPERIMENTS, "predictors", "belief"])
def test_minimal_files_pass_the_bounds(repo, name):
    write(repo, name, minimal(name))
    assert load(name, repo)["experiment"] == name
    assert schemas.bounds_problem(name, minimal(name)) is None


def test_the_testbeds_file_holds_its_relations():
    """ΔR² is teacher − blind, the chosen label is a candidate, and the "no action" condition
    exists exactly where the testbed has a "do nothing" action."""
    import copy

    clean = json.loads((paths.DATA / "testbeds.json").read_text(encoding="utf-8"))
    assert schemas.bounds_problem("testbeds", clean) is None
    ring = next(i for i, r in enumerate(clean["rows"]) if r["testbed"] == "ring")
    bad = copy.deepcopy(clean)
    bad["rows"][ring]["delta_r2"]["1"] += 1.0
    assert "not teacher − blind" in schemas.bounds_problem("testbeds", bad)
    bad = copy.deepcopy(clean)
    bad["rows"][ring]["indicator"]["conditions"]["none"] = None
    assert 'with a "do nothing" action' in schemas.bounds_problem("testbeds", bad)
    bad = copy.deepcopy(clean)
    bad["testbeds"]["ring"]["label"] = "moon"
    assert "not one of its candidates" in schemas.bounds_problem("testbeds", bad)


def test_verdicts_kept_across_processes_are_read_back_and_keyed_by_the_text(tmp_path, monkeypatch):
    import shutil

    shutil.copy(paths.DATA / "paper_reported.json", tmp_path / "paper_reported.json")
    store = tmp_path / "verdicts"
    monkeypatch.setenv(datafile.VERDICTS_ENV, str(store))
    monkeypatch.setattr(datafile, "_VERDICTS", {})
    load("paper_reported", tmp_path)
    (kept,) = store.glob("*.json")
    kept.write_text(json.dumps({"verdict": "is judged from the store"}), encoding="utf-8")
    monkeypatch.setattr(datafile, "_VERDICTS", {})  # another process: only the store remembers
    with pytest.raises(DataFileError, match="is judged from the store"):
        load("paper_reported", tmp_path)
    (tmp_path / "paper_reported.json").write_text((paths.DATA / "paper_reported.json").read_text() + " ")
    load("paper_reported", tmp_path)  # another text: judged afresh
    assert len(list(store.glob("*.json"))) == 2
