"""Embedded instances, addressed by name: ``load("op/tiny-7")``.

Files live in ``library/data/<family>/<name>.json``; each JSON file holds the
instance's fields (see the family's instance model) and a ``description`` saying
where its numbers come from (made here unless stated otherwise).
"""

from __future__ import annotations

import json
from importlib import resources

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances.coverage import make_coverage_instance
from airsurv_opt.instances.orienteering import make_op_instance
from airsurv_opt.instances.placement import make_placement_instance

_BUILDERS = {"op": make_op_instance, "coverage": make_coverage_instance, "placement": make_placement_instance}
_BUILDERS["ecm"] = __import__("airsurv_opt.instances.ecm", fromlist=["make_ecm_instance"]).make_ecm_instance
_BUILDERS["sat"] = __import__("airsurv_opt.instances.sat", fromlist=["make_sat_instance"]).make_sat_instance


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


def load(name: str):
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
