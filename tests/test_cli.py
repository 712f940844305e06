"""`python -m uwm`: one-line errors with exit status 2, records on success."""
import json
import os
import subprocess
import sys

import pytest


def run(*args, cwd=None):
    env = {**os.environ, "TQDM_DISABLE": "1"}
    return subprocess.run([sys.executable, "-m", "uwm", *args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.mark.parametrize("model", ["uwm", "lstm"])
def test_train_writes_record(tmp_path, model):
    r = run("train", "--model", model, "--target", "counterfactual", "--steps", "20",
            "--seed", "0", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    rec = json.loads((tmp_path / "record.json").read_text())
    assert rec["config"]["model"] == model and len(rec["loss_curve"]) >= 1
    assert (tmp_path / "model.pt").exists()


@pytest.mark.parametrize("args,needle", [
    (["--model", "transformer"], "unknown model"),
    (["--target", "oracle"], "unknown target"),
    (["--regulariser", "l1"], "unknown regulariser"),
    (["--steps", "0"], "steps must be positive"),
    (["--steps", "-5"], "steps must be positive"),
    (["--batch", "0"], "batch must be"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, needle):
    out = tmp_path / "out"
    r = run("train", *args, "--out", str(out))
    assert r.returncode == 2
    assert needle in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())


def test_unwritable_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = run("train", "--steps", "1", "--out", str(blocker / "sub"))
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_diverging_run_leaves_no_record(tmp_path):
    r = run("train", "--model", "lstm", "--lr", "1e30", "--steps", "30", "--out", str(tmp_path))
    assert r.returncode == 2 and "diverged" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "record.json").exists()


def test_list_and_help():
    r = run("list")
    assert r.returncode == 0 and "action_binding" in r.stdout
    for sub in ("train", "run", "audit", "check-data", "bench"):
        assert run(sub, "--help").returncode == 0


def test_unknown_experiment(tmp_path):
    r = run("run", "nonsense", "--out", str(tmp_path))
    assert r.returncode == 2 and "unknown experiment" in r.stderr


def test_check_data_names_missing_file(tmp_path):
    r = run("check-data", "--data", str(tmp_path))
    assert r.returncode == 2 and "make data-" in r.stderr and "Traceback" not in r.stderr
