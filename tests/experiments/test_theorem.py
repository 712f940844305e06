"""Experiment 00 (uwm.experiments.theorem) in the smoke profile, its optimiser, and the drawings of uwm.diagrams."""

import json

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from uwm import density as D  # noqa: E402
from uwm import diagrams  # noqa: E402
from uwm.experiments.theorem import compute as theorem  # noqa: E402
from uwm.experiments.theorem import plots as theorem_plots  # noqa: E402
from uwm.experiments.theorem import prose as theorem_prose  # noqa: E402


@pytest.fixture(scope="module")
def smoke():
    return theorem.check("smoke", [0])


# --------------------------------------------------------------------------------------------
# the experiment


def test_smoke_payload_schema(smoke):
    for key in theorem.REQUIRED:
        assert key in smoke
    json.dumps(smoke, allow_nan=False)  # JSON-able, no NaN/inf
    cfg = smoke["config"]
    assert cfg["profile"] == "smoke" and cfg["seeds"] == [0]
    dims = sorted({r["d"] for r in smoke["rows"]})
    assert dims == [2, 4, 16] == [s["d"] for s in smoke["summary"]]
    for d in dims:
        rs = [r for r in smoke["rows"] if r["d"] == d]
        assert len(rs) == cfg["n_pairs"][str(d)]
        assert {r["kind"] for r in rs} == set(theorem.KINDS)
        assert all(len(r["start_losses"]) == r["n_starts"] == cfg["n_starts"][str(d)] for r in rs)
    orbit = smoke["orbit"]
    for key in ("rho", "sigma", "projection", "optimum", "samples", "geodesic", "traces", "angle_curve"):
        assert key in orbit
    assert [t["d"] for t in orbit["traces"]] == dims


def test_smoke_numerical_minimum_matches_closed_form(smoke):
    for s in smoke["summary"]:
        assert s["max_abs_err"] < 1e-6, s
        assert s["max_aligned_abs_err"] < 1e-10, s
        assert s["min_gap"] > -1e-12, s  # never below the bound beyond rounding
        assert s["min_haar_excess"] >= -1e-12, s
        assert s["max_s2_closed_form"] < 1e-10 and s["max_s2_numerical_min"] < 1e-10, s
        assert s["held"]
    for r in smoke["rows"]:
        assert abs(r["numerical_min"] - r["closed_form"]) < 1e-6
        assert abs(r["aligned_loss"] - r["closed_form"]) < 1e-10
        assert min(r["start_losses"]) == r["numerical_min"]
        assert r["closed_form"] > 0  # the S1 pairs are never isospectral (that is S2's case)


def test_orbit_projection_is_nearest_orbit_point(smoke):
    for r in smoke["rows"]:
        assert abs(r["proj_distance_sq"] - r["closed_form"]) < 1e-12
    orbit = smoke["orbit"]
    np.testing.assert_allclose(orbit["projection"], orbit["optimum"], atol=1e-12)
    radius = np.linalg.norm(orbit["projection"])
    assert abs(radius - orbit["radius_rho"]) < 1e-12  # on rho's orbit ...
    cos = np.dot(orbit["projection"], orbit["sigma"]) / (radius * orbit["radius_sigma"])
    assert abs(cos - 1) < 1e-12  # ... in sigma's direction
    assert abs(orbit["closed_form"] - (orbit["radius_rho"] - orbit["radius_sigma"]) ** 2 / 2) < 1e-14
    assert min(orbit["sample_loss"]) >= orbit["closed_form"] - 1e-14
    assert abs(orbit["geodesic"]["loss"][-1] - orbit["closed_form"]) < 1e-12


def test_summary_flags_a_wrong_closed_form(smoke):
    rows = [dict(r) for r in smoke["rows"]]
    rows[0]["abs_err"] = 1e-3  # as if the optimiser had missed the closed form
    assert not theorem._summary(rows)[0]["held"]
    assert "failed" in theorem_prose.summary_markdown(dict(smoke, summary=theorem._summary(rows)))


def test_check_pair_is_deterministic():
    a = theorem.check_pair(7, 4, 1, 2, 4)
    b = theorem.check_pair(7, 4, 1, 2, 4)
    assert a == b
    assert theorem.check_pair(8, 4, 1, 2, 4)["closed_form"] != a["closed_form"]


