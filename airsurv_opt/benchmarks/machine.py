"""Machine and date stamp, and cell formatting, for benchmark tables."""

from __future__ import annotations

import datetime as dt
import os
import platform
from importlib import metadata


def _cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info() -> dict:
    versions = {}
    for pkg in ("airsurv_opt", "highspy", "pyscipopt", "pyomo", "numpy", "scipy"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": versions,
    }


def cell(value: object, spec: str = ".3g", missing: str = "–") -> str:
    """A table cell: ``missing`` for None, floats by ``spec``, anything else by ``str``."""
    if value is None:
        return missing
    if isinstance(value, float):
        return format(value, spec)
    return str(value)
