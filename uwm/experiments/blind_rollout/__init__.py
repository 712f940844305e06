"""Experiment `blind_rollout` (notebook 04_blind_rollout): teacher vs blind R² and retrieval over horizons (Fig. 3, Table 3).

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
