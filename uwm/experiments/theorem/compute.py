"""Experiment 00: numerical check of Theorem S1 and Corollary S2 (supplement S1).

Theorem S1: for Hermitian rho, sigma (d x d),

    min_{U in U(d)} ||U rho U^dagger - sigma||_F^2 = ||lambda_down(rho) - lambda_down(sigma)||_2^2,

attained at the aligning unitary U* (sorted eigenbasis of rho -> that of sigma).
Corollary S2: the orbit-projected target V_+ Lambda_t V_+^dagger has zero mismatch.

For d in {2, 4, 16} and many random pairs of density matrices we minimise the loss over U(d)
numerically, from several Haar-random starts, and compare the best value found with the closed
form (``uwm.density.spectrum_mismatch``) and with the loss at ``aligning_unitary``. The
optimiser is deliberately independent of the closed form: it never sees an eigendecomposition
of rho or sigma, only the loss and its first two derivatives.

Optimiser (our choice, see ``minimise_over_unitaries``): U = exp(iA) U_k with A Hermitian (its
d^2 real coordinates), re-centred at every iterate; damped Newton (Levenberg-Marquardt) steps
with the exact gradient and Hessian of the loss in that chart, and a backtracking line search.
It reaches the rounding floor in about 5 / 10 / 20 iterations for d = 2 / 4 / 16. (First-order
methods were tried and dropped: scipy's L-BFGS-B needed 1000-3000 iterations at d = 16, the
Hessian's eigenvalues (lambda_i - lambda_j)(mu_i - mu_j) spanning four decades, and took
~25 s per pair.) The reported ``numerical_min`` is ||U rho U^dagger - sigma||_F^2 evaluated
directly at the final U. Everything runs in float64 / complex128 on one BLAS thread.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import torch

from ... import density as D

REQUIRED = ("rows", "summary", "orbit", "config")
"""keys the notebook needs in data/theorem.json"""

DIMS = (2, 4, 16)
KINDS = ("full_rank", "rank_deficient", "near_mixed")
"""pair types, cycled over the pair index: two Ginibre full-rank states; a rank-deficient rho
(rank 1 .. d-1) against a full-rank sigma; two states within 5 % of I/d (where trained UWM
states live, closed forms ~1e-6)"""

PROFILES = {
    "paper": {"n_pairs": {2: 200, 4: 200, 16: 50}, "n_starts": {2: 4, 4: 4, 16: 4}, "n_haar": 64},
    "smoke": {"n_pairs": {2: 9, 4: 9, 16: 6}, "n_starts": {2: 3, 4: 3, 16: 3}, "n_haar": 16},
}

NEAR_MIXED_EPS = 0.05
"""near_mixed states are (1 - eps) I/d + eps * (random full-rank state)"""

OPTIMIZER = {"method": "damped Riemannian Newton (Levenberg-Marquardt) on U(d)", "maxiter": 200, "gtol": 1e-12}

TOL = {"numerical_abs": 1e-6, "aligned_abs": 1e-10, "gap_neg": 1e-12, "s2": 1e-10, "at_min": 1e-9}
"""pass thresholds: |numerical - closed| and |aligned - closed| per pair; the numerical minimum
may undercut the bound by at most gap_neg (rounding); S2 mismatch and loss at most s2; a start
counts as having reached the minimum when within at_min (+ 1e-8 relative) of the closed form"""


# ---------------------------------------------------------------------------------------------
# random pairs


def _haar(rng: np.random.Generator, d: int, n: int | None = None) -> np.ndarray:
    """Haar-random unitaries (n, d, d) or (d, d): QR of a Ginibre matrix with the phase fix."""
    shape = (d, d) if n is None else (n, d, d)
    Z = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    Q, R = np.linalg.qr(Z)
    ph = np.diagonal(R, axis1=-2, axis2=-1)
    return Q * (ph / np.abs(ph))[..., None, :]


def _state(rng: np.random.Generator, d: int, rank: int) -> np.ndarray:
    """G G^dagger / tr with G a d x rank Ginibre matrix (complex128)."""
    G = rng.standard_normal((d, rank)) + 1j * rng.standard_normal((d, rank))
    M = G @ G.conj().T
    M = 0.5 * (M + M.conj().T)
    return M / np.trace(M).real


def random_pair(seed: int, d: int, pair: int) -> dict:
    """The pair (rho, sigma) number ``pair`` for dimension d, independent of how pairs are split
    over workers (its generator is seeded from (seed, d, pair)). Returns numpy arrays + metadata."""
    rng = np.random.default_rng([seed, d, pair])
    kind = KINDS[pair % len(KINDS)]
    if kind == "full_rank":
        ranks = (d, d)
        rho, sigma = _state(rng, d, d), _state(rng, d, d)
    elif kind == "rank_deficient":
        # rho of rank 1 .. d-1 against a full-rank sigma (two pure qubits would be isospectral:
        # that case is Corollary S2's, checked on every row)
        ranks = (int(rng.integers(1, d)), d)
        rho, sigma = _state(rng, d, ranks[0]), _state(rng, d, d)
    else:
        ranks = (d, d)
        eye = np.eye(d) / d
        rho = (1 - NEAR_MIXED_EPS) * eye + NEAR_MIXED_EPS * _state(rng, d, d)
        sigma = (1 - NEAR_MIXED_EPS) * eye + NEAR_MIXED_EPS * _state(rng, d, d)
    return {"rho": rho, "sigma": sigma, "kind": kind, "ranks": ranks, "rng": rng}


# ---------------------------------------------------------------------------------------------
# the optimiser: damped Riemannian Newton on U(d) in the chart U <- exp(iA) U


def hermitian_basis(d: int) -> np.ndarray:
    """Basis E_a (a = 0..d^2-1) of the Hermitian d x d matrices in ``density.hermitian_from_vector``
    order: e_jj, then e_jl + e_lj and i(e_jl - e_lj) for j < l (row-major). Returns (d^2, d, d)."""
    n_off = d * (d - 1) // 2
    E = np.zeros((d * d, d, d), dtype=complex)
    E[np.arange(d), np.arange(d), np.arange(d)] = 1.0
    j, l = np.triu_indices(d, 1)
    k = d + np.arange(n_off)
    E[k, j, l] = E[k, l, j] = 1.0
    E[k + n_off, j, l], E[k + n_off, l, j] = 1j, -1j
    return E


def _coords(M: np.ndarray, d: int) -> np.ndarray:
    """Re tr(E_a M) for every basis element, for a batch (..., d, d) -> (..., d^2)."""
    j, l = np.triu_indices(d, 1)
    upper, lower = M[..., j, l], M[..., l, j]
    diag = np.diagonal(M, axis1=-2, axis2=-1).real
    return np.concatenate([diag, (upper + lower).real, (upper - lower).imag], axis=-1)


def _expi(A: np.ndarray) -> np.ndarray:
    """exp(iA) for Hermitian A (eigendecomposition)."""
    a, V = np.linalg.eigh(A)
    return (V * np.exp(1j * a)) @ V.conj().T


def loss_np(U: np.ndarray, rho: np.ndarray, sigma: np.ndarray) -> float:
    """||U rho U^dagger - sigma||_F^2, evaluated directly (numpy, complex128)."""
    R = U @ rho @ U.conj().T - sigma
    return float(np.sum(np.abs(R) ** 2))


def minimise_over_unitaries(rho: np.ndarray, sigma: np.ndarray, U0: np.ndarray, record_path: bool = False) -> dict:
    """Minimise ||U rho U^dagger - sigma||_F^2 over U(d) from U0 (no eigendecomposition of rho
    or sigma is used).

    Equivalent objective: h(U) = -tr(U rho~ U^dagger sigma~) with rho~, sigma~ the traceless parts
    normalised to unit Frobenius norm (the loss is tr rho^2 + tr sigma^2 - 2/d - 2 |rho~||sigma~| (-h);
    same minimisers, well scaled even for states near I/d). At the iterate U, with X = U rho~ U^dagger,
    the chart A -> exp(iA) U (A Hermitian, d^2 real coordinates x) gives

        h = -tr(XS) + x.g + x.H x / 2 + O(|x|^3),
        g_a = Re tr(E_a M), M = -i [X, S];   Q_ab = Re tr(E_a [[E_b, X], S]),  H = (Q + Q^T) / 2,

    and the step is x = -(H + mu I)^{-1} g with mu = |g| (Levenberg-Marquardt: gradient-like far
    from a critical point, Newton close to it, so convergence is quadratic), mu raised until
    H + mu I is positive definite (escapes saddles), then a backtracking (Armijo) line search.
    Stops when |g| < gtol or the line search cannot decrease h any more (rounding floor).

    **Returns:** dict with the final ``U``, its ``loss`` (evaluated directly), ``nit`` (Newton
    iterations), ``grad_norm`` at the end, and ``path`` (the iterates' U, if requested).
    """
    d = rho.shape[-1]
    eye = np.eye(d)
    rho_c = rho - np.trace(rho).real / d * eye  # the multiple of I cannot move: drop it
    sig_c = sigma - np.trace(sigma).real / d * eye
    path = [U0]
    if np.linalg.norm(rho_c) == 0.0 or np.linalg.norm(sig_c) == 0.0:  # every unitary is optimal
        return {"U": U0, "loss": loss_np(U0, rho, sigma), "nit": 0, "grad_norm": 0.0, "path": path}
    S = sig_c / np.linalg.norm(sig_c)
    E = hermitian_basis(d)  # (n, d, d)
    n = d * d
    U = U0.copy()
    X = U @ (rho_c / np.linalg.norm(rho_c)) @ U.conj().T
    h = -np.trace(X @ S).real
    nit, gnorm = 0, np.inf
    while nit < OPTIMIZER["maxiter"]:
        g = _coords(-1j * (X @ S - S @ X), d)  # (n,)
        gnorm = float(np.linalg.norm(g))
        if gnorm < OPTIMIZER["gtol"]:
            break
        C = E @ X - X @ E  # (n, d, d): [E_b, X]
        Q = _coords(C @ S - S @ C, d)  # (n, n): row b holds Re tr(E_a [[E_b, X], S])
        H = 0.5 * (Q + Q.T)
        mu = gnorm
        while True:  # smallest mu (doubling) that makes H + mu I positive definite
            try:
                L = np.linalg.cholesky(H + mu * np.eye(n))
                break
            except np.linalg.LinAlgError:
                mu *= 2.0
        step = -scipy.linalg.cho_solve((L, True), g)
        slope = float(g @ step)  # < 0: a descent direction
        t, accepted = 1.0, False
        while t > 1e-10:
            R = _expi(np.tensordot(t * step, E, axes=1))
            Xn = R @ X @ R.conj().T
            hn = -np.trace(Xn @ S).real
            if hn <= h + 1e-4 * t * slope:
                accepted = True
                break
            t *= 0.5
        if not accepted:  # no decrease left to find: at the rounding floor
            break
        U, X, h = R @ U, Xn, hn
        nit += 1
        if record_path:
            path.append(U)
    return {"U": U, "loss": loss_np(U, rho, sigma), "nit": nit, "grad_norm": gnorm, "path": path}


# ---------------------------------------------------------------------------------------------
# one pair -> one row


def _t(A: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(A)).to(torch.complex128)


def check_pair(seed: int, d: int, pair: int, n_starts: int, n_haar: int) -> dict:
    """Theorem S1 and Corollary S2 for one random pair: closed form vs optimiser vs U*."""
    p = random_pair(seed, d, pair)
    rho, sigma, rng = p["rho"], p["sigma"], p["rng"]
    rho_t, sigma_t = _t(rho), _t(sigma)

    # closed form and the aligning unitary (uwm.density, torch)
    closed = float(D.spectrum_mismatch(rho_t, sigma_t))
    U_star = D.aligning_unitary(rho_t, sigma_t)
    aligned = float(D.orbit_loss(U_star, rho_t, sigma_t))

    # numerical minimum over U(d), several Haar-random starts
    runs = [minimise_over_unitaries(rho, sigma, U0) for U0 in _haar(rng, d, n_starts)]
    losses = [r["loss"] for r in runs]
    best = int(np.argmin(losses))
    numerical = losses[best]
    at_min_tol = TOL["at_min"] + 1e-8 * closed

    # Corollary S1 on samples: Haar-random unitaries never go below the bound
    haar = np.array([loss_np(U, rho, sigma) for U in _haar(rng, d, n_haar)])

    # Corollary S2: orbit-projected target
    proj_t = D.orbit_projection(rho_t, sigma_t)
    proj = proj_t.numpy()
    s2_closed = float(D.spectrum_mismatch(rho_t, proj_t))
    s2_aligned = float(D.orbit_loss(D.aligning_unitary(rho_t, proj_t), rho_t, proj_t))
    s2_run = minimise_over_unitaries(rho, proj, _haar(rng, d))

    abs_err = abs(numerical - closed)
    return {
        "d": d, "pair": pair, "seed": seed, "kind": p["kind"],
        "rank_rho": p["ranks"][0], "rank_sigma": p["ranks"][1],
        "purity_rho": float(np.sum(np.abs(rho) ** 2)), "purity_sigma": float(np.sum(np.abs(sigma) ** 2)),
        "closed_form": closed,
        "numerical_min": numerical,
        "aligned_loss": aligned,
        "abs_err": abs_err,
        "rel_err": abs_err / closed if closed >= 1e-12 else None,
        "gap": numerical - closed,
        "aligned_abs_err": abs(aligned - closed),
        "n_starts": n_starts,
        "start_losses": losses,
        "iterations": [r["nit"] for r in runs],
        "iterations_best": runs[best]["nit"],
        "grad_norms": [r["grad_norm"] for r in runs],
        "n_starts_at_min": int(sum(abs(v - closed) <= at_min_tol for v in losses)),
        "n_haar": n_haar,
        "haar_loss_min": float(haar.min()),
        "haar_loss_mean": float(haar.mean()),
        "proj_distance_sq": float(D.hs_distance_sq(proj_t, sigma_t)),
        "s2_closed_form": s2_closed,
        "s2_aligned_loss": s2_aligned,
        "s2_numerical_min": s2_run["loss"],
        "s2_iterations": s2_run["nit"],
    }


def _check_many(args: list[tuple]) -> list[dict]:
    """Rows for a list of check_pair arguments, on one BLAS thread: with two threads a 256 x 256
    factorisation was 5x slower here, and one thread keeps the bits independent of the machine."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return [check_pair(*a) for a in args]


def _worker_init() -> None:
    torch.set_num_threads(1)


# ---------------------------------------------------------------------------------------------
# orbit picture (d = 2, Bloch ball)

_PAULI = np.array([[[0, 1], [1, 0]], [[0, -1j], [1j, 0]], [[1, 0], [0, -1]]], dtype=complex)


def bloch(rho: np.ndarray) -> list[float]:
    """Bloch vector r = (tr rho X, tr rho Y, tr rho Z) of a 2 x 2 density matrix."""
    return [float(np.trace(rho @ P).real) for P in _PAULI]


def _from_bloch(r) -> np.ndarray:
    return 0.5 * (np.eye(2) + np.einsum("i,ijk->jk", np.asarray(r, dtype=float), _PAULI))


def orbit_data(seed: int, n_samples: int = 300, n_path: int = 41) -> dict:
    """A fixed qubit pair: rho on a sphere of radius |r_rho| (its unitary orbit), sigma inside
    at another radius; loss on orbit samples, along the geodesic U(s) = U*^s from rho to
    U* rho U*^dagger, along an optimiser run, and as a function of the angle to r_sigma; plus
    one optimiser convergence trace per d in DIMS (``traces``).

    On the Bloch ball the loss is ||U rho U^dagger - sigma||_F^2 = |r - r_sigma|^2 / 2 and the
    closed form is (|r_rho| - |r_sigma|)^2 / 2.
    """
    rng = np.random.default_rng([seed, 2, 10**6])
    r_rho = 0.55 * np.array([np.sin(1.1) * np.cos(0.3), np.sin(1.1) * np.sin(0.3), np.cos(1.1)])
    r_sigma = 0.9 * np.array([np.sin(2.0) * np.cos(2.2), np.sin(2.0) * np.sin(2.2), np.cos(2.0)])
    rho, sigma = _from_bloch(r_rho), _from_bloch(r_sigma)
    rho_t, sigma_t = _t(rho), _t(sigma)
    U_star = D.aligning_unitary(rho_t, sigma_t).numpy()
    proj = D.orbit_projection(rho_t, sigma_t).numpy()

    samples = [U @ rho @ U.conj().T for U in _haar(rng, 2, n_samples)]
    # geodesic U(s) = W diag(e^{i s theta}) W^dagger from I to U*
    ev, W = np.linalg.eig(U_star)
    theta = np.angle(ev)
    Winv = np.linalg.inv(W)
    path_s = np.linspace(0.0, 1.0, n_path)
    path_U = [(W * np.exp(1j * s * theta)) @ Winv for s in path_s]
    run = minimise_over_unitaries(rho, sigma, _haar(rng, 2), record_path=True)
    # convergence traces, one start per dimension (the first full-rank pair of each d)
    traces = []
    for d in DIMS:
        pr = random_pair(seed, d, 0)
        cf = float(D.spectrum_mismatch(_t(pr["rho"]), _t(pr["sigma"])))
        tr = minimise_over_unitaries(pr["rho"], pr["sigma"], _haar(pr["rng"], d), record_path=True)
        traces.append({"d": d, "closed_form": cf,
                       "loss_minus_closed": [loss_np(U, pr["rho"], pr["sigma"]) - cf for U in tr["path"]]})
    angle = np.linspace(0.0, np.pi, 91)
    a, b = np.linalg.norm(r_rho), np.linalg.norm(r_sigma)
    return {
        "d": 2,
        "rho": bloch(rho), "sigma": bloch(sigma),
        "projection": bloch(proj), "optimum": bloch(U_star @ rho @ U_star.conj().T),
        "radius_rho": float(a), "radius_sigma": float(b),
        "closed_form": float(D.spectrum_mismatch(rho_t, sigma_t)),
        "samples": [bloch(X) for X in samples],
        "sample_loss": [loss_np(np.eye(2), X, sigma) for X in samples],
        "geodesic": {"s": path_s.tolist(),
                     "bloch": [bloch(U @ rho @ U.conj().T) for U in path_U],
                     "loss": [loss_np(U, rho, sigma) for U in path_U]},
        "optimizer": {"bloch": [bloch(U @ rho @ U.conj().T) for U in run["path"]],
                      "loss": [loss_np(U, rho, sigma) for U in run["path"]]},
        "traces": traces,
        "angle_curve": {"angle": angle.tolist(),
                        "loss": ((a**2 + b**2 - 2 * a * b * np.cos(angle)) / 2).tolist()},
    }


# ---------------------------------------------------------------------------------------------
# experiment entry point


def _summary(rows: list[dict]) -> list[dict]:
    out = []
    for d in sorted({r["d"] for r in rows}):
        rs = [r for r in rows if r["d"] == d]
        rel = [r["rel_err"] for r in rs if r["rel_err"] is not None]
        s = {
            "d": d,
            "n_pairs": len(rs),
            "max_abs_err": max(r["abs_err"] for r in rs),
            "max_rel_err": max(rel) if rel else None,
            "max_aligned_abs_err": max(r["aligned_abs_err"] for r in rs),
            "min_gap": min(r["gap"] for r in rs),
            "min_haar_excess": min(r["haar_loss_min"] - r["closed_form"] for r in rs),
            "max_s2_closed_form": max(r["s2_closed_form"] for r in rs),
            "max_s2_aligned_loss": max(r["s2_aligned_loss"] for r in rs),
            "max_s2_numerical_min": max(r["s2_numerical_min"] for r in rs),
            "frac_starts_at_min": sum(r["n_starts_at_min"] for r in rs) / sum(r["n_starts"] for r in rs),
            "median_iterations": float(np.median([i for r in rs for i in r["iterations"]])),
            "max_iterations": max(i for r in rs for i in r["iterations"]),
            "closed_form_range": [min(r["closed_form"] for r in rs), max(r["closed_form"] for r in rs)],
        }
        s["held"] = bool(
            s["max_abs_err"] < TOL["numerical_abs"]
            and s["max_aligned_abs_err"] < TOL["aligned_abs"]
            and s["min_gap"] > -TOL["gap_neg"]
            and s["min_haar_excess"] > -TOL["gap_neg"]
            and max(s["max_s2_closed_form"], s["max_s2_aligned_loss"]) < TOL["s2"]
            and s["max_s2_numerical_min"] < TOL["numerical_abs"]
        )
        out.append(s)
    return out


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    """The registry's entry point: `check` at the profile's budget, with the command's jobs (the
    theorem trains nothing and reads no universe)."""
    return check(prof.name, seeds, runner.jobs)


def check(profile: str = "paper", seeds: list[int] | None = None, jobs: int = 1) -> dict:
    """Run the theorem check. Returns the JSON-able payload ``{"config", "rows", "summary", "orbit"}``.

    **Arguments:**
    - profile: "paper" (200 / 200 / 50 pairs for d = 2 / 4 / 16) or "smoke" (a few per d).
    - seeds: one or more seeds (default [0]); every seed gets its own set of pairs.
    - jobs: worker processes (results do not depend on it: each pair has its own generator).

    **Returns:** dict with ``seeds`` (as used), ``config`` (everything that shapes the numbers), ``rows`` (one per
    pair: the ground truth), ``summary`` (one per d, computed from the rows) and ``orbit``
    (the qubit picture, from the first seed).
    """
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; expected one of {sorted(PROFILES)}")
    seeds = [0] if not seeds else [int(s) for s in seeds]
    prof = PROFILES[profile]
    tasks = [(seed, d, pair, prof["n_starts"][d], prof["n_haar"])
             for seed in seeds for d in DIMS for pair in range(prof["n_pairs"][d])]
    if jobs > 1:
        import concurrent.futures
        import multiprocessing

        chunks = [tasks[i::jobs] for i in range(jobs)]
        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"),
                                                    initializer=_worker_init) as ex:
            parts = list(ex.map(_check_many, chunks))
        rows = sorted((r for part in parts for r in part), key=lambda r: (seeds.index(r["seed"]), r["d"], r["pair"]))
    else:
        rows = _check_many(tasks)
    return {
        "seeds": seeds,
        "config": {
            "profile": profile,
            "seeds": seeds,
            "dims": list(DIMS),
            "n_pairs": {str(d): prof["n_pairs"][d] for d in DIMS},
            "n_starts": {str(d): prof["n_starts"][d] for d in DIMS},
            "n_haar": prof["n_haar"],
            "kinds": list(KINDS),
            "near_mixed_eps": NEAR_MIXED_EPS,
            "optimizer": dict(OPTIMIZER, chart="U <- exp(iA) U, A Hermitian (d^2 reals), re-centred every step",
                              start="Haar-random U0 per start",
                              objective="-tr(U rho~ U^dag sigma~), traceless parts at unit norm (same minimisers)",
                              damping="mu = |g|, doubled until H + mu I is positive definite; Armijo backtracking",
                              dtype="float64/complex128", blas_threads=1),
            "tolerances": dict(TOL),
        },
        "rows": rows,
        "summary": _summary(rows),
        "orbit": orbit_data(seeds[0]),
    }


# ---------------------------------------------------------------------------------------------
