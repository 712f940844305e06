"""uwm: a reproduction of "UWM-JEPA: Predictive World Models That Imagine in Belief Space".

One module per concept (read them in this order): `env` (the partially observed spring),
`density` (density-matrix algebra), `model` (UWM-JEPA), `baselines` (vector JEPAs and the
supervised control), `train` (one loop for all), `probes` and `evaluate` (frozen-latent
diagnostics), the experiment modules (`theorem`, `invariants`, `collapse`, `context_probe`,
`blind_rollout`, `action_binding`, `ablations`) registered in `experiments`, and `audit`.
Plotting lives in `figures`/`diagrams` and `style`; notebooks only call these.
"""
__version__ = "0.1.0"
