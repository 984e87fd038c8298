"""Embedded instances, addressed by name: ``load("op/tiny-7")``.

Files live in ``library/data/<family>/<name>.json``; each JSON file holds the
instance's fields (see the family's instance model) and a ``description`` saying
where its numbers come from (made here unless stated otherwise).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances.coverage import make_coverage_instance
from airsurv_opt.instances.ecm import make_ecm_instance
from airsurv_opt.instances.orienteering import make_op_instance
from airsurv_opt.instances.placement import make_placement_instance
from airsurv_opt.instances.sat import make_sat_instance
from airsurv_opt.instances.validation import read_json_file

if TYPE_CHECKING:
    from airsurv_opt.instances.coverage import CoverageInstance
    from airsurv_opt.instances.ecm import EcmScenario
    from airsurv_opt.instances.orienteering import OPInstance
    from airsurv_opt.instances.placement import PlacementInstance
    from airsurv_opt.instances.sat import SatInstance

_BUILDERS = {"op": make_op_instance, "coverage": make_coverage_instance, "placement": make_placement_instance,
             "ecm": make_ecm_instance, "sat": make_sat_instance}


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


def load(name: str) -> OPInstance | CoverageInstance | PlacementInstance | EcmScenario | SatInstance:
    """Load an embedded instance by ``family/name``."""
    family, _, stem = name.partition("/")
    if family not in _BUILDERS or not stem:
        raise InstanceError(f"unknown instance '{name}'; available: {', '.join(available())}")
    f = _root() / family / f"{stem}.json"
    if not f.is_file():
        raise InstanceError(f"unknown instance '{name}'; available: {', '.join(available())}")
    data = json.loads(f.read_text())
    data.setdefault("name", name)
    return _BUILDERS[family](source=f"library:{name}", **data)


def family_names(family: str) -> list[str]:
    """Names of the embedded instances of one family (``sat/fixed-target``, ...)."""
    return [n for n in available() if n.startswith(f"{family}/")]


def open_instance(
    family: str, spec: str, what: str | None = None
) -> OPInstance | CoverageInstance | PlacementInstance | EcmScenario | SatInstance:
    """An embedded instance of ``family`` (``family/name`` or ``name``) or a JSON file of its fields;
    ``what`` names it in the error for an unknown one (default "FAMILY instance")."""
    stem = str(spec).removeprefix("library:").removeprefix(f"{family}/")
    if f"{family}/{stem}" in available():
        return load(f"{family}/{stem}")
    p = Path(spec)
    if p.is_file() or p.suffix == ".json":
        data = read_json_file(p)
        if not isinstance(data, dict):
            raise InstanceError(f"{p}: expected a JSON object of instance fields")
        data.setdefault("name", p.stem)
        return _BUILDERS[family](source=str(p), **data)
    raise InstanceError(f"unknown {what or family + ' instance'} '{spec}' (not a file); "
                        f"available: {', '.join(family_names(family))}")


def open_ecm(spec: str, steps: int | None = None) -> EcmScenario:
    """An ECM scenario (``4.6.1``, ``ecm/4.6.1``, ``thesis/4.6.1`` or a JSON file of ``EcmInstance`` fields),
    cut to its first ``steps`` steps when given."""
    scenario = open_instance("ecm", str(spec).removeprefix("thesis/"), what="ECM scenario")
    return scenario if steps is None else scenario.with_steps(steps)
