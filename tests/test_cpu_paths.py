"""Other machines, emulated on this one: the equivalence, determinism and invariant checks again
under other CPU code paths, a small retrain compared with the native one, and a run cached
under one code path evaluated under another (docs/protocol.md §12).

Which code path a process takes is fixed at its start by environment variables, so every
path runs in a subprocess (as `tests/test_diagrams.py` does for OpenBLAS):

- `ATEN_CPU_CAPABILITY` (`default`, `avx2`, `avx512`): ATen's own vectorised kernels
  (elementwise maths, reductions). `default` is the scalar build, `avx2` what an AVX2 CPU takes
  natively (and what an AVX-512 machine would take if asked).
- `MKL_CBWR`: MKL's conditional numerical reproducibility, the branch of its BLAS and LAPACK
  (matmul, eigh, logdet). `COMPATIBLE` is the SSE2 branch that MKL makes give the same results
  on every x86-64 CPU, Intel or not; on a non-Intel CPU a named ISA branch falls back to `AUTO`.
- `MKL_ENABLE_INSTRUCTIONS`: caps MKL's instruction set, on Intel CPUs; on others MKL takes its
  own path and the cap changes nothing.
- `OPENBLAS_CORETYPE`: the kernel of NumPy's and SciPy's OpenBLAS (the probes' fits, the
  references of `tests/test_density.py`). Training uses none: the simulator is elementwise.

The portable path (`MKL_CBWR=COMPATIBLE` and `ATEN_CPU_CAPABILITY=default`) is the same code on
every x86-64 CPU, so what it gives here it gives everywhere: the suite's bit-identity claims
are checked there (`test_bit_identity_on_the_portable_path`).

Each path costs a few seconds: 6-step runs, a handful of states.
"""
from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

import tolerances as tol
from uwm import runs as R
from uwm import paths

PATHS = {
    "aten-default": {"ATEN_CPU_CAPABILITY": "default"},
    "aten-avx2": {"ATEN_CPU_CAPABILITY": "avx2"},
    "mkl-compatible": {"MKL_CBWR": "COMPATIBLE"},
    "mkl-auto": {"MKL_CBWR": "AUTO"},
    "mkl-sse4_2,openblas-prescott": {"MKL_ENABLE_INSTRUCTIONS": "SSE4_2", "OPENBLAS_CORETYPE": "Prescott"},
    "portable": {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "default"},
}
"""Code paths the suite emulates, each against the native one (no variable set). MKL's
instruction cap and OpenBLAS's core type share a process: they select kernels of different
libraries (torch's MKL, NumPy's OpenBLAS)."""

PATH_VARS = ("ATEN_CPU_CAPABILITY", "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS", "OPENBLAS_CORETYPE")

RUNS = {
    "uwm": {"model": "uwm"},
    "uwm-logdet": {"model": "uwm", "target": "teacher", "regulariser": "ema_logdet"},
    "lstm": {"model": "lstm"},
}
"""The equivalence runs: the default UWM-JEPA, the worst-conditioned one (log-det: the AMD
failure of issue 24), a vector JEPA. 6 steps each, inside the first-order limits."""

SEEDS = (42, 7)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1200)]  # one fixture runs every path


def _shared(tmp_path_factory, name: str) -> Path:
    """A folder common to every xdist worker of this session (their base folders' parent), so
    that a module split across workers computes its subprocesses once; without xdist, this
    session's own base folder (its parent would outlive the session)."""
    base = tmp_path_factory.getbasetemp()
    return (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / name


def _cfg(model, steps=6, seed=SEEDS[0], **kw):
    from uwm import train as T

    target = kw.pop("target", "counterfactual")
    return T.TrainConfig(model=model, target=target, steps=steps, seed=seed, log_every=1,
                         lr=T.default_lr(model), **kw)


def _run(fn: str, *args, env: dict, timeout: int = 300) -> None:
    """`fn(*args)` of this module in a fresh interpreter under `env` (one code path)."""
    clean = {k: v for k, v in os.environ.items() if k not in PATH_VARS}
    code = f"import test_cpu_paths as m; m.{fn}(*{args!r})"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
                         cwd=paths.ROOT, env={**clean, "OMP_NUM_THREADS": "1", "TQDM_DISABLE": "1",
                                              "PYTHONPATH": str(Path(__file__).parent), **env})
    assert out.returncode == 0, out.stderr[-3000:]


