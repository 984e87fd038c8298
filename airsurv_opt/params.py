"""Validation of run parameters where they enter (CLI and Python API alike), before any work.

Each check returns the value (normalised) or raises :class:`~airsurv_opt.errors.ParameterError`
with one line ``"NAME: must be ..., got VALUE"``.  ``NAME`` is the Python parameter name; the CLI
(``cli_common.clean_errors``) rewrites it to the command's option spelling (``max_gen`` →
``--max-gen``), so one message serves both.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from airsurv_opt.errors import ParameterError

__all__ = ["choice", "integer", "number", "output_dir", "output_file", "probability", "seed", "time_limit"]


def integer(value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer in [minimum, maximum] (bools refused)."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok and (minimum is None or value >= minimum) and (maximum is None or value <= maximum):
        return int(value)
    rng = (f"an integer >= {minimum}" if maximum is None else f"an integer in [{minimum}, {maximum}]") \
        if minimum is not None else "an integer" if maximum is None else f"an integer <= {maximum}"
    raise ParameterError(f"{name}: must be {rng}, got {value!r}")


def number(value: Any, name: str, *, minimum: float | None = None, maximum: float | None = None,
           strict_minimum: bool = False) -> float:
    """A finite real in [minimum, maximum] (or (minimum, maximum] with ``strict_minimum``)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if ok and minimum is not None:
        ok = value > minimum if strict_minimum else value >= minimum
    if ok and maximum is not None:
        ok = value <= maximum
    if ok:
        return float(value)
    low = "" if minimum is None else f"{'>' if strict_minimum else '>='} {minimum:g}"
    high = "" if maximum is None else f"<= {maximum:g}"
    rng = " and ".join(s for s in (low, high) if s)
    raise ParameterError(f"{name}: must be a finite number{' ' + rng if rng else ''}, got {value!r}")


def seed(value: Any, name: str = "seed") -> int:
    """A random seed: an integer >= 0 (what numpy's generators accept)."""
    return integer(value, name, minimum=0)


def number_list(text: str, name: str, kind: type = float, minimum: float = 0.0, strict: bool = False) -> tuple:
    """Values of ``kind`` (int or float) from a comma list such as ``"0,1,2"``: at least one, each finite and
    >= ``minimum`` (> with ``strict``)."""
    try:
        values = tuple(kind(x.strip()) for x in str(text).split(","))
    except ValueError:
        values = ()
    ok = values and all((v > minimum if strict else v >= minimum) and v == v and abs(v) != float("inf")
                        for v in values)
    if not ok:
        what = "integers" if kind is int else "numbers"
        raise ParameterError(f"{name}: must be a comma list of {what} {'>' if strict else '>='} {minimum:g}, "
                             f"got {text!r}")
    return values


def time_limit(value: Any, name: str = "time_limit") -> float:
    """A wall-clock limit in seconds: finite and > 0."""
    return number(value, name, minimum=0.0, strict_minimum=True)


def probability(value: Any, name: str) -> float:
    """A probability in [0, 1]."""
    return number(value, name, minimum=0.0, maximum=1.0)


def choice(value: Any, name: str, allowed: Iterable[str]) -> str:
    """One of ``allowed``."""
    allowed = tuple(allowed)
    if value in allowed:
        return value
    raise ParameterError(f"{name}: must be one of {', '.join(allowed)}, got {value!r}")


def output_dir(path: Path | str | None, name: str = "out") -> Path | None:
    """A folder that can be created or written: not an existing file, no file on its way."""
    if path is None:
        return None
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ParameterError(f"{name}: {p} exists and is not a folder")
    _check_parents(p, name)
    return p


def output_file(path: Path | str | None, name: str = "out") -> Path | None:
    """A file that can be created or appended to: not a folder, no file on its way."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise ParameterError(f"{name}: {p} is a folder, not a file")
    _check_parents(p, name)
    return p


def _check_parents(p: Path, name: str) -> None:
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError(f"{name}: {parent} is a file, so {p} cannot be created")
            return
