"""The numerical tolerances of the equivalence, determinism and invariant tests, derived from
the dtype, the operation and the number of steps, never read off one machine.

Each tolerance answers one question: by how much may two computations of one quantity differ
when they round differently? Another summation order (a stacked ensemble member against the
lone run, a batched kernel against an unbatched one), another CPU code path (ATen's AVX2 or
scalar kernels, MKL's instruction branches, OpenBLAS's core types: docs/protocol.md §12), or a
reference computed by another library or in another dtype. The answer is built from four facts:

1. **eps** (`torch.finfo`): float32 2⁻²³ = 1.19e-7, float64 2⁻⁵² = 2.22e-16; one correctly
   rounded operation errs by at most u = eps/2.
2. **Summation.** A sum or inner product of n terms, in any order, is within γ_n·Σ|terms| of
   the exact value, γ_n = n·u/(1 − n·u) (Higham, *Accuracy and Stability of Numerical
   Algorithms*, 2nd ed., §3.1), so two orders differ by at most 2γ_n ≈ n·eps relative to
   Σ|terms|. n counts real operations: a complex product is two real products and a sum, so a
   complex dtype counts 2n. A chain of k dependent length-d products counts n = k·d.
3. **Conditioning.** An operation of condition number κ turns a relative error δ of its input
   into κ·δ at its output, and a backward-stable algorithm's forward error is κ × its backward
   error. κ is named at each use: 1 for eigenvalues (Weyl: |Δλ| ≤ ‖ΔA‖₂), 1 + ‖X‖ for exp(X)
   of a normal X (its relative condition number is ‖X‖, Van Loan 1977; the 1 is the result's
   own rounding), κ(C) = λ_max/λ_min for logdet's gradient C⁻¹.
4. **Steps.** The errors of repeated steps add: a k-step rollout carries k times one step's
   error, and so does a k-step training (`training`, which also says what Adam does with it).

These are first-order worst cases: on the code paths the suite emulates they sit 2 to 100
times above the deviations seen. What each one still catches is said where it is used: a wrong
index convention, a missing conjugation or a member reading another member's batch exceed
them by orders of magnitude (`tests/test_ensemble.py::test_a_member_reading_another_batch_is_caught`).
"""
from __future__ import annotations

import math

import torch

ADAM_GAIN = 16.0
"""G in `training`: how much a relative error δ of the gradient moves Adam's update, in units of
lr·δ. 2 because both m̂ and √v̂ carry the error (the update m̂/√v̂ is a ratio), × 8 because Adam
gives every coordinate the same step lr whatever its gradient's size, so a coordinate whose
gradient is an eighth of the largest carries the error 8δ (the errors of facts 2 and 3 are
relative to the largest coordinate). The one constant of the training model that is not a
textbook bound: with a factor 4 (G = 8) ATen's scalar path exceeded it on the log-det run, and
the largest deviation on any emulated path, over every regulariser, two seeds and 6 or 12
steps, is now 0.9 of the tolerance (a τ = 0 run at its first-order limit); most are below 0.1."""

FIRST_ORDER_STEPS = {"default": 24, "ill-conditioned": 6}
"""The longest run `training` is valid for. It adds the steps' errors without feedback through
the parameters, which holds while the accumulated deviation is small against the scale on which
the gradient changes: over 24 steps (and up to 96 seen) for the runs with an EMA target, over 6
for the ill-conditioned ones (`ill_conditioned`). Past that, a deviation can grow
exponentially: at 12 steps a τ = 0 run (regulariser none or contrastive, whose target moves
with the very parameters it trains) was seen far above the first-order figure on ATen's scalar
path (docs/protocol.md §12). The run is then chaotic: a retrain elsewhere reproduces its
statistics, not its parameters. `for_run` refuses a longer run."""


def ill_conditioned(cfg) -> bool:
    """Runs whose rounding deviations grow faster than linearly: no EMA target (τ = 0: the
    target is the online encoder itself, so a deviation of the parameters moves the target too)
    or the log-det regulariser (its gradient C⁻¹ has κ(C) of 1e3 to 1e4)."""
    return cfg.ema_tau == 0 or cfg.regulariser == "ema_logdet"


def eps(dtype: torch.dtype) -> float:
    """Machine epsilon of `dtype`, of its real part for a complex dtype."""
    real = torch.empty((), dtype=dtype).real.dtype
    return float(torch.finfo(real).eps)