def _state(pair) -> dict:
    model, record = pair
    return {"state": {k: v.detach().clone() for k, v in model.state_dict().items()},
            "loss": [v for _, v in record["loss_curve"]]}


# -- what one code path computes (in the subprocess) --------------------------------------------
def probe(out: str) -> None:
    """The equivalence, determinism and invariant quantities of this process's code path."""
    import torch

    from uwm import density as dm
    from uwm import ensemble as E
    from uwm import train as T
    from uwm.env import EnvConfig, N_ACTIONS
    from uwm.experiments.invariants.compute import N_STEPS, _trajectory
    from uwm.model import UWMConfig, UWMJEPA

    torch.set_num_threads(1)
    res = {"capability": torch.backends.cpu.get_cpu_capability(), "runs": {}}
    for name, kw in RUNS.items():
        cfgs = [_cfg(seed=s, **kw) for s in SEEDS]
        r = {"lone": _state(T.train(cfgs[0], quiet=True)), "member": _state(E.train_ensemble(cfgs)[0])}
        if name == "uwm":  # the same seed in the same process; who else is in the ensemble
            r["again"] = _state(T.train(cfgs[0], quiet=True))
            r["other"] = _state(E.train_ensemble([cfgs[0], replace(cfgs[1], seed=8)])[0])
        res["runs"][name] = r
    # invariants of a freshly initialised UWM-JEPA
    torch.manual_seed(0)
    model, env = UWMJEPA(UWMConfig(), EnvConfig()), EnvConfig()
    rng = np.random.default_rng(2)
    tokens = torch.from_numpy(rng.integers(0, env.n_bins, (16, env.context_len)))
    actions = torch.from_numpy(rng.integers(0, N_ACTIONS, (16, env.context_len - 1)))
    with torch.no_grad():
        rho = model.encode(tokens, actions)
        H = model.predictor.hamiltonians()
        U = dm.unitary(H, model.cfg.dt)
        roll = rng.integers(0, N_ACTIONS, (16, N_STEPS))
        res["invariants"] = {
            "antihermitian": float((rho - rho.mH).abs().max()),
            "density": dm.is_density(rho),
            "unitarity": float((U.mH @ U - torch.eye(16, dtype=U.dtype)).abs().max()),
            "h_norm": float(torch.linalg.matrix_norm(H.to(torch.complex128), ord=2).max()),
            # the invariants experiment's own rollout (`invariants.compute._trajectory`), on ρ as
            # the encoder gives it, and on ρ symmetrised
            "experiment": {str(d): max(_trajectory(model, rho, roll, d)["spectrum_drift"])
                           for d in (torch.complex64, torch.complex128)},
            "symmetrised": {str(d): max(_trajectory(model, dm.hermitian(rho), roll, d)["spectrum_drift"])
                            for d in (torch.complex64, torch.complex128)},
        }
    torch.save(res, out)


@pytest.fixture(scope="module")
def probes(tmp_path_factory):
    """Every path's probe, and the native one, computed once for the session."""
    from filelock import FileLock

    folder = _shared(tmp_path_factory, "cpu-paths")
    folder.mkdir(exist_ok=True)
    out = {}
    with FileLock(str(folder) + ".lock"):
        for name, env in {"native": {}, **PATHS}.items():
            if not (folder / f"{name}.pt").exists():
                _run("probe", str(folder / f"{name}.pt"), env=env)
            out[name] = torch.load(folder / f"{name}.pt", weights_only=True)
    return out


def _devs(a, b) -> tuple[float, float]:
    dp = max(float((a["state"][k] - b["state"][k]).abs().max()) for k in a["state"])
    la, lb = np.array(a["loss"]), np.array(b["loss"])
    return dp, float((np.abs(la - lb) / np.maximum(1.0, np.abs(lb))).max())


def _tolerance(cfg) -> tuple[float, float]:
    from uwm import provenance
    from uwm import train as T

    provenance.set_determinism(cfg.seed, cfg.threads)
    return tol.for_run(cfg, T.build_model(cfg))


