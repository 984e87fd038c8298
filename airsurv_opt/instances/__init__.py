"""Validated problem instances, readers and the embedded instance library."""

from __future__ import annotations

from pathlib import Path

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances.library import available, load
from airsurv_opt.instances.orienteering import OPInstance, make_op_instance
from airsurv_opt.instances.readers import read_op_file


def open_op(spec: str | Path) -> OPInstance:
    """An OP instance from a file path or an embedded name (``op/tiny-6``)."""
    if Path(spec).exists():
        return read_op_file(spec)
    if str(spec) in available():
        return load(str(spec))
    raise InstanceError(f"{spec}: file not found (nor an embedded instance: {', '.join(available())})")


__all__ = ["OPInstance", "available", "load", "make_op_instance", "open_op", "read_op_file"]