def rounding(dtype: torch.dtype, n: int = 1, scale: float = 1.0, cond: float = 1.0,
             steps: int = 1) -> float:
    """|Δ| allowed between two computations of one quantity that round differently:
    steps · cond · n · eps · scale (facts 1 to 4), with n doubled for a complex dtype.

    - n: the roundings one result accumulates along its longest dependency chain (the length
      of a sum or inner product; k·d for k chained d × d products);
    - scale: what the relative error applies to, Σ|terms| of the sum or the magnitude of the
      result (pass the computed Σ|terms| where it is cheap: then the bound is rigorous);
    - cond: the operation's condition number (fact 3);
    - steps: the number of times the operation is applied in sequence (fact 4)."""
    n_real = 2 * n if dtype.is_complex else n
    return float(steps * cond * n_real * eps(dtype) * scale)


def expm(dtype: torch.dtype, d: int, norm: float, scale: float = 1.0, method: str = "pade") -> float:
    """|Δ| between two computations of exp(X), X normal d × d with ‖X‖₂ ≤ `norm`, each backward
    stable, relative to `scale` (‖exp(X)‖: 1 for a unitary, e^λmax for a real exponent).
    κ = 1 + ‖X‖ (fact 3). The chain: `method` "pade", scaling and squaring with a polynomial or
    rational approximant (`scipy.linalg.expm`: [13/13] Padé, Higham 2005, six d × d products and
    one solve; `torch.linalg.matrix_exp`: Taylor of degree up to 18 in at most six products,
    Bader, Blanes and Casas 2019), 8 links of length d; "eigh", V f(Λ) V† from a Hermitian
    eigendecomposition (`density.expm_hermitian`, `density.unitary_eig`), eigh's backward
    error (one link, `eigh`'s practical d) and two products, 3 links."""
    links = {"pade": 8, "eigh": 3}[method]
    return rounding(dtype, n=links * d, scale=scale, cond=1.0 + norm)


def eigh(dtype: torch.dtype, d: int, norm: float = 1.0) -> float:
    """|Δλ| between two Hermitian eigensolvers (LAPACK's through MKL or OpenBLAS, in any order of
    operations): |Δλ| ≤ p(d)·eps·‖A‖₂ for a backward-stable solver, eigenvalues being perfectly
    conditioned (Weyl), with p "a modestly growing function of d" that LAPACK's own error
    bounds take as 1 (LAPACK Users' Guide, 3rd ed., §4.7.1); we take p(d) = d, relative to
    ‖A‖₂ ≤ `norm`."""
    return rounding(dtype, n=d, scale=norm)


def sampling(std: float, n: int, sigmas: float = 5.0) -> float:
    """Not rounding: the tolerance of a statistic estimated from n independent draws of standard
    deviation `std`, `sigmas` standard errors (5: a two-sided Gaussian false alarm below one run
    in a million; the draws are seeded, so a pass is also reproducible)."""
    return float(sigmas * std / n ** 0.5)


def rollout(dtype: torch.dtype, steps: int, d: int) -> float:
    """Largest drift of the joint spectrum (or purity) over a `steps`-step unitary rollout of a
    d × d state: steps · d · eps, the invariants claim's own rounding bound
    (`uwm/experiments/invariants/claims.py`, `_rounding_bound`): each step's products carry up
    to d roundings per entry (γ_d), and the steps add (fact 4). Judged on the spectrum measured
    in complex128, so that the bound is the rollout's and not a complex64 eigensolver's."""
    return float(steps * d * eps(dtype))


def printed(x: float) -> float:
    """Half a unit in the last digit `uwm.numbers.fmt` prints of x: the tolerance of a reported
    number (a probe's R², an effective rank) that a reader compares, whatever rounding made it.
    Below 1: 3 decimals (4 below 0.01); from 1: 3 significant figures, integer digits kept;
    scientific past 1e4 and below 1e-3: 2 significant figures."""
    from uwm import numbers

    a = abs(float(x))
    if a == 0:
        return 0.5e-3
    e = math.floor(math.log10(a))
    if a >= numbers.SCI_ABOVE or a < numbers.SCI_BELOW:
        return 0.5 * 10.0 ** (e - 1)
    if a < 1:
        return 0.5e-4 if a < 0.01 else 0.5e-3
    return 0.5 * 10.0 ** (e - 2) if e < 3 else 0.5  # 42.6, 3.53; 1667 keeps its integer digits


