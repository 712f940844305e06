"""uwm: a reproduction of "UWM-JEPA: Predictive World Models That Imagine in Belief Space".

One module per concept (read them in this order): `env` (the partially observed spring),
`density` (density-matrix algebra), `model` (UWM-JEPA), `baselines` (vector JEPAs and the
supervised control), `train` (one loop for all), `probes` and `evaluate` (frozen-latent
diagnostics), then one folder per experiment under `experiments/` (its compute, plots, prose
and claims; the registry is `experiments` itself), and `audit` (the claims judged on the data).
What the experiments' plots and prose share is in `plots`, `prose`, `diagrams` and `style`;
notebooks only call these.
"""
__version__ = "0.1.0"
