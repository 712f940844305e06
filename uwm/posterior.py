"""The exact belief: the posterior over the spring's hidden state (x, v) given the tokens and
actions, by a grid (histogram) filter.

The spring is linear with Gaussian process noise on v, and a token says only which position
bin x lies in, so the posterior has no closed form (a uniform prior cut by bins) but is exact
on a grid. One step of `uwm.env.step` is three maps of the density p(x, v), each applied
spectrally along one axis, so no interpolation blurs the density step after step:

1. v ← v + Δt(−ω²x − c·v + F(a))  a shear along v (a scaling by 1 − cΔt with damping);
2. v ← v + σε                      a Gaussian convolution along v;
3. x ← x + Δt·v                    a shear along x.

An observed token multiplies p by the share of each x cell inside the token's bin (the edge
bins reach to infinity, as `uwm.env.tokenize` clips). The shifts are linear and keep the
moments exact; the density is not clipped at its small negative ringing (see `_clean`). The grid must hold all the mass: a shear
is a circular shift, so mass leaving the grid would wrap round; `GridFilter.check` refuses a
grid that lost more than a tolerance of mass at its border.

`tests/test_posterior.py` checks the filter against a Kalman filter on the linear-Gaussian
special case (a Gaussian prior and a Gaussian position observation instead of a bin).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .env import ACTIONS, EnvConfig


@dataclass(frozen=True)
class Grid:
    """A regular grid of cell centres over [−x_max, x_max] × [−v_max, v_max]."""

    nx: int = 384
    """cells along x. 192 over ±2.5 already matches the Kalman filter to 1e-8 on a Gaussian
    (tests/test_posterior.py; 128 over ±3 is 11 % off in the posterior std), but the thinnest
    binned posteriors need 384 for their covariance to keep the blind rollout's invariant
    (det Σ never falls)"""
    nv: int = 384
    """cells along v"""
    x_max: float = 2.5
    """half-width in x: must hold the states (action-free spring: |x| ≤ 1.7)"""
    v_max: float = 4.5
    """half-width in v (action-free spring: |v| ≤ ω·1.7 ≈ 3.4)"""

    @property
    def x(self) -> np.ndarray:
        return -self.x_max + (np.arange(self.nx) + 0.5) * self.dx

    @property
    def v(self) -> np.ndarray:
        return -self.v_max + (np.arange(self.nv) + 0.5) * self.dv

    @property
    def dx(self) -> float:
        return 2 * self.x_max / self.nx

    @property
    def dv(self) -> float:
        return 2 * self.v_max / self.nv


def _overlap(centres: np.ndarray, width: float, lo, hi) -> np.ndarray:
    """Share of each cell [c − w/2, c + w/2] inside [lo, hi] (broadcasts over lo, hi)."""
    a = np.maximum(centres - width / 2, lo)
    b = np.minimum(centres + width / 2, hi)
    return np.clip(b - a, 0, None) / width


def _shift(p: np.ndarray, shift: np.ndarray, axis: int, width: float, sigma: float = 0.0,
           index: np.ndarray | None = None) -> np.ndarray:
    """p(·) moved by `shift` (in units of the axis, broadcast against p with the axis of length
    1) along `axis`, by the Fourier shift theorem; with sigma > 0 also convolved with
    N(0, sigma²) along that axis. With `index` (N,), row i of p moves by `shift[index[i]]`: a
    shift that many rows share (one per action) becomes a phase once, not once per row."""
    n = p.shape[axis]
    k = 2 * np.pi * np.fft.rfftfreq(n, d=width)  # angular wavenumbers
    shape = [1] * p.ndim
    shape[axis] = len(k)
    k = k.reshape(shape)
    phase = np.exp(-1j * k * shift)
    if index is not None:
        phase = phase[index]
    P = np.fft.rfft(p, axis=axis)
    P *= phase
    if sigma > 0:
        P *= np.exp(-0.5 * (k * sigma) ** 2)
    return np.fft.irfft(P, n=n, axis=axis)


class GridFilter:
    """Batched exact filtering of the spring: densities of shape (N, nx, nv), one per sequence,
    as probability masses per cell (each sums to 1)."""

    def __init__(self, env: EnvConfig = EnvConfig(), grid: Grid = Grid()):
        self.env, self.grid = env, grid
        e = env
        edges = np.linspace(-e.bin_range, e.bin_range, e.n_bins + 1)
        edges[0], edges[-1] = -np.inf, np.inf  # the edge bins take every clipped position
        self._bins = _overlap(grid.x[None, :], grid.dx, edges[:-1, None], edges[1:, None])  # (bins, nx)

    # -- the three parts of the filter --------------------------------------------------------
    def prior(self, n: int) -> np.ndarray:
        """x_0, v_0 ~ U[−r, r] each (`EnvConfig.init_range`), cell-averaged."""
        r, g = self.env.init_range, self.grid
        p = _overlap(g.x, g.dx, -r, r)[:, None] * _overlap(g.v, g.dv, -r, r)[None, :]
        return np.broadcast_to(p / p.sum(), (n, g.nx, g.nv)).copy()

    def predict(self, p: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """One step of `uwm.env.step` under (N,) action indices."""
        e, g = self.env, self.grid
        # the complex exponential of the v shift cost half the filter's time when every row had
        # its own; the drift depends on the row only through its action, so one per action
        acts, index = np.unique(np.asarray(actions), return_inverse=True)
        force = e.force_scale * e.action_strength * ACTIONS[acts]  # (U,), U distinct actions
        scale = 1 - e.dt * e.damping
        if scale != 1:  # v ← scale·v: resample the v axis by a cubic spline (no shift theorem)
            from scipy.interpolate import CubicSpline

            p = self._clean(np.nan_to_num(CubicSpline(g.v, p, axis=2, extrapolate=False)(g.v / scale)))
        drift = e.dt * (-(e.omega ** 2) * g.x[None, :, None] + force[:, None, None])  # (U, nx, 1)
        p = _shift(p, drift, axis=2, width=g.dv, sigma=e.process_noise, index=index.reshape(-1))
        p = _shift(p, e.dt * g.v[None, None, :], axis=1, width=g.dx)
        return self._clean(p)

    def update(self, p: np.ndarray, likelihood_x: np.ndarray) -> np.ndarray:
        """Bayes' rule with a likelihood of x alone, (N, nx)."""
        p = p * likelihood_x[:, :, None]
        z = p.sum(axis=(1, 2), keepdims=True)
        if (z <= 0).any():
            raise ValueError("an observation has zero probability under the filter's prediction; "
                             "the grid is too coarse or does not hold the state")
        return p / z

    def token_likelihood(self, tokens: np.ndarray) -> np.ndarray:
        """(N, nx): the share of each x cell inside the bin of each token."""
        return self._bins[np.asarray(tokens)]

    @staticmethod
    def _clean(p: np.ndarray) -> np.ndarray:
        # No clipping: the spectral shift rings slightly (negative lobes) at the sharp edges of
        # the bins and the prior, but it is linear and keeps every moment exact; clipping the
        # lobes would bias the posterior's spread up by 10-40 % (tests/test_posterior.py).
        return p / p.sum(axis=(1, 2), keepdims=True)

    # -- whole sequences ------------------------------------------------------------------------
    def filter(self, tokens: np.ndarray, actions: np.ndarray, horizon: int = 0,
               future_actions: np.ndarray | None = None) -> list[np.ndarray]:
        """Posteriors of the last context step given tokens (N, T) and actions (N, ≥ T−1), then
        `horizon` predictive steps with no observation (under `future_actions`, (N, horizon)):
        [p(s_{T−1} | o≤T−1), p(s_T | o≤T−1), …]. Masked tokens carry no likelihood."""
        N, T = tokens.shape
        p = self.prior(N)
        for j in range(T):
            if j > 0:
                p = self.predict(p, actions[:, j - 1])
            seen = tokens[:, j] != self.env.mask_token
            if seen.any():
                lik = np.ones((N, self.grid.nx))
                lik[seen] = self.token_likelihood(tokens[seen, j])
                p = self.update(p, lik)
        out = [p]
        for k in range(horizon):
            p = self.predict(p, future_actions[:, k])
            out.append(p)
        return out

    @staticmethod
    def border_mass(p: np.ndarray) -> np.ndarray:
        """Per sequence, the (signed) mass in the grid's outermost rows and columns."""
        return p[:, [0, -1], :].sum(axis=(1, 2)) + p[:, :, [0, -1]].sum(axis=(1, 2))

    def defects(self, p: np.ndarray, tol: float = 1e-3) -> np.ndarray:
        """Per sequence, whether the grid failed to resolve its density: more than `tol` of its
        mass in the outermost cells (mass that would wrap round, or ringing that reached the
        border), or a variance of x or v that is not positive (a density so sharp that the
        grid's ringing dominates it)."""
        edge = self.border_mass(p)
        px, pv = p.sum(2), p.sum(1)
        g = self.grid
        vx = px @ g.x**2 - (px @ g.x) ** 2
        vv = pv @ g.v**2 - (pv @ g.v) ** 2
        return (np.abs(edge) > tol) | (vx <= 0) | (vv <= 0)

    def check(self, p: np.ndarray, tol: float = 1e-3) -> None:
        """Refuse densities with more than `tol` of their mass in the outermost cells (they
        would wrap round under the next shear). The spectral ringing alone puts up to ~1e-4
        there (signed) on the package's spring, ten times below `tol`."""
        edge = self.border_mass(p)
        if edge.max() > tol:
            raise ValueError(f"{edge.max():.1e} of a posterior's mass lies at the grid's border; "
                             "enlarge Grid.x_max / v_max")


