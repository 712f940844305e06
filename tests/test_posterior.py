"""The grid filter (uwm.posterior) against references: a Kalman filter on the linear-Gaussian
special case, rejection sampling on the binned spring, and the entropy of a Gaussian."""
import numpy as np
import pytest

from uwm import posterior as P
from uwm.env import EnvConfig, sample_actions, step, tokenize, trajectories


def _gaussian_grid(grid, m, C):
    X, V = np.meshgrid(grid.x, grid.v, indexing="ij")
    d = np.stack([X - m[0], V - m[1]], -1)
    q = np.exp(-0.5 * np.einsum("...i,ij,...j->...", d, np.linalg.inv(C), d))
    return q / q.sum()


@pytest.mark.parametrize("damping, atol, rtol", [(0.0, 1e-5, 1e-4),   # the package's spring: spectral, exact
                                                 (0.3, 5e-3, 5e-3)])  # damping resamples v linearly
def test_grid_filter_equals_kalman_on_the_linear_gaussian_case(damping, atol, rtol):
    env = EnvConfig(damping=damping)
    grid = P.Grid()
    f = P.GridFilter(env, grid)
    rng = np.random.default_rng(0)
    m0, C0 = np.array([0.3, -0.5]), np.diag([0.3**2, 0.5**2])
    T, r = 15, 0.1
    actions = sample_actions(rng, (T - 1,))
    x = rng.multivariate_normal(m0, C0)
    obs = np.full(T, np.nan)
    xv = x.copy()
    for j in range(T):
        if j:
            xv = np.array(step(env, xv[0], xv[1], actions[j - 1], rng))
        if j % 3 == 0:
            obs[j] = xv[0] + r * rng.standard_normal()
    p = _gaussian_grid(grid, m0, C0)[None]
    for j in range(T):
        if j:
            p = f.predict(p, actions[j - 1:j])
        if np.isfinite(obs[j]):
            p = f.update(p, np.exp(-0.5 * ((grid.x - obs[j]) / r) ** 2)[None])
    f.check(p)
    m, C = P.kalman(env, m0, C0, obs, r, actions)
    mo = P.moments(p, grid)
    np.testing.assert_allclose([mo["mean_x"][0], mo["mean_v"][0]], m, atol=atol)
    np.testing.assert_allclose([mo["std_x"][0], mo["std_v"][0]], np.sqrt(np.diag(C)), rtol=rtol)
    # and the entropy of that (Gaussian) posterior
    np.testing.assert_allclose(mo["entropy"][0], 0.5 * np.log((2 * np.pi * np.e) ** 2 * np.linalg.det(C)),
                               atol=2e-3 + 2 * rtol)


def test_grid_filter_matches_rejection_sampling_on_the_binned_spring():
    env, T = EnvConfig(), 7  # tokens at 0, 3, 6
    rng = np.random.default_rng(1)
    M = 400_000
    x = rng.uniform(-env.init_range, env.init_range, M)
    v = rng.uniform(-env.init_range, env.init_range, M)
    actions = sample_actions(rng, (T - 1,))
    xs = [x]
    for j in range(T - 1):
        x, v = step(env, x, v, np.full(M, actions[j]), rng)
        xs.append(x)
    tok = tokenize(env, np.stack(xs, 1))
    target = tok[0]  # the first sample's own sequence
    keep = (tok == target).all(1)
    assert keep.sum() > 1000
    f = P.GridFilter(env)
    p = f.filter(target[None], actions[None])[0]
    f.check(p)
    mo = P.moments(p, f.grid)
    vk = v[keep]
    se = vk.std() / np.sqrt(len(vk))
    assert abs(mo["mean_v"][0] - vk.mean()) < 4 * se + 5e-3
    np.testing.assert_allclose(mo["std_v"][0], vk.std(), rtol=0.03)
    np.testing.assert_allclose(mo["mean_x"][0], x[keep].mean(), atol=4 * x[keep].std() / np.sqrt(keep.sum()) + 5e-3)


def _passive_tokens(env, n: int, seed: int) -> np.ndarray:
    """Tokens of the 15 context steps of `n` action-free trajectories started in [−1, 1]²."""
    rng = np.random.default_rng(seed)
    x, v = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    xs = [x]
    for _ in range(14):
        x, v = step(env, x, v, np.full(n, 2), rng)
        xs.append(x)
    return tokenize(env, np.stack(xs, 1))


