"""Experiment 07 · the filter-tying validation: its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

from ... import numbers, schemas
from ...plots import pm_cell


# ============================================================================ 07 multiverse

@schemas.guarded
def table_protocol_validation(data: dict):
    """The filter-tying validation: per reading, the probe R² and rank on each validation seed."""
    seeds = data["validation_seeds"]
    header = ["filter tying"] + [f"R² (seed {s})" for s in seeds] + ["mean (collapsed = 0)", "effective rank", "default"]
    rows = []
    for tying, score in data["scores"].items():
        rs = {r["seed"]: r for r in data["rows"] if r["filter_tying"] == tying}
        rows.append([tying] + [numbers.fmt(rs[s]["probe_r2"]) for s in seeds] + [
            numbers.fmt(score), pm_cell([rs[s]["effective_rank"] for s in seeds], 2),
            "yes" if tying == data["chosen"]["filter_tying"] else ""])
    return header, rows