def _within(a, b, cfg, what: str) -> None:
    (dp, dl), (tp, tl) = _devs(a, b), _tolerance(cfg)
    assert dp <= tp and dl <= tl, f"{what}: parameters {dp:.3g} (tolerance {tp:.3g}), loss {dl:.3g} ({tl:.3g})"


# -- the checks, on every path ------------------------------------------------------------------
@pytest.mark.parametrize("path", PATHS)
def test_the_variables_select_the_path(probes, path):
    want = PATHS[path].get("ATEN_CPU_CAPABILITY")
    if want:
        assert probes[path]["capability"] == want.upper()


@pytest.mark.parametrize("path", ["native", *PATHS])
def test_equivalence_and_determinism_on_every_path(probes, path):
    """On each path alone: the same seed gives the same run bit for bit (docs/protocol.md §12
    (b)), a member does not depend on the others bit for bit, and equals its lone run within
    the training tolerance."""
    for name, r in probes[path]["runs"].items():
        cfg = _cfg(**RUNS[name])
        _within(r["member"], r["lone"], cfg, f"{name} member on {path}")
        if "again" in r:
            assert _devs(r["again"], r["lone"]) == (0.0, 0.0), f"{name}: not deterministic on {path}"
            assert _devs(r["other"], r["member"]) == (0.0, 0.0), f"{name}: a member depends on the others"


@pytest.mark.parametrize("path", PATHS)
def test_another_path_is_within_the_training_tolerance(probes, path):
    """A run trained on another code path (alone, or as an ensemble member) is the native lone
    run within the training tolerance (§12 (c))."""
    native = probes["native"]["runs"]
    for name, r in probes[path]["runs"].items():
        cfg = _cfg(**RUNS[name])
        _within(r["lone"], native[name]["lone"], cfg, f"{name} on {path}")
        _within(r["member"], native[name]["lone"], cfg, f"{name} member on {path}")


@pytest.mark.parametrize("path", ["native", *PATHS])
def test_invariants_on_every_path(probes, path):
    """The encoder's state is a density matrix and the rollout conserves the spectrum within
    the derived bounds, on every path. The encoder's A A† is not exactly Hermitian on every path
    (MKL's COMPATIBLE branch sums its two triangles differently); the invariants experiment
    symmetrises ρ after the cast, so its complex128 drift stays within the claim's rounding bound
    there too (before that fix, the drift was the asymmetry, and the verdict flipped)."""
    inv = probes[path]["invariants"]
    herm = 2 * tol.rounding(torch.complex64, n=16 + 1)  # as tests/test_model.py derives them
    assert inv["density"]["hermiticity_error"] <= herm
    assert inv["density"]["min_eigenvalue"] >= -(herm + tol.eigh(torch.complex64, 16))
    assert inv["density"]["trace_error"] <= tol.rounding(torch.float32, n=16 + 1)
    assert inv["unitarity"] <= tol.expm(torch.complex128, 16, inv["h_norm"]) + 2 * tol.eps(torch.complex64) \
        + tol.rounding(torch.complex64, n=16)
    for dtype in (torch.complex64, torch.complex128):
        assert inv["symmetrised"][str(dtype)] <= tol.rollout(dtype, steps=30, d=16), (path, dtype)
    drift, bound = inv["experiment"][str(torch.complex128)], tol.rollout(torch.complex128, steps=30, d=16)
    assert drift <= bound, (path, drift, bound, inv["antihermitian"])


def test_bit_identity_on_the_portable_path(probes):
    """What the README calls bit for bit, on the one path that is the same code on every
    x86-64 CPU: a UWM-JEPA ensemble member (no batch-statistics regulariser) is its lone run
    exactly. The log-det member is not, on any path (its covariance's batched backward sums in
    another order), and is within the derived tolerance on every one: the fixed 1e-5 of the test
    that failed on an AMD EPYC (issue 24) was exceeded natively there (2.46e-5, as here) and on
    most emulated paths here, not on this one."""
    runs = probes["portable"]["runs"]
    assert _devs(runs["uwm"]["member"], runs["uwm"]["lone"]) == (0.0, 0.0)
    dp, _ = _devs(runs["uwm-logdet"]["member"], runs["uwm-logdet"]["lone"])
    assert 0.0 < dp <= _tolerance(_cfg(**RUNS["uwm-logdet"]))[0]


