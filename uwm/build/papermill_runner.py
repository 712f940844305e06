"""`python -m uwm.build.papermill_runner IN OUT [-p NAME VALUE]...`: run one notebook with papermill.

What the Makefile's notebook rules call instead of the papermill CLI, for a quiet log: the
kernel talks over IPC sockets in a private temporary folder (no "Kernel is running over TCP
without encryption" line, and no port race between parallel kernels), cell output stays in
the executed notebook instead of the make log, and each notebook gets one line with its wall
time. A failed notebook gets one sentence naming the cell and the error, and exit status 1;
papermill still writes the executed copy, with the error in it (the copy is written once, at the
end or at the failing cell: a kernel that dies or a cell that times out leaves none).
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

log = logging.getLogger("uwm.notebook")


def _value(text: str):
    """A parameter value as papermill's CLI reads it (True, False, None, int, float, str)."""
    for literal, v in (("True", True), ("False", False), ("None", None)):
        if text == literal:
            return v
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def run(input_path, output_path, parameters: dict, kernel: str = "python3", cwd=None,
        execution_timeout: float | None = None) -> float:
    """Execute `input_path` into `output_path`; the wall time in seconds. `execution_timeout`:
    seconds a cell may run (None: no limit).

    The executed copy is written once, when the notebook has run or a cell has failed (the
    copy then shows the error), not before and after every cell as papermill does by default:
    each of those writes serialises and validates the whole notebook, every figure so far
    included (about half a second of the parent's time per notebook)."""
    import papermill as pm
    from traitlets.config import Config

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="uwm-kernel-") as tmp, _without_kernel_chatter():
        # IPC wants an absolute socket path prefix.
        config = Config({"KernelManager": {"transport": "ipc", "ip": str(Path(tmp).resolve() / "kernel")}})
        pm.execute_notebook(str(input_path), str(output_path), parameters=parameters, kernel_name=kernel,
                            cwd=cwd, log_output=False, progress_bar=False, config=config,
                            execution_timeout=execution_timeout, request_save_on_cell_execute=False)
    return time.perf_counter() - t0


@contextlib.contextmanager
def _without_kernel_chatter():
    """The kernel inherits this process's stderr (fd 2) and logs its own shutdown there
    ("[IPKernelApp] ERROR | KeyboardInterrupt caught in kernel", at random under load). Catch
    fd 2 while the notebook runs and pass on every line but the kernel's own log lines."""
    sys.stderr.flush()
    saved = os.dup(2)
    failed = True
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            yield
            failed = False
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            # a failed notebook is reported in one sentence by the caller: what a kernel stopped
            # mid-cell prints on its way down (its traceback, the client's timeout line) is not
            caught.seek(0)
            for line in ([] if failed else caught):
                if not line.startswith(b"[IPKernelApp]"):
                    sys.stderr.buffer.write(line)
            sys.stderr.flush()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("-p", "--parameters", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    ap.add_argument("-k", "--kernel", default="python3")
    ap.add_argument("--cwd", default=None)
    ap.add_argument("--timeout", type=float, default=None, help="seconds a cell may run (default: no limit)")
    ap.add_argument("-v", "--verbose", action="store_true", help="also papermill's own log")
    ap.add_argument("-q", "--quiet", action="store_true", help="errors only")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    # papermill logs every cell at INFO; its warnings are for debugging, not for the make log.
    logging.getLogger("papermill").setLevel(logging.INFO if args.verbose else logging.ERROR)

    import papermill as pm

    params = {name: _value(value) for name, value in args.parameters}
    name = Path(args.input).name
    try:
        seconds = run(args.input, args.output, params, kernel=args.kernel, cwd=args.cwd,
                      execution_timeout=args.timeout)
    except pm.PapermillExecutionError as e:
        log.error("%s failed at cell %s: %s: %s (executed copy with the error: %s)",
                  name, e.cell_index, e.ename, e.evalue, args.output)
        return 1
    except Exception as e:  # kernel death, timeout, unreadable notebook: one sentence
        log.error("%s failed: %s: %s", name, type(e).__name__, (str(e).strip().splitlines() or [""])[0])
        return 1
    log.info("%-26s %6.1f s", name, seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
