"""Experiment 00 · Theorem S1 / Corollary S2: the notebook's closing text, built from the data."""
from __future__ import annotations

CAPTIONS = {
    "fig1a_concept": "From point latents to belief latents. Top: a vector-latent JEPA predicts one point, between "
                     "the futures its context allows (grey). Bottom: UWM-JEPA's latent is a mixed state ρ_t that "
                     "the unitary predictor moves on its isospectral orbit, steered by the action a through "
                     "H(a) = H0 + aH1. The vector JEPA's prediction is drawn in LSTM-JEPA's colour and the belief "
                     "latent in UWM-JEPA's, the colours of every figure; greys are no model.",
    "fig1b_architecture": "The architecture, top to bottom: the online encoder filters the observations into ρ_t, "
                          "the unitary predictor applies the action-conditioned U(a), the system readout Tr_env "
                          "and the optional projection g_φ give ĥ; the EMA target encoder supplies the "
                          "stop-gradient target sg[h⁺]; both meet in the JEPA loss.",
    "ours_fig_theorem": "Theorem S1 across random pairs of density matrices. A: the numerical minimum over U(d) "
                        "against the closed form ‖λ↓(ρ) − λ↓(σ)‖²; B: the absolute error of the optimiser per d "
                        "and of the aligning unitary U⋆ (grey, all d), exact zeros at 10⁻¹⁸; C: the best of the "
                        "Haar-random unitaries, never below y = x (Corollary S1). Greys, one marker and one line "
                        "style per dimension d: no model is drawn.",
    "ours_fig_orbit": "Theorem S1 on a qubit. A: the unitary orbit of ρ in the Bloch ball (grey disc), σ off it, "
                      "the orbit projection U⋆ρU⋆† and the geodesic to it; B: the loss on the orbit against the "
                      "angle to r_σ, Haar-random samples on the analytic curve, its minimum the closed form; C: "
                      "the optimiser's distance to the closed form per Newton iteration, d = 2, 4, 16. Greys only: "
                      "no model is drawn.",
}
"""The captions of this notebook's figures, by figure name (`caption`)."""


def caption(name: str, data: dict | None = None) -> str:
    """The caption of figure `name` (the drawings need no data)."""
    return CAPTIONS.get(name, "")


def summary_markdown(data: dict) -> str:
    """Closing paragraph of notebook 00: did Theorem S1 / Corollary S2 hold, in numbers."""
    summ, rows, cfg = data["summary"], data["rows"], data["config"]
    tol = cfg["tolerances"]
    held = all(s["held"] for s in summ)
    worst = max(summ, key=lambda s: s["max_abs_err"])
    rel = [s["max_rel_err"] for s in summ if s["max_rel_err"] is not None]
    starts = sorted(set(cfg["n_starts"].values()))
    at_min = [s["frac_starts_at_min"] for s in summ]
    verdict = ("**Theorem S1 and Corollary S2 held in every case we tried.**" if held else
               "**At least one check of Theorem S1 / Corollary S2 failed** (see the table: a \"NO\" row).")
    lines = [
        verdict,
        "",
        f"- {len(rows)} random pairs of density matrices ("
        + ", ".join(f"d = {s['d']}: {s['n_pairs']}" for s in summ)
        + "), full-rank, rank-deficient and within 5 % of I/d; closed forms from "
        f"{min(r['closed_form'] for r in rows):.1e} to {max(r['closed_form'] for r in rows):.2f}.",
        f"- Numerical minimum over U(d) (best of {'/'.join(str(n) for n in starts)} random starts) vs the closed form "
        f"‖λ↓(ρ) − λ↓(σ)‖²: largest absolute error {worst['max_abs_err']:.1e} (d = {worst['d']}; pass threshold "
        f"{tol['numerical_abs']:.0e})" + (f", largest relative error {max(rel):.1e}." if rel else "."),
        ("- No unitary beat the bound by more than rounding (Corollary S1)"
         if min(min(s["min_gap"], s["min_haar_excess"]) for s in summ) > -tol["gap_neg"]
         else "- **Some unitary went below the bound** (Corollary S1 violated)")
        + ": smallest numerical − closed = "
        f"{min(s['min_gap'] for s in summ):.1e}; the best of {rows[0]['n_haar']} Haar-random unitaries per pair "
        f"came no closer than {min(s['min_haar_excess'] for s in summ):.1e} above it.",
        f"- The aligning unitary U* attains the closed form to {max(s['max_aligned_abs_err'] for s in summ):.1e}.",
        f"- {100 * min(at_min):.0f} % of random starts (worst d) ended at the global minimum"
        + (": no spurious local minima were met." if min(at_min) == 1 else
           "; the rest stopped at a saddle or the iteration limit (the numerical minimum is the best start)."),
        f"- Corollary S2: orbit-projected targets V₊Λ_tV₊† have spectrum mismatch ≤ "
        f"{max(s['max_s2_closed_form'] for s in summ):.1e}, loss at U* ≤ "
        f"{max(s['max_s2_aligned_loss'] for s in summ):.1e}, and the optimiser reaches ≤ "
        f"{max(s['max_s2_numerical_min'] for s in summ):.1e} against them.",
    ]
    if cfg.get("profile") == "smoke" or data.get("profile") == "smoke":
        lines += ["", "*Smoke profile: a handful of pairs, a pipeline check, not the reported check.*"]
    return "\n".join(lines)
