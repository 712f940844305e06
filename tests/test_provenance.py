import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from uwm import paths, provenance
from uwm.provenance import atomic_write_bytes, atomic_write_json, atomic_write_text


@pytest.fixture
def restore_torch():
    threads = torch.get_num_threads()
    det = torch.are_deterministic_algorithms_enabled()
    yield
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(det)


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


# ------------------------------------------------------------------ determinism

def test_set_determinism_repeats_streams(restore_torch):
    g1 = provenance.set_determinism(123, threads=1)
    a = (torch.rand(5), g1.normal(size=5), np.random.rand(3))
    g2 = provenance.set_determinism(123, threads=1)
    b = (torch.rand(5), g2.normal(size=5), np.random.rand(3))
    assert torch.equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])
    assert isinstance(g1, np.random.Generator)
    provenance.set_determinism(124)
    assert not torch.equal(torch.rand(5), a[0])


def test_set_determinism_sets_threads_and_flag(restore_torch):
    torch.use_deterministic_algorithms(False)
    provenance.set_determinism(0, threads=2)
    assert torch.get_num_threads() == 2
    assert torch.are_deterministic_algorithms_enabled()
    provenance.set_determinism(0)
    assert torch.get_num_threads() == 1


def test_set_determinism_does_not_import_the_compiler():
    # torch.use_deterministic_algorithms imports torch._inductor to set a torch.compile flag:
    # 1.4 s in each process that trains, for a compiler this package never uses
    code = ("import sys, torch\nfrom uwm import provenance\nprovenance.set_determinism(0)\n"
            "print(torch.are_deterministic_algorithms_enabled(), 'torch._inductor' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         cwd=paths.ROOT, check=True)
    assert out.stdout.split() == ["True", "False"], out.stdout


# ------------------------------------------------------------------ git, versions, provenance

def test_git_commit_format():
    c = provenance.git_commit()
    assert c == "unknown" or re.fullmatch(r"[0-9a-f]{4,40}(-dirty)?", c), c


def test_git_commit_outside_git_is_unknown(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "ROOT", tmp_path)
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    assert provenance.git_commit() == "unknown"


def test_git_commit_without_git_binary(monkeypatch):
    monkeypatch.setenv("PATH", "")
    assert provenance.git_commit() == "unknown"


@pytest.mark.skipif(shutil.which("git") is None, reason="git not installed")
def test_git_commit_clean_and_dirty(tmp_path, monkeypatch):
    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false", *args],
                       cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.txt").write_text("1\n")
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "x.json").write_text("{}\n")
    git("add", "a.txt", "data/x.json")
    git("commit", "-q", "-m", "x")
    monkeypatch.setattr(paths, "ROOT", tmp_path)
    clean = provenance.git_commit()
    assert re.fullmatch(r"[0-9a-f]{4,40}", clean), clean
    (tmp_path / "untracked.txt").write_text("u\n")  # untracked files do not count
    assert provenance.git_commit() == clean
    (tmp_path / "data" / "x.json").write_text("[]\n")  # nor do the pipeline's outputs
    assert provenance.git_commit() == clean
    (tmp_path / "a.txt").write_text("2\n")
    assert provenance.git_commit() == clean + "-dirty"


def test_versions_has_the_packages():
    v = provenance.versions()
    for key in ("python", "platform", "torch", "numpy", "scipy", "scikit-learn", "matplotlib", "papermill"):
        assert key in v
    assert v["torch"].startswith(torch.__version__.split("+")[0])
    assert v["numpy"] == np.__version__


def test_provenance_block_keys_and_json():
    p = provenance.provenance({"steps": 5}, [42, 123], "smoke", 1.5, "python -m uwm run x")
    assert list(p) == ["config", "seeds", "profile", "package_version", "git_commit",
                       "versions", "torch_threads", "wall_time_s", "command"]
    assert p["seeds"] == [42, 123] and p["profile"] == "smoke" and p["wall_time_s"] == 1.5
    assert p["torch_threads"] == torch.get_num_threads()
    json.loads(provenance.to_json(p))


# ------------------------------------------------------------------ atomic writes

def test_atomic_json_roundtrip_with_numpy(tmp_path):
    obj = {"a": np.float32(0.5), "b": np.int64(3), "c": np.arange(3), "d": np.bool_(True),
           "e": torch.tensor([1.0, 2.0]), "nested": [{"x": np.float64(2.0)}]}
    p = atomic_write_json(tmp_path / "sub" / "x.json", obj)
    assert p == tmp_path / "sub" / "x.json"
    assert json.loads(p.read_text()) == {"a": 0.5, "b": 3, "c": [0, 1, 2], "d": True,
                                         "e": [1.0, 2.0], "nested": [{"x": 2.0}]}
    assert p.read_text().startswith('{\n "a"')  # indent=1, insertion order
    assert leftovers(p.parent) == []


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), np.float32("nan"), np.array([1.0, np.nan])])
def test_atomic_json_nan_keeps_old_file(tmp_path, bad):
    p = tmp_path / "x.json"
    atomic_write_json(p, {"ok": 1})
    before = p.read_bytes()
    with pytest.raises(ValueError):
        atomic_write_json(p, {"ok": 2, "bad": bad})
    assert p.read_bytes() == before
    assert leftovers(tmp_path) == []


def test_atomic_json_unserialisable_type(tmp_path):
    with pytest.raises(TypeError):
        atomic_write_json(tmp_path / "x.json", {"s": {1, 2}})
    assert list(tmp_path.iterdir()) == []


def test_atomic_bytes_failure_midway_cleans_temp(tmp_path):
    p = tmp_path / "x.bin"
    atomic_write_bytes(p, b"old")
    with pytest.raises(TypeError):
        atomic_write_bytes(p, "not bytes")  # fails inside the write, after the temp file exists
    assert p.read_bytes() == b"old"
    assert leftovers(tmp_path) == []


def test_atomic_bytes_failure_in_replace_cleans_temp(tmp_path, monkeypatch):
    p = tmp_path / "x.bin"
    atomic_write_bytes(p, b"old")

    def boom(src, dst):
        raise OSError("disk gone")

    monkeypatch.setattr(provenance.os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_bytes(p, b"new")
    assert p.read_bytes() == b"old"
    assert leftovers(tmp_path) == []


def test_atomic_write_permissions(tmp_path):
    p = atomic_write_text(tmp_path / "new.txt", "héllo\r\n")
    assert p.read_bytes() == "héllo\r\n".encode()
    mode = p.stat().st_mode & 0o777
    assert mode == 0o666 & ~provenance._UMASK  # not mkstemp's 0600
    os.chmod(p, 0o640)
    atomic_write_text(p, "again")
    assert p.stat().st_mode & 0o777 == 0o640  # an existing file keeps its mode
