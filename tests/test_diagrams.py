"""fig_s0_orbit is drawn from our own float64 projection, so its bytes do not depend on the CPU.

mplot3d projected the Bloch ball through BLAS (np.dot); selecting another OpenBLAS kernel
(OPENBLAS_CORETYPE) moved pixels, which is how a fresh clone on another machine changed the
committed figure. The test renders in subprocesses under different BLAS kernels and thread
counts and compares the PNG bytes.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from uwm import diagrams, paths

RENDER = """
import hashlib, json, sys, tempfile, matplotlib
matplotlib.use("Agg")
from pathlib import Path
from uwm import paths, style
from uwm.experiments.theorem import plots as theorem_plots
style.apply()
fig = theorem_plots.orbit_figure(json.loads((paths.DATA / "theorem.json").read_text())["orbit"])
with tempfile.TemporaryDirectory() as tmp:  # saved exactly as `make figures` saves it
    for f in style.save_figure(fig, "ours_fig_orbit", tmp):
        print(f.suffix[1:], hashlib.sha256(f.read_bytes()).hexdigest())
"""


def _render(**env):
    out = subprocess.run([sys.executable, "-c", RENDER], capture_output=True, text=True, timeout=120,
                         env={**os.environ, **env}, cwd=paths.ROOT)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.mark.timeout(300)
def test_orbit_render_is_identical_across_blas_kernels_and_threads():
    base = _render(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    assert _render(OMP_NUM_THREADS="2", OPENBLAS_NUM_THREADS="2", OPENBLAS_CORETYPE="Prescott") == base


def test_committed_orbit_figure_is_what_this_machine_draws():
    """The committed PNG equals a fresh render here (make figures leaves git clean)."""
    committed = hashlib.sha256((paths.FIGURES / "ours_fig_orbit.png").read_bytes()).hexdigest()
    assert f"png {committed}" in _render()


def test_projection_absorbs_last_bit_differences():
    orbit = json.loads((paths.DATA / "theorem.json").read_text())["orbit"]
    pts = np.array([*orbit["samples"], *orbit["geodesic"]["bloch"], orbit["rho"], orbit["sigma"], orbit["optimum"]])
    view = diagrams.bloch_view(pts)
    assert np.array_equal(view, diagrams.bloch_view(np.nextafter(pts, np.inf)))
    assert np.array_equal(view, diagrams.bloch_view(np.nextafter(pts, -np.inf)))


def test_projection_is_the_camera_of_mplot3d():
    # looking from azimuth 150°, elevation 22°: the z axis points up, the eye direction vanishes
    e, a = np.deg2rad(22.0), np.deg2rad(150.0)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    assert np.allclose(diagrams.bloch_view(eye), 0, atol=1e-9)
    up = diagrams.bloch_view([0.0, 0.0, 1.0])
    assert up[0] == 0 and np.isclose(up[1], np.cos(e))
