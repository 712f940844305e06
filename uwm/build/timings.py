"""`python -m uwm.build.timings`: how long the package's read-only paths take, as whole processes.

What a reader waits for without training anything: the command line's start (`uwm --help`),
`uwm check-data` on the committed files, loading every data file as a notebook does, and the
whole audit with its stability over seed subsets. Each is timed as a fresh process (imports
included: that is what a user waits for), several times, and reported as min / median / max.
A timing is a fact about a machine, not about the code, so it is never a test assertion
(docs/protocol.md §12); compare two checkouts with the same command on the same machine.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

from .. import paths

CASES = {
    "uwm --help": [sys.executable, "-m", "uwm", "--help"],
    "uwm check-data": [sys.executable, "-m", "uwm", "check-data"],
    "load every data file": [sys.executable, "-c",
                             "from uwm import experiments, paths\n"
                             "for n in experiments.REGISTRY: experiments.load(n, paths.DATA)"],
    "the audit (claims, stability, universes)": [sys.executable, "-c",
                                                 "from uwm import audit, paths\naudit.claims(paths.DATA)"],
}
"""What is timed: a name and the command, run from the repository's root."""


def measure(repeats: int = 3) -> dict[str, list[float]]:
    """Wall seconds of each case, `repeats` times, the cases interleaved (machine noise hits all)."""
    out: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(repeats):
        for name, cmd in CASES.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=paths.ROOT, check=True, capture_output=True)
            out[name].append(time.perf_counter() - t0)
    return out


def table(res: dict[str, list[float]]) -> str:
    rows = ["| what | min s | median s | max s |", "|---|---|---|---|"]
    rows += [f"| {name} | {min(t):.2f} | {statistics.median(t):.2f} | {max(t):.2f} |" for name, t in res.items()]
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uwm.build.timings", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs of each case (default 3)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        print("--repeats must be at least 1", file=sys.stderr)
        return 2
    try:
        print(table(measure(args.repeats)))
    except subprocess.CalledProcessError as e:
        last = (e.stderr or b"").decode(errors="replace").strip().splitlines()[-1:] or ["no message"]
        print(f"a timed command failed (exit {e.returncode}): {last[0]}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