def test_notebook_helpers(smoke):
    header, rows = theorem_plots.summary_table(smoke)
    assert len(rows) == 3 and all(len(r) == len(header) for r in rows)
    assert all(isinstance(c, str) for r in rows for c in r)
    text = theorem_prose.summary_markdown(smoke)
    assert "held" in text and "Smoke profile" in text


# --------------------------------------------------------------------------------------------
# the optimiser's ingredients against references


def test_hermitian_basis_matches_density_layout():
    d = 5
    x = np.random.default_rng(0).standard_normal(d * d)
    A = np.tensordot(x, theorem.hermitian_basis(d), axes=1)
    ref = D.hermitian_from_vector(torch.from_numpy(x), d).numpy()
    np.testing.assert_allclose(A, ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(theorem._coords(A[None], d)[0] / np.r_[np.ones(d), 2 * np.ones(d * d - d)],
                               x, rtol=0, atol=1e-14)  # Re tr(E_a A): diag weight 1, off-diagonal 2


def test_chart_gradient_and_hessian_match_finite_differences():
    # h(x) = -tr(e^{iA} X e^{-iA} S): the g and H used by the Newton step, vs central differences
    d = 3
    rng = np.random.default_rng(1)
    X, S = theorem._state(rng, d, d), theorem._state(rng, d, d)
    E = theorem.hermitian_basis(d)

    def h(x):
        R = theorem._expi(np.tensordot(x, E, axes=1))
        return -np.trace(R @ X @ R.conj().T @ S).real

    g = theorem._coords(-1j * (X @ S - S @ X), d)
    C = E @ X - X @ E
    Q = theorem._coords(C @ S - S @ C, d)
    H = 0.5 * (Q + Q.T)
    eps, n = 1e-4, d * d
    I = np.eye(n)
    g_fd = np.array([(h(eps * I[a]) - h(-eps * I[a])) / (2 * eps) for a in range(n)])
    H_fd = np.array([[(h(eps * (I[a] + I[b])) - h(eps * (I[a] - I[b])) - h(eps * (I[b] - I[a]))
                       + h(-eps * (I[a] + I[b]))) / (4 * eps**2) for b in range(n)] for a in range(n)])
    np.testing.assert_allclose(g, g_fd, rtol=0, atol=1e-8)
    np.testing.assert_allclose(H, H_fd, rtol=0, atol=1e-6)


def test_optimiser_reaches_the_bound_from_a_random_start():
    rng = np.random.default_rng(2)
    rho, sigma = theorem._state(rng, 8, 8), theorem._state(rng, 8, 3)
    run = theorem.minimise_over_unitaries(rho, sigma, theorem._haar(rng, 8))
    U = run["U"]
    np.testing.assert_allclose(U.conj().T @ U, np.eye(8), rtol=0, atol=1e-12)
    cf = D.spectrum_mismatch(torch.from_numpy(rho), torch.from_numpy(sigma)).item()
    assert abs(run["loss"] - cf) < 1e-12 and run["nit"] < 60
    assert theorem.loss_np(np.eye(8), rho, sigma) > cf + 1e-3  # the start was not already optimal


# --------------------------------------------------------------------------------------------
# drawings


@pytest.mark.parametrize("make, n_axes", [(diagrams.concept_figure, 2), (diagrams.architecture_figure, 1)])
def test_fig1_drawings(make, n_axes):
    fig = make()
    assert isinstance(fig, Figure) and len(fig.axes) == n_axes
    FigureCanvasAgg(fig).draw()  # mathtext and layout render without error


def test_theorem_panels(smoke):
    fig = theorem_plots.theorem_figure(smoke)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    FigureCanvasAgg(fig).draw()
    fig = theorem_plots.orbit_figure(smoke["orbit"])
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    # the Bloch ball is drawn in 2-D from diagrams.bloch_view (mplot3d's BLAS projection moved
    # pixels between CPUs): its geodesic is the projected one
    assert fig.axes[0].name == "rectilinear"
    geo = diagrams.bloch_view(smoke["orbit"]["geodesic"]["bloch"])
    assert any(np.array_equal(line.get_xydata(), geo) for line in fig.axes[0].lines)
    FigureCanvasAgg(fig).draw()