def test_horizon_steps_spread_the_belief_and_keep_the_mass():
    env = EnvConfig()
    f = P.GridFilter(env)
    tok = _passive_tokens(env, 4, 2)
    act = np.full((4, 19), 2)
    ps = f.filter(tok, act, horizon=5, future_actions=act[:, 14:])
    assert len(ps) == 6
    for p in ps:
        np.testing.assert_allclose(p.sum(axis=(1, 2)), 1.0)
    h = [P.moments(p, f.grid)["entropy"] for p in ps]
    assert (h[-1] > h[0]).all()  # no observation: uncertainty grows


def test_covariance_entropy_does_not_fall_along_a_blind_rollout():
    """With no observation, Σ' = A Σ Aᵀ + Q, where det A = 1 (the spring's step is symplectic,
    no damping) and Q ⪰ 0, so det Σ, and the covariance entropy, cannot fall from one step to
    the next. The default grid keeps that on all but the thinnest posteriors, which notebook 09
    excludes by this very test (`belief.compute.exact_posterior`); 192 cells a side broke it on
    about a third of the held-out sequences."""
    from uwm.env import trajectories
    from uwm.experiments.belief.compute import ENTROPY_TOL, exact_posterior

    env = EnvConfig()
    n = 20
    b = trajectories(env, n, env.t_now + 6, np.random.default_rng(7), passive=True)  # as notebook 09 draws them
    moments, why = exact_posterior(env, b)
    assert why["defect"].sum() + why["entropy_falls"].sum() <= 0.05 * n
    ok = ~(why["defect"] | why["entropy_falls"])
    dh = np.diff([m["entropy"][ok] for m in moments], axis=0)
    assert dh.min() >= -ENTROPY_TOL and (dh.sum(0) > 0).all()  # and it does grow over five steps
    coarse = exact_posterior(env, b, P.Grid(nx=192, nv=192))[1]
    assert coarse["defect"].sum() + coarse["entropy_falls"].sum() > 0.1 * n  # why the default is finer


def test_a_grid_too_small_for_the_state_is_refused():
    f = P.GridFilter(EnvConfig(), P.Grid(nx=64, nv=64, x_max=1.4, v_max=1.4))
    p = f.prior(1)
    with pytest.raises(ValueError, match="enlarge Grid"):
        f.check(p)


def test_defects_flag_sequences_the_grid_cannot_resolve_and_pass_ordinary_ones():
    env = EnvConfig()
    small = P.GridFilter(env, P.Grid(nx=64, nv=64, x_max=1.4, v_max=1.4))
    assert small.defects(small.prior(2)).all()  # mass at the border
    f = P.GridFilter(env)
    p = f.filter(_passive_tokens(env, 8, 3), np.full((8, 14), 2))[0]
    assert not f.defects(p).any()
    spike = np.zeros((1, f.grid.nx, f.grid.nv))
    spike[0, 96, 96], spike[0, 96, 97], spike[0, 96, 95] = 1.0, -0.6, -0.6  # ringing that dominates
    assert f.defects(spike / spike.sum()).all()  # a non-positive variance


def test_each_row_of_a_batch_moves_under_its_own_action():
    # predict turns the shift into a phase once per distinct action and hands each row its
    # own: a batch of mixed actions must filter every row as if it were alone
    env = EnvConfig()
    f = P.GridFilter(env, P.Grid(nx=128, nv=128))
    b = trajectories(env, 6, 9, np.random.default_rng(3), passive=False)
    tokens, actions, future = b.tokens[:, :7], b.actions[:, :6], b.actions[:, 6:8]
    assert len(np.unique(actions[:, 0])) > 2  # the batch mixes actions at one step
    batch = f.filter(tokens, actions, horizon=2, future_actions=future)
    for i in range(len(tokens)):
        alone = f.filter(tokens[i:i + 1], actions[i:i + 1], horizon=2, future_actions=future[i:i + 1])
        for p, q in zip(batch, alone):
            np.testing.assert_allclose(p[i], q[0], rtol=0, atol=1e-15)