def moments(p: np.ndarray, grid: Grid) -> dict[str, np.ndarray]:
    """Posterior mean and standard deviation of x and v, their correlation, and the entropy of
    the posterior's covariance Σ, ½ log((2πe)² det Σ) (nats), per sequence. All read the
    filter's signed density, whose moments are exact; a differential entropy of the density
    itself would read its ringing (`_clean`), so the covariance's is used."""
    px, pv = p.sum(2), p.sum(1)
    mx, mv = px @ grid.x, pv @ grid.v
    vx = np.clip(px @ grid.x**2 - mx**2, 1e-300, None)
    vv = np.clip(pv @ grid.v**2 - mv**2, 1e-300, None)
    cxv = np.einsum("nij,i,j->n", p, grid.x, grid.v) - mx * mv
    det = np.clip(vx * vv - cxv**2, 1e-300, None)
    return {"mean_x": mx, "mean_v": mv, "std_x": np.sqrt(vx), "std_v": np.sqrt(vv),
            "corr_xv": cxv / np.sqrt(vx * vv), "entropy": 0.5 * np.log((2 * np.pi * np.e) ** 2 * det)}


def kalman(env: EnvConfig, m0: np.ndarray, P0: np.ndarray, obs: np.ndarray, obs_std: float,
           actions: np.ndarray):
    """The reference for the linear-Gaussian case: a Kalman filter of one sequence of position
    observations `obs` (T,) (NaN where unobserved) with noise `obs_std`, under action indices
    (T−1,). Returns the mean (2,) and covariance (2, 2) of (x, v) at the last step."""
    e = env
    c = 1 - e.dt * e.damping
    # v' = c·v − Δt ω² x + Δt F + ε ; x' = x + Δt v'
    A = np.array([[1 - e.dt**2 * e.omega**2, e.dt * c], [-e.dt * e.omega**2, c]])
    G = np.array([e.dt, 1.0])
    Q = e.process_noise**2 * np.outer(G, G)
    H = np.array([[1.0, 0.0]])
    m, P = np.asarray(m0, float), np.asarray(P0, float)
    for j, y in enumerate(obs):
        if j > 0:
            F = e.dt * e.force_scale * e.action_strength * ACTIONS[actions[j - 1]]
            m = A @ m + G * F
            P = A @ P @ A.T + Q
        if np.isfinite(y):
            S = H @ P @ H.T + obs_std**2
            K = P @ H.T / S
            m = m + (K * (y - H @ m)).ravel()
            P = P - K @ H @ P
    return m, P
