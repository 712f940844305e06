"""Experiment `context_probe` (notebook 03_context_probe): the held-out context probe of frozen encoders (Fig. 4).

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
