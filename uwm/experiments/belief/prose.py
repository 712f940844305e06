"""Experiment 09 · belief (ours): its generated prose and table captions (every number from the data)."""
from __future__ import annotations

from ... import numbers, schemas
from ... import prose as shared
from ... import style
from ...prose import bullets, probe_note, profile_note, show_table  # noqa: F401  (the notebook's shared cells)
from ...plots import group_by, lookup
from ...plots import predictor_label as label
from . import plots

CAPTIONS = {
    "ours_table_belief": "Each action-free latent against the exact posterior over (x, v), at the end of the "
                         "context: held-out R² of the linear probe to the posterior mean of v, its std and v "
                         "itself; Spearman rank correlation of the latent's entropy (joint S(ρ), reduced S(ρ_S)) "
                         "with the entropy of the posterior's covariance; coverage of a Gaussian readout's 90 % "
                         "interval for v, overall and in the thirds of narrowest and widest posteriors; mean "
                         "[95 % bootstrap interval] over {seeds}.",
    "ours_table_posterior": "The exact posterior (grid filter) on the held-out set, per blind-rollout step k: the "
                            "coverage of its own 90 % interval for v, overall and by third of its std (near 0.90 "
                            "when the filter is right), its mean std of v and entropy, and the R² of its mean as a "
                            "predictor of v.",
    "ours_fig_belief": "Each action-free latent against the exact posterior. A: held-out R² of the linear probe "
                       "to the posterior mean and to the posterior std of v at the end of the context; B: the "
                       "posterior-std R² along the blind rollout; C: coverage of the readout's 90 % interval for v, "
                       "overall and by third of the posterior std, against the nominal rate (dashed) and the exact "
                       "posterior's own coverage (black bars). " + style.CAPTION_MEAN + " " + style.CAPTION_MEDIAN
                       + " " + style.CAPTION_MODELS,
}


caption = shared.captioner(CAPTIONS, plots)


def _mean(rows, key, *sub) -> float:
    return numbers.mean_std([lookup(r, key, "0", *sub) for r in rows])[0]


@schemas.guarded
def belief_reading(data: dict) -> str:
    groups = group_by(data["rows"], "model")
    post = lookup(data, "posterior", "0") or {}
    exc = lookup(data, "config", "excluded") or {}
    gone = [f"{e['n']} of {e['of']} {split}" for split, e in exc.items() if isinstance(e, dict) and e.get("n")]
    why = {}
    for e in exc.values():
        for reason, n in (e.get("by_reason") or {}).items() if isinstance(e, dict) else ():
            why[reason] = why.get(reason, 0) + n
    reasons = {"defect": "mass at the grid's border or a non-positive variance",
               "entropy_falls": "a covariance entropy that falls along the blind rollout, which the exact "
                                "posterior's cannot"}
    said = "; ".join(f"{reasons.get(r, r)}: {n}" for r, n in why.items() if n) or \
        "mass at the grid's border or a non-positive variance"
    out = ([f"Excluded, for every model alike: {' and '.join(gone)} sequences, whose posterior the grid filter "
            f"could not resolve ({said})."] if gone else [])
    out += [f"The exact posterior's own 90 % interval covers v in {numbers.fmt(lookup(post, 'coverage_90', 'all'))} "
           f"of held-out examples (the filter's check); its mean std of v is {numbers.fmt(post.get('mean_std_v'))}."]
    for m in plots.models(data):
        g = groups[m]
        ent = _mean(g, "entropy_spearman_reduced") if g[0].get("latent") == "uwm" else None
        out.append(f"{label(m)}: R² of the posterior mean {numbers.fmt(_mean(g, 'mean_v_r2'))}, of its std "
                   f"{numbers.fmt(_mean(g, 'std_v_r2'))}"
                   + (f", Spearman S(ρ_S) {numbers.fmt(ent)}" if ent is not None else "")
                   + f"; 90 % coverage {numbers.fmt(_mean(g, 'coverage', 'all'))} overall, "
                   f"{numbers.fmt(_mean(g, 'coverage', 'narrow'))} where the posterior is narrow and "
                   f"{numbers.fmt(_mean(g, 'coverage', 'wide'))} where it is wide.")
    return bullets(out)
