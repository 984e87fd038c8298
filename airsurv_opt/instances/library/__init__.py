"""Embedded instances, addressed by name: ``load("op/tiny-7")``.

Files live in ``library/data/<family>/<name>.json``; each JSON file holds the
instance's fields (see the family's instance model) and a ``description`` saying
where its numbers come from (made here unless stated otherwise).
"""

from __future__ import annotations

import importlib
import json
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances.validation import read_json_file

if TYPE_CHECKING:
    from airsurv_opt.instances.coverage import CoverageInstance
    from airsurv_opt.instances.ecm import EcmScenario
    from airsurv_opt.instances.orienteering import OPInstance
    from airsurv_opt.instances.placement import PlacementInstance
    from airsurv_opt.instances.sat import SatInstance

    AnyInstance = OPInstance | CoverageInstance | PlacementInstance | EcmScenario | SatInstance

# family -> "module:builder", imported on first use (so that opening an OP instance does not import SciPy)
_BUILDERS = {"op": "orienteering:make_op_instance", "coverage": "coverage:make_coverage_instance",
             "placement": "placement:make_placement_instance", "ecm": "ecm:make_ecm_instance",
             "sat": "sat:make_sat_instance"}


def _builder(family: str):
    module, _, name = _BUILDERS[family].partition(":")
    return getattr(importlib.import_module(f"airsurv_opt.instances.{module}"), name)


def _root():
    return resources.files(__package__) / "data"


def available() -> list[str]:
    """Names of all embedded instances."""
    names = []
    for family in sorted(p.name for p in _root().iterdir() if p.is_dir()):
        for f in sorted((_root() / family).iterdir(), key=lambda p: p.name):
            if f.name.endswith(".json"):
                names.append(f"{family}/{f.name[:-5]}")
    return names


def load(name: str) -> AnyInstance:
    """Load an embedded instance by ``family/name``."""
    family, _, stem = name.partition("/")
    if family not in _BUILDERS or not stem:
        raise InstanceError(f"unknown instance '{name}'; available: {', '.join(available())}")
    f = _root() / family / f"{stem}.json"
    if not f.is_file():
        raise InstanceError(f"unknown instance '{name}'; available: {', '.join(available())}")
    data = json.loads(f.read_text())
    data.setdefault("name", name)
    return _builder(family)(source=f"library:{name}", **data)


def family_names(family: str) -> list[str]:
    """Names of the embedded instances of one family (``sat/fixed-target``, ...)."""
    return [n for n in available() if n.startswith(f"{family}/")]


def open_instance(family: str, spec: str | Path, what: str | None = None) -> AnyInstance:
    """The one rule of every command's INSTANCE: an embedded name of ``family`` (``family/name``, the
    prefix optional) or a file (the family's format: JSON fields, or for OP also the classic text
    format). ``what`` names it in the error (default "FAMILY instance"). Errors are one line: a folder,
    a missing file, another family's instance, or an unknown name with this family's names."""
    what = what or f"{family} instance"
    text = str(spec)
    p = Path(text)
    if p.is_dir():
        raise InstanceError(f"{text}: is a folder, not an instance file")
    if p.is_file():
        return _read_file(family, p)
    stem = text.removeprefix("library:").removeprefix(f"{family}/")
    if f"{family}/{stem}" in available():
        return load(f"{family}/{stem}")
    generated = _GENERATED.get(family)
    if generated is not None:
        found = generated(text)
        if found is not None:
            return found
    names = ", ".join(family_names(family))
    other = text.removeprefix("library:").partition("/")[0]
    if other in _BUILDERS and other != family and text.removeprefix("library:") in available():
        raise InstanceError(f"{text}: belongs to family '{other}', not '{family}'; {family} instances: {names}")
    if p.suffix.lower() in _FILE_SUFFIXES or "/" in text.removeprefix(f"{family}/") or text.startswith("."):
        raise InstanceError(f"{text}: file not found (nor an embedded {what}: {names})")
    raise InstanceError(f"unknown {what} '{text}'; available: {names}")


def _read_file(family: str, p: Path) -> AnyInstance:
    if family == "op" and p.suffix != ".json":
        from airsurv_opt.instances.readers import read_op_file

        return read_op_file(p)
    data = read_json_file(p)
    if not isinstance(data, dict):
        raise InstanceError(f"{p}: expected a JSON object of {family} instance fields")
    data.setdefault("name", p.stem)
    return _builder(family)(source=str(p), **data)


def _generated_coverage(spec: str) -> CoverageInstance | None:
    from airsurv_opt.instances.coverage_small import generated

    return generated(spec)


# what makes an unknown INSTANCE a missing file rather than an unknown name ("4.6.3" is a name)
_FILE_SUFFIXES = (".json", ".txt", ".oplib", ".tsp", ".op")

# families whose instances can also be generated by name (coverage: small/seed-N, small/<fixture>, ladder-N, twin-N[-trR])
_GENERATED = {"coverage": _generated_coverage}


def open_ecm(spec: str, steps: int | None = None) -> EcmScenario:
    """An ECM scenario (``4.6.1``, ``ecm/4.6.1``, ``thesis/4.6.1`` or a JSON file of ``EcmInstance`` fields),
    cut to its first ``steps`` steps when given."""
    scenario = open_instance("ecm", str(spec).removeprefix("thesis/"), what="ECM scenario")
    return scenario if steps is None else scenario.with_steps(steps)
