"""Opt-in pytest plugin: what each test costs in CPU seconds, its own and its subprocesses'.

    python -m pytest -n 0 -p testcost          # then read build/testcost.json

Wall times on a shared machine say little; CPU seconds (the test process's, plus those of every
child it waited for: kernels, `python -m uwm` runs, emulated CPU paths) add up to what the
suite costs, so they say where `make test`'s time goes and what a change saved. Run it with
`-n 0`: under xdist each worker would write its own share. It is a measurement, never a check.
Not counted: processes the test did not wait for itself, such as the evaluation's pool workers
(`uwm.pools`: children of multiprocessing's fork server) and joblib's loky workers; compare wall
times (`farm-bench`) for tests that use them.
"""
from __future__ import annotations

import json
import resource
import time
from pathlib import Path

import pytest

OUT = Path(__file__).resolve().parent.parent / "build" / "testcost.json"
TOP = 15
"""Rows the terminal summary lists."""

_rows: list[dict] = []


def _cpu() -> tuple[float, float]:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, kids.ru_utime + kids.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Setup, call and teardown of one test: a session fixture counts in the first test that asks for it."""
    wall, (own, kids) = time.perf_counter(), _cpu()
    yield
    own2, kids2 = _cpu()
    _rows.append({"test": item.nodeid, "wall_s": time.perf_counter() - wall,
                  "cpu_s": own2 - own, "children_cpu_s": kids2 - kids})


def pytest_terminal_summary(terminalreporter):
    if not _rows:
        return
    OUT.parent.mkdir(exist_ok=True)
    total = sum(r["cpu_s"] + r["children_cpu_s"] for r in _rows)
    OUT.write_text(json.dumps({"tests": len(_rows), "cpu_s": total, "rows": _rows}, indent=1) + "\n")
    tr = terminalreporter
    tr.section("CPU seconds per test (own + subprocesses)")
    for r in sorted(_rows, key=lambda r: -(r["cpu_s"] + r["children_cpu_s"]))[:TOP]:
        tr.write_line(f"{r['cpu_s'] + r['children_cpu_s']:7.1f}  {r['test']}")
    tr.write_line(f"{total:7.1f}  in all, {len(_rows)} tests (every row in {OUT.relative_to(OUT.parent.parent)})")
