"""The authors' result files (`data/authors/`, `uwm.authors`): shipped byte for byte with their
licence, and every number `data/paper_reported.json` takes from them recomputed from them; the
paper's typed numbers they stand behind checked at their printed precision; the two conventions
read off them (the paper's ± is a sample std; their commutator carries a factor 2)."""
from __future__ import annotations

import hashlib
import json
import math
import shutil
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import yaml

from uwm import __version__, authors, cli, paths

ROWS = {r["id"]: r for r in json.loads((paths.DATA / "paper_reported.json").read_text(encoding="utf-8"))["rows"]}


# ------------------------------------------------------------------ the files, the licence, the citation

def test_the_files_are_the_authors_byte_for_byte():
    assert authors.verify() == []
    assert sorted(p.name for p in authors.DIR.iterdir()) == sorted([*authors.SHA256, *authors.OURS])
    for name, digest in authors.SHA256.items():
        assert hashlib.sha256(authors.path(name).read_bytes()).hexdigest() == digest, name


def test_a_changed_file_is_caught(tmp_path, monkeypatch):
    folder = tmp_path / "authors"
    shutil.copytree(authors.DIR, folder)
    (folder / "indicator.json").write_bytes((folder / "indicator.json").read_bytes() + b" ")
    (folder / "extra.json").write_text("{}", encoding="utf-8")
    monkeypatch.setattr(authors, "DIR", folder)
    problems = authors.verify()
    assert "data/authors/indicator.json differs from the authors' file (sha256)" in problems
    assert "data/authors/extra.json is not one of the authors' files" in problems