# -- a small retrain elsewhere, and the run cache across code paths -----------------------------
RETRAIN = {
    "uwm-cf-42": {"model": "uwm", "seed": 42, "steps": 12},
    "uwm-cf-123": {"model": "uwm", "seed": 123, "steps": 12},  # with 42: an ensemble of two
    "uwm-logdet": {"model": "uwm", "target": "teacher", "regulariser": "ema_logdet", "seed": 42, "steps": 6},
    "lstm-teacher": {"model": "lstm", "target": "teacher", "seed": 42, "steps": 12},
}
"""Smoke-size runs of the invariants' and the collapse dashboard's kinds (12 steps, 6 for the
ill-conditioned log-det run), trained through `runs.train_many` into a run cache."""

RETRAIN_PATH = "portable"
"""The other machine of the retrain: the path furthest from the native one."""


def _retrain_cfgs():
    return {name: _cfg(**kw) for name, kw in RETRAIN.items()}


def _evaluate(cfg, model, record) -> dict:
    """Verdict-level quantities: the collapse dashboard's diagnosis (held-out R² of v, effective
    rank, the collapse rule) and, for the counterfactual UWM runs, the invariants experiment's
    rollout drift against the claim's rounding bound."""
    from uwm import protocols
    from uwm.evaluate import EVAL_SEED, context_latents, encode
    from uwm.env import sample_actions, trajectories
    from uwm.experiments import get_profile
    from uwm.experiments.collapse import compute as collapse
    from uwm.experiments.invariants.compute import N_STEPS, _trajectory

    prof = get_profile("smoke")
    # an explicit universe: no validation run
    out = {**_state((model, record)), **collapse.diagnose(model, cfg.env, prof, protocols.Universe())}
    out["Z_train"] = torch.from_numpy(context_latents(model, cfg.env, prof.n_train, seed=0)[0])
    out["Z_eval"] = torch.from_numpy(context_latents(model, cfg.env, prof.n_eval, seed=1)[0])
    if cfg.model == "uwm" and cfg.target == "counterfactual":
        rng = np.random.default_rng(EVAL_SEED + 30 + cfg.seed)
        b = trajectories(cfg.env, 16, cfg.env.context_len, rng)
        with torch.no_grad():
            rho0 = encode(model, b.tokens, b.actions[:, : cfg.env.t_now])
        actions = sample_actions(rng, (16, N_STEPS))
        out["drift"] = {str(d): max(_trajectory(model, rho0, actions, d)["spectrum_drift"])
                        for d in (torch.complex64, torch.complex128)}
        out["antihermitian"] = float((rho0 - rho0.mH).abs().max())
    return out


def retrain(out: str, cache: str, other_cache: str = "") -> None:
    """Train RETRAIN into `cache` and evaluate; then, if given, load the same configs from
    `other_cache` (written under another code path: a cache hit, nothing trained) and evaluate."""
    import torch

    from uwm import ensemble as E
    from uwm import train as T

    torch.set_num_threads(1)
    cfgs = _retrain_cfgs()
    runs = R.train_many(list(cfgs.values()), jobs=1, cache=Path(cache))
    res = {"trained": {n: _evaluate(c, *r) for (n, c), r in zip(cfgs.items(), runs)}}
    if other_cache:
        def refuse(*a, **k):
            raise AssertionError("a cached run was trained again")

        T.train = E.train_ensemble = refuse
        res["loaded"] = {n: _evaluate(c, *R.get_or_train(c, Path(other_cache))) for n, c in cfgs.items()}
    torch.save(res, out)


@pytest.fixture(scope="module")
def retrained(tmp_path_factory):
    """The native and the other path's retrain, once for the session (run caches under a
    temporary folder, never `runs/`)."""
    from filelock import FileLock

    folder = _shared(tmp_path_factory, "cpu-paths-retrain")
    folder.mkdir(exist_ok=True)
    with FileLock(str(folder) + ".lock"):
        if not (folder / "native.pt").exists():
            _run("retrain", str(folder / "native.pt"), str(folder / "runs-native"), env={})
        if not (folder / "other.pt").exists():
            _run("retrain", str(folder / "other.pt"), str(folder / "runs-other"), str(folder / "runs-native"),
                 env=PATHS[RETRAIN_PATH])
    return (torch.load(folder / "native.pt", weights_only=True),
            torch.load(folder / "other.pt", weights_only=True), folder)


