"""Experiment `ablations` (notebook 06_ablations): LSTM-CF tuning, the supervised control and the full-state probe (Tables S2 and S3).

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
