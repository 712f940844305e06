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
    assert datafile.REGEN == {n: f"make data-{n}" for n in (
        "theorem", "invariants", "collapse", "context_probe",
        "blind_rollout", "action_binding", "ablations", "lstm_tuning", "protocol_validation", "multiverse")}
    # the multiverse's rows sit per universe, each checked as its experiment's own file
    assert set(datafile.REGEN) <= set(schemas.SCHEMAS) and set(datafile.REGEN) - {"multiverse"} <= set(schemas.GROUPS)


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
