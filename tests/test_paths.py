from pathlib import Path

from uwm import paths


def test_folders_derive_from_the_package():
    assert (paths.ROOT / "uwm" / "paths.py").is_file()
    assert paths.DATA == paths.ROOT / "data" and paths.FIGURES == paths.ROOT / "figures"
    assert paths.NOTEBOOKS.parent == paths.BUILD.parent == paths.README.parent == paths.ROOT


def test_resolve_is_notebook_relative(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # the answer must not depend on the cwd
    assert paths.resolve("../data") == paths.DATA
    assert paths.resolve("../build/smoke/figures") == paths.BUILD / "smoke" / "figures"
    assert paths.resolve(Path("x")) == paths.NOTEBOOKS / "x"
    assert paths.resolve(tmp_path / "abs") == tmp_path / "abs"
    assert paths.resolve("a", base=tmp_path) == tmp_path / "a"
