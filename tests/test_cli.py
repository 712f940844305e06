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


# In-process (cli.main) where the process boundary is not what is tested: the same code path,
# without a second interpreter importing torch (about 2 s a test).
def _main(capsys, *args):
    from uwm import cli

    code = cli.main(list(args))
    return code, capsys.readouterr().err


def _one_line(code, err, needle):
    assert code == 2, err
    assert needle in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err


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
def test_bad_input_one_line_exit_2(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    _one_line(*_main(capsys, "train", *args, "--out", str(out)), needle)
    assert not out.exists() or not any(out.iterdir())


def test_unwritable_out(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, err = _main(capsys, "train", "--steps", "1", "--out", str(blocker / "sub"))
    assert code == 2 and "Traceback" not in err


def test_diverging_run_leaves_no_record(tmp_path):
    r = run("train", "--model", "lstm", "--lr", "1e30", "--steps", "30", "--out", str(tmp_path))
    assert r.returncode == 2 and "diverged" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "record.json").exists()


def test_list_and_help(capsys):
    r = run("list")  # one real process: the console entry point works
    assert r.returncode == 0 and "action_binding" in r.stdout
    from uwm import cli

    for sub in ("train", "run", "plan", "audit", "check-data", "bench"):
        with pytest.raises(SystemExit) as e:
            cli.main([sub, "--help"])
        assert e.value.code == 0 and f"usage: uwm {sub}" in capsys.readouterr().out


def test_unknown_experiment(tmp_path, capsys):
    _one_line(*_main(capsys, "run", "nonsense", "--out", str(tmp_path)), "unknown experiment")


def test_plan_counts_cached_and_missing_runs(tmp_path, monkeypatch, capsys):
    """`uwm plan` on the committed data: with an empty cache every run of notebook 01 is still
    to train, and the estimate comes from runs.json; one cached run moves one row over."""
    from uwm import cli, experiments, paths
    from uwm import runs as R

    monkeypatch.setenv("UWM_RUNS", str(tmp_path / "runs"))
    p = experiments.plan(["invariants"], "paper", data_dir=paths.DATA)
    (row,) = p["rows"]
    assert row["runs"] == row["to_train"] == len(experiments.REPORTING_SEEDS) and row["cached"] == 0
    assert row["estimate_s"] > 0 and p["total"]["to_train"] == row["runs"]
    cfg = experiments.planned_runs("invariants", "paper")[0]
    folder = tmp_path / "runs" / R.run_key(cfg)
    folder.mkdir(parents=True)
    (folder / "record.json").write_text("{}")
    row = experiments.plan(["invariants"], "paper", data_dir=paths.DATA)["rows"][0]
    assert (row["cached"], row["to_train"]) == (1, row["runs"] - 1)
    assert cli.main(["plan", "invariants"]) == 0
    assert "to train" in capsys.readouterr().out


def test_plan_refuses_without_the_validation_files(tmp_path, capsys):
    from uwm import cli

    assert cli.main(["plan", "all", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "lstm_tuning.json" in err and "Traceback" not in err and err.count("\n") == 1
    assert cli.main(["plan", "nonsense"]) == 2 and "unknown experiment" in capsys.readouterr().err
    assert cli.main(["plan", "all", "--data", str(tmp_path / "absent")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_check_data_names_missing_file(tmp_path, capsys):
    code, err = _main(capsys, "check-data", "--data", str(tmp_path))
    assert code == 2 and "make data-" in err and "Traceback" not in err


# ------------------------------------------------------------------ bad input found by a new user (issue 15)

@pytest.mark.parametrize("args, needle", [
    (["train", "--threads", "0"], "--threads must be at least 1, got 0"),
    (["run", "collapse", "--profile", "smoke", "--seeds", "-1"], "--seeds must be integers from 0 to 2**32 - 1, got -1"),
    (["run", "collapse", "--profile", "smoke", "--seeds", "42", "42"], "--seeds lists 42 more than once"),
    (["run", "collapse", "--jobs", "0"], "--jobs must be at least 1, got 0"),
    (["bench", "--repeats", "0"], "--repeats must be at least 1, got 0"),
    (["run", "collapse", "--profile", "smoke", "--scheduler", "localhost:8786"],
     "--scheduler must look like tcp://HOST:PORT, got 'localhost:8786'"),
])
def test_bad_option_names_the_option(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    _one_line(*_main(capsys, *args, "--out", str(out)), needle)
    assert not out.exists()


def test_dead_scheduler_is_refused_fast_before_anything_is_created(tmp_path, capsys):
    import socket
    import time

    with socket.socket() as s:  # a port nothing listens on: bound, never listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        t0 = time.perf_counter()
        code, err = _main(capsys, "run", "collapse", "--profile", "smoke", "--scheduler", f"tcp://127.0.0.1:{port}",
                          "--out", str(tmp_path / "out"))
        took = time.perf_counter() - t0
    _one_line(code, err, f"--scheduler tcp://127.0.0.1:{port}: no Dask scheduler answers (connection refused)")
    assert took < 10 and not (tmp_path / "out").exists()


def test_unwritable_run_cache_is_refused_before_training(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("UWM_RUNS", str(blocker / "runs"))
    code, err = _main(capsys, "run", "collapse", "--profile", "smoke", "--out", str(tmp_path / "out"))
    _one_line(code, err, f"run cache {blocker / 'runs'} (set by UWM_RUNS) is not writable: not a directory")
    assert "trained" not in err and not (tmp_path / "out").exists()


def test_directory_in_place_of_a_data_file(tmp_path, capsys):
    (tmp_path / "collapse.json").mkdir()
    code, err = _main(capsys, "check-data", "--data", str(tmp_path))
    assert code == 2
    line = next(ln for ln in err.splitlines() if "collapse.json" in ln)
    assert "collapse.json is a directory, not a file" in line and "missing" not in line


@pytest.mark.slow
def test_stale_tmp_files_are_removed_by_the_next_run(tmp_path, smoke_validation):
    """A killed atomic write leaves .NAME.XXXX.tmp; the next `run` removes old ones, not fresh ones."""
    out, cache = smoke_validation  # the validated defaults: the run need not make them first
    (cache / "some-run").mkdir(parents=True)
    old = [out / ".invariants.json.abc123.tmp", cache / "some-run" / ".model.pt.xyz.tmp"]
    fresh = out / ".invariants.json.fresh.tmp"  # may be another process's write in progress
    for p in (*old, fresh):
        p.write_text("partial")
    for p in old:
        os.utime(p, (0, 0))
    env = {**os.environ, "TQDM_DISABLE": "1", "UWM_RUNS": str(cache), "OMP_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-m", "uwm", "run", "invariants", "--profile", "smoke", "--out", str(out)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert not any(p.exists() for p in old) and fresh.exists()
    assert all(f"removed {p}, left by a killed write" in r.stderr for p in old)


def test_check_data_profile_option(tmp_path, capsys):
    import shutil

    from uwm import paths

    for f in paths.DATA.glob("*.json"):
        shutil.copy(f, tmp_path / f.name)
    assert _main(capsys, "check-data", "--data", str(tmp_path)) == (0, "")
    code, err = _main(capsys, "check-data", "--data", str(tmp_path), "--profile", "smoke")
    assert code == 2 and "is a paper-profile file in a smoke-profile data folder" in err


@pytest.mark.slow
def test_two_concurrent_runs_on_one_cache_train_each_run_once(tmp_path, smoke_validation):
    """Two `python -m uwm run collapse --profile smoke` at once, sharing one run cache: the file
    lock per run key lets each run train in one process only (the other waits, then loads it)."""
    import os

    import shutil

    data, runs = smoke_validation  # the validated defaults, with their runs in the shared cache
    env = {**os.environ, "UWM_RUNS": str(runs), "TQDM_DISABLE": "1", "OMP_NUM_THREADS": "1"}
    for i in (0, 1):
        shutil.copytree(data, tmp_path / f"out{i}")
    cmd = [sys.executable, "-m", "uwm", "run", "collapse", "--profile", "smoke", "--seeds", "42", "123"]
    procs = [subprocess.Popen(cmd + ["--out", str(tmp_path / f"out{i}")], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for i in (0, 1)]
    logs = [p.communicate(timeout=900)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), logs
    # ensemble members are logged only by the process that trained them: never by both
    ens = [{ln.split()[3] for ln in log.splitlines() if ln.startswith("run cache: trained ") and "(task of 1)" not in ln}
           for log in logs]
    assert ens[0] | ens[1] and not ens[0] & ens[1]
    assert json.loads((tmp_path / "out0" / "collapse.json").read_text())["rows"] == \
        json.loads((tmp_path / "out1" / "collapse.json").read_text())["rows"]