def _eval_tolerances(cfg, native: dict, retrained: bool) -> dict:
    """Tolerances of the evaluated quantities. The latents are the forward pass's output;
    relative to their largest entry they carry its chain of roundings, cond·eps
    (`tolerances.gradient_condition`), and after a retrain the parameters' deviation too, which
    moves them like the loss (`tolerances.training_loss`). The reported numbers (held-out R²,
    effective rank) are compared at the precision they are printed with (`tolerances.printed`):
    a retrain elsewhere must not change a number a reader sees."""
    from uwm import provenance
    from uwm import train as T

    provenance.set_determinism(cfg.seed, cfg.threads)
    cond = tol.gradient_condition(cfg, T.build_model(cfg))
    latent = tol.training_loss(torch.float32, cond) if retrained else tol.rounding(torch.float32, n=int(cond))
    return {"latent": latent, "r2": tol.printed(native["probe_r2"]),
            "rank": tol.printed(native["effective_rank"])}


def _compare(a: dict, b: dict, cfg, name: str, cached: bool = False) -> None:
    """Numbers within their tolerances and every verdict the same (a verdict whose statistic
    lies within its tolerance of the threshold is not one rounding can decide: not failed).
    The invariants verdict included: it no longer follows the encoder's asymmetry."""
    from uwm.experiments.collapse import compute as collapse

    if cached:
        assert _devs(a, b) == (0.0, 0.0), f"{name}: the cached run did not load bit for bit"
    else:
        _within(a, b, cfg, name)
    t = _eval_tolerances(cfg, b, retrained=not cached)
    scale = float(b["Z_eval"].abs().max())
    assert float((a["Z_eval"] - b["Z_eval"]).abs().max()) <= t["latent"] * scale, name
    assert abs(a["probe_r2"] - b["probe_r2"]) <= t["r2"], (name, a["probe_r2"], b["probe_r2"], t["r2"])
    assert abs(a["effective_rank"] - b["effective_rank"]) <= t["rank"], name
    margin = min(abs(b["probe_r2"] - collapse.R2_MIN) - t["r2"], abs(b["effective_rank"] - collapse.RANK_MIN) - t["rank"])
    assert a["collapsed"] == b["collapsed"] or margin <= 0, f"{name}: the collapse verdict flipped"
    if "drift" in b:
        for d in (torch.complex64, torch.complex128):
            bound = tol.rollout(d, steps=30, d=16)
            within_a, within_b = a["drift"][str(d)] <= bound, b["drift"][str(d)] <= bound
            assert within_a == within_b, f"{name}: the invariants verdict ({d}) flipped"


def test_a_retrain_elsewhere_reproduces_numbers_and_verdicts(retrained):
    """The runs retrained on another code path (§12 (c)): parameters and loss within the
    training tolerance, latents, R² and effective rank within theirs, verdicts unchanged."""
    native, other, _ = retrained
    cfgs = _retrain_cfgs()
    for name, cfg in cfgs.items():
        _compare(other["trained"][name], native["trained"][name], cfg, f"{name} retrained on {RETRAIN_PATH}")


def test_a_cached_run_loads_and_evaluates_alike_elsewhere(retrained):
    """The run cache is keyed by configuration and code, not machine: runs cached under the
    native path are found (none is trained again) by a process on another path, load bit for
    bit, and evaluate there within the evaluation tolerances and to the same verdicts; on the
    same path, a run loaded from the cache evaluates bit for bit as it did after training."""
    from uwm import train as T

    native, other, folder = retrained
    cfgs = _retrain_cfgs()
    for name, cfg in cfgs.items():
        _compare(other["loaded"][name], native["trained"][name], cfg,
                 f"{name} cached, evaluated on {RETRAIN_PATH}", cached=True)
    for name, cfg in list(cfgs.items())[:2]:  # here, in this (native) process
        assert R.is_cached(cfg, folder / "runs-native")
        again = _evaluate(cfg, *R.get_or_train(cfg, folder / "runs-native"))
        mine = native["trained"][name]
        assert _devs(again, mine) == (0.0, 0.0)
        assert (again["probe_r2"], again["effective_rank"]) == (mine["probe_r2"], mine["effective_rank"])
        assert torch.equal(again["Z_eval"], mine["Z_eval"])
