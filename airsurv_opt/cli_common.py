"""Helpers shared by every CLI module: clean input errors and JSON-only stdout."""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, Any, TypeVar

import typer

from airsurv_opt.errors import InstanceError, ParameterError

if TYPE_CHECKING:
    from pathlib import Path

    from airsurv_opt.runner import TaskFn

_F = TypeVar("_F", bound=Callable[..., Any])


def clean_errors(fn: _F) -> _F:
    """Turn input errors into one line on stderr and exit status 2 (no traceback)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (InstanceError, ParameterError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            raise typer.Exit(2) from None

    return wrapper


@contextlib.contextmanager
def json_stdout(enabled: bool = True) -> Iterator[Callable[[str], None]]:
    """While active (and ``enabled``), anything written to stdout, also by C libraries
    (HiGHS's banner, SCIP's log), goes to stderr, so that ``--json`` output is the JSON
    and nothing else. Yields ``emit(text)``, which prints ``text`` on the real stdout
    (inside the block or after it)."""
    if not enabled:
        yield print
        return
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)

    def emit(text: str) -> None:
        sys.stdout.flush()
        os.write(saved if active else 1, (text + "\n").encode())

    active = True
    try:
        yield emit
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        active = False
        os.close(saved)


# shared by `coverage plan`, `coverage solve` and `crossval coverage`
FIRST_WAIT_OPTION = typer.Option(
    "downtime", "--first-wait",
    help="EA's bound of the wait before the first flight: downtime (the thesis's chromosome, "
         "l <= (Tdmax-Tdmin)/Th) | horizon (an extension: up to Tm).")

# the runner's executor options, shared by the Monte Carlo commands (`ecm run`, `sat run`, `placement track`) and
# their benchmarks
EXECUTOR_OPTION = typer.Option("local", "--executor", help="local | serial | dask (runner executors).")
SCHEDULER_OPTION = typer.Option(None, "--scheduler", help="Dask scheduler address (implies --executor dask).")
WORKERS_OPTION = typer.Option(None, "--workers", help="Worker processes (default: the machine's cores).")


def run_monte_carlo(tasks: Iterable[dict[str, Any]], fn: TaskFn, *, out: Path | str | None, executor: str,
                    scheduler: str | None, workers: int | None, progress: bool) -> tuple[list[Any], list[str]]:
    """The runner on Monte Carlo ``tasks`` (executor "dask" when a scheduler is given): (results, errors).
    A ParameterError when every run failed."""
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.runner import run_many

    recs = run_many(tasks, fn, out=out, executor="dask" if scheduler else executor, scheduler=scheduler,
                    workers=workers, progress=progress)
    res = [r["result"] for r in recs if "result" in r]
    errors = [r["error"] for r in recs if "error" in r]
    if not res:
        raise ParameterError(f"every run failed: {errors[0] if errors else 'no runs'}")
    return res, errors