# -- training ---------------------------------------------------------------------------------
def gradient_condition(cfg, model) -> float:
    """cond in `training`: the relative error of one step's gradient, in units of eps, from the
    longest chain of roundings it passes through (fact 2): the context and the k predicted
    steps, each a product of fan-in length, ×2 for UWM-JEPA's complex density matrices. For
    UWM-JEPA (context 15, k = 5, d = 16) 640; for the width-12 LSTM-JEPA, 20 × 64 = 1280
    (its heads' fan-in). The log-det regulariser multiplies the gradient by C⁻¹ of the batch
    covariance of the latent: κ(C) replaces the chain when larger (`logdet_condition`)."""
    length = cfg.env.context_len + cfg.horizon
    if cfg.model == "uwm":
        chain = 2 * length * cfg.uwm.d_sys * cfg.uwm.d_env
    else:
        chain = length * max(p.shape[-1] for p in model.state_dict().values() if p.dim() >= 2)
    if cfg.regulariser == "ema_logdet":
        return max(float(chain), logdet_condition(cfg, model))
    return float(chain)


def logdet_condition(cfg, model) -> float:
    """κ(C) = λ_max/λ_min of the log-det regulariser's C = cov(z) + εI (`train._logdet`) on the
    run's first batch at initialisation. C has rank ≤ batch − 1 + the ε ridge, so
    κ(C) = 1 + λ_max(cov)/ε: about 7e3 for UWM-JEPA's 63 features at batch 8, ε = 1e-3."""
    import numpy as np

    from uwm import train as T

    with torch.no_grad():
        ctx_tok, ctx_act, *_ = next(T.batches(cfg, np.random.default_rng(cfg.seed)))
        z = model.latent(model.encode(ctx_tok, ctx_act))
        C = T._cov(z.double()) + 1e-3 * torch.eye(z.shape[-1], dtype=torch.float64)
        lam = torch.linalg.eigvalsh(C)
    return float(lam[-1] / lam[0])


def training(dtype: torch.dtype, steps: int, lr: float, cond: float, theta_max: float) -> float:
    """Largest |Δθ| between two trainings of one config (same seed, same batches) whose
    arithmetic rounds differently, after `steps` Adam steps.

    Each step's gradient carries a relative error δ = cond·eps (`gradient_condition`). Adam's
    update lr·m̂/(√v̂ + ε) does not scale with the gradient: every coordinate moves by about lr
    per step, and an error δ of the gradient moves it by lr·δ·G (G = `ADAM_GAIN` = 16). The
    update itself is rounded to the parameter's ulp, eps·|θ|. The steps' errors add (fact 4;
    first order, valid for `FIRST_ORDER_STEPS`):

        |Δθ| ≤ steps · eps · (lr · G · cond + |θ|_max)

    Adam's true worst case (a coordinate whose gradient is at rounding level flips sign, 2·lr
    a step) is as large as a bug, so this is a model, not a bound; its one constant G is checked
    on every CPU code path `tests/test_cpu_paths.py` emulates. A real bug (a member reading
    another member's batch, a gradient leaking between members) moves every coordinate by
    O(lr) a step: 1/(G·cond·eps) times this tolerance, 800 for UWM-JEPA, 70 to 140 for the
    log-det regulariser, whose conditioning is what limits how small a bug can be caught."""
    return float(steps * eps(dtype) * (lr * ADAM_GAIN * cond + theta_max))


def training_loss(dtype: torch.dtype, cond: float) -> float:
    """Largest relative deviation of a logged loss (absolute below a loss of 1) between the same
    two trainings: (G + 1)·cond·eps. Over a run each coordinate moves by O(lr) a step and the
    loss by O(1) of itself; the parameters deviate by the fraction G·cond·eps of that movement
    (`training`), which moves the loss by about the same fraction of itself, and the forward
    pass adds its own chain of roundings, cond·eps. It does not grow with the steps: a longer
    run also moves further."""
    return float((ADAM_GAIN + 1) * cond * eps(dtype))


def for_run(cfg, model) -> tuple[float, float]:
    """(parameter tolerance, loss tolerance) of a run of `cfg` (float32 parameters) from its
    freshly built `model` (its largest |θ| and its fan-in); refuses a run longer than the
    first-order model holds for (`FIRST_ORDER_STEPS`)."""
    limit = FIRST_ORDER_STEPS["ill-conditioned" if ill_conditioned(cfg) else "default"]
    if cfg.steps > limit:
        raise ValueError(f"{cfg.steps} steps: the first-order training tolerance holds for at most "
                         f"{limit} steps of this run (tolerances.FIRST_ORDER_STEPS)")
    cond = gradient_condition(cfg, model)
    theta = max(float(p.detach().abs().max()) for p in model.state_dict().values())
    return training(torch.float32, cfg.steps, cfg.lr, cond, theta), training_loss(torch.float32, cond)