def test_the_package_licence_is_the_standard_apache_text():
    text = (paths.ROOT / "LICENSE").read_text(encoding="utf-8")
    assert (paths.ROOT / "LICENSE").read_bytes() == authors.path("LICENSE").read_bytes()
    assert text.lstrip().startswith("Apache License\n                           Version 2.0, January 2004")
    assert "END OF TERMS AND CONDITIONS" in text and "Copyright [yyyy] [name of copyright owner]" in text
    proj = tomllib.loads((paths.ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert proj["license"] == "Apache-2.0"
    assert all((paths.ROOT / f).is_file() for f in proj["license-files"]) and "NOTICE" in proj["license-files"]
    assert not any(c.startswith("License ::") for c in proj["classifiers"])  # refused beside an SPDX expression


def test_notice_names_the_authors_files_and_their_origin():
    notice = " ".join((paths.ROOT / "NOTICE").read_text(encoding="utf-8").split())
    assert authors.REPOSITORY in notice and authors.COMMIT in notice and authors.FOLDER in notice
    assert "Apache License, Version 2.0" in notice and "data/authors/" in notice
    readme = " ".join((authors.DIR / "README.md").read_text(encoding="utf-8").split())
    assert authors.REPOSITORY in readme and authors.COMMIT in readme and authors.COPIED in readme
    assert all(f"`{name}`" in readme for name in authors.SHA256 if name != "LICENSE")


def test_citation_cites_the_package_and_the_paper():
    cff = yaml.safe_load((paths.ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["message"] and cff["type"] == "software"
    assert cff["title"] == "uwm: a reproduction of UWM-JEPA" and cff["version"] == __version__
    assert cff["date-released"] == "2026-12-17" and cff["license"] == "Apache-2.0"
    assert cff["authors"] == [{"name": "The uwm reproduction team"}]  # an entity
    paper = next(r for r in cff["references"] if r["type"] == "article")
    assert paper["title"] == "UWM-JEPA: Predictive World Models That Imagine in Belief Space"
    assert [(a["given-names"], a["family-names"]) for a in paper["authors"]] == [("Santosh Kumar", "Radha"),
                                                                                ("Oktay", "Goktas")]
    assert paper["institution"]["name"] == "AgentField AI"
    assert paper["repository-code"].endswith(authors.REPOSITORY)
    data = next(r for r in cff["references"] if r["type"] == "data")
    assert data["commit"] == authors.COMMIT and data["license"] == "Apache-2.0"


def test_check_data_leaves_the_authors_folder_alone(tmp_path, capsys):
    """`uwm check-data` says the same of a data folder with and without `authors/` in it."""
    for f in paths.DATA.glob("*.json"):
        shutil.copy(f, tmp_path / f.name)
    before = cli.main(["check-data", "--data", str(tmp_path)]), capsys.readouterr().err
    shutil.copytree(authors.DIR, tmp_path / "authors")
    after = cli.main(["check-data", "--data", str(tmp_path)]), capsys.readouterr().err
    assert after == before and "authors" not in after[1]


def test_reading_the_records_imports_no_torch():
    code = ("import sys, uwm.authors as a\n"
            "a.commutator_scale(); [f() for f in a.FROM_RECORDS.values()]\n"
            "assert 'torch' not in sys.modules, 'uwm.authors imported torch'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=paths.ROOT)
    assert r.returncode == 0, r.stderr[-2000:]


# ------------------------------------------------------------------ the API

def test_per_seed_values_and_records():
    uwm = authors.values("multiseed_heldout_probe.json", "r2", model="uwm")
    lstm = authors.values("multiseed_heldout_probe.json", "r2", model="lstm")
    assert len(uwm) == len(lstm) == 5
    assert list(authors.by_seed("multiseed_heldout_probe.json", "r2", model="uwm")) == ROWS["setup.seeds5"]["value"]
    assert authors.welch_p(uwm, lstm) == authors.FROM_RECORDS["context_probe.welch_p_from_seeds"]()["value"]
    assert authors.by_seed("actionctrl_multiseed.json", "comm_relative").keys() == {42, 123, 456}  # seeds as ints
    assert authors.record("multiseed_cf.json", seed=42)["h0_norm"] == authors.by_seed("multiseed_cf.json", "h0_norm")[42]
    assert len(authors.values("ablation_lstm_cf_indicator.json", "conditions.correct.accuracy", config__hidden_size=63)) == 3
    assert authors.summary("indicator.json", "uwm.correct")["n"] == 3
    assert authors.get("retention_3panel.json", "agg.uwm.delta.1") == pytest.approx([0.0232, 0.0076], abs=1e-4)
    with pytest.raises(LookupError):
        authors.record("multiseed_heldout_probe.json", model="uwm")  # five rows
    with pytest.raises(KeyError):
        authors.values("multiseed_cf.json", "no_such_field")
    with pytest.raises(KeyError):
        authors.rows("retention_3panel.json")  # aggregates only
    first = authors.load("multiseed_cf.json")
    first["rows"].clear()
    assert authors.load("multiseed_cf.json")["rows"]  # a copy: the cache stays as read


# ------------------------------------------------------------------ paper_reported.json's numbers

def test_every_number_from_the_records_is_recomputed():
    from_records = {i for i, r in ROWS.items() if r.get("source") != "paper"}
    assert from_records == set(authors.FROM_RECORDS)


@pytest.mark.parametrize("pid", sorted(authors.FROM_RECORDS))
def test_a_number_from_the_records(pid):
    """The entry's value equals the one recomputed from data/authors/, to its printed precision."""
    assert authors.compare(ROWS[pid], authors.FROM_RECORDS[pid]()) == []


@pytest.mark.parametrize("pid", sorted(authors.PAPER_CHECKS))
def test_a_typed_number_of_the_paper_against_the_records(pid):
    """The paper's own number (typed, source "paper") is what the records give at its printed
    precision, with the paper's std convention."""
    assert ROWS[pid]["source"] == "paper"
    assert authors.compare(ROWS[pid], authors.PAPER_CHECKS[pid](authors.DDOF)) == []


def test_paper_reported_is_what_the_records_generate_byte_for_byte():
    assert authors.paper_reported_text().encode("utf-8") == (paths.DATA / "paper_reported.json").read_bytes()


def test_a_mistyped_number_is_caught_and_regenerated(tmp_path):
    obj = json.loads((paths.DATA / "paper_reported.json").read_text(encoding="utf-8"))
    row = next(r for r in obj["rows"] if r["id"] == "invariants.authors_purity")
    row["value"] = 0.0627  # one unit off in its last printed digit
    f = tmp_path / "paper_reported.json"
    f.write_text(json.dumps(obj, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    assert authors.compare(row, authors.FROM_RECORDS[row["id"]]())
    fixed = json.loads(authors.paper_reported_text(f))
    assert next(r for r in fixed["rows"] if r["id"] == row["id"])["value"] == 0.0626
    assert authors.compare({**ROWS["commutator"], "std": 0.07}, authors.PAPER_CHECKS["commutator"](1))


def test_the_std_convention_is_the_sample_std():
    """Only ddof 1 gives every typed std; ddof 0 misses some (the context probe's 0.032, the
    commutator's 0.09, ...). The authors' own aggregates are ddof-1 stds of their rows too."""
    assert authors.std_conventions() == [1] and authors.DDOF == 1
    for name, field, agg, match in [
        ("actionctrl_multiseed.json", "comm_relative", "summary.comm_relative", {}),
        ("actionctrl_multiseed.json", "correct", "summary.correct", {}),
        ("indicator.json", "uwm.wrong", "summary.uwm.wrong", {}),
        ("multiseed_cf.json", "h1_over_h0", "aggregate.h1_over_h0", {}),
        ("multiseed_heldout_probe.json", "r2", "agg.gru", {"model": "gru"}),
    ]:
        m, s = authors.mean_std(authors.values(name, field, **match))
        want = authors.get(name, agg)
        assert (m, s) == pytest.approx((want["mean"], want["std"]), rel=1e-6), (name, field)
    for name, model, field in [("multiseed_dashboard.json", "ortho_rnn", "er"),
                               ("fairhorizon_retrieval.json", "uwm", "top1_k3")]:
        m, s = authors.mean_std(authors.values(name, field, model=model))
        agg = authors.get(name, f"agg.{model}")
        assert (m, s) == pytest.approx((agg[f"{field}_mean"], agg[f"{field}_std"]), rel=1e-5), (name, field)


# ------------------------------------------------------------------ the commutator's convention (issue 21)

@pytest.mark.parametrize("seed", [42, 123, 456])
def test_comm_relative_is_comm_norm_over_twice_the_norms(seed):
    c = next(c for c in authors.commutator_convention() if c["seed"] == seed)
    theirs = c["comm_norm"] / (2 * c["h0_norm"] * c["h1_norm"])
    assert f"{theirs:.5g}" == f"{c['comm_relative']:.5g}" and authors.agree(theirs, c["comm_relative"], 5)
    assert c["unscaled"] == pytest.approx(2 * c["comm_relative"], rel=1e-5)  # the printed formula: twice as large
    assert c["same_models"]  # ‖H1‖/‖H0‖ of the two files agree: the same checkpoints


def test_the_factor_is_two_and_no_other():
    assert authors.commutator_scale() == 2 == authors.commutator_scale(digits=6)
    conv = authors.commutator_convention()
    for n in (1, 3):
        assert not all(authors.agree(c["comm_norm"] / (n * c["h0_norm"] * c["h1_norm"]), c["comm_relative"], 2)
                       for c in conv)
    # the paper's 0.68 ± 0.09 is the records' comm_relative, factor included
    assert authors.compare(ROWS["commutator"], authors.PAPER_CHECKS["commutator"](1)) == []


def test_our_ratio_in_the_authors_convention():
    """Ours is ‖[H0,H1]‖_F/(‖H0‖_F‖H1‖_F) (`uwm.density.commutator_ratio`); divided by the
    factor it is the authors' comm_norm/(2‖H0‖‖H1‖) of the same pair."""
    import torch

    from uwm import density

    rng = np.random.default_rng(21)
    for _ in range(5):
        a, b = (rng.normal(size=(16, 16)) + 1j * rng.normal(size=(16, 16)) for _ in range(2))
        H0, H1 = (a + a.conj().T) / 2, (b + b.conj().T) / 2
        ours = float(density.commutator_ratio(torch.tensor(H0), torch.tensor(H1)))
        fro = np.linalg.norm
        theirs = fro(H0 @ H1 - H1 @ H0) / (2 * fro(H0) * fro(H1))
        assert authors.to_authors_commutator(ours) == pytest.approx(theirs, rel=1e-12)
        assert ours <= math.sqrt(2)  # Böttcher–Wenzel
