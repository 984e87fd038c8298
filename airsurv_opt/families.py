"""The family registry: one entry per problem family, which the CLI, ``bench`` and ``crossval`` loop over.

An entry names its parts by ``"module:attribute"`` and loads them on first use, so that
``airsurv-opt --help`` does not import every solver.  The family ``NAME``'s command-line slice
is the module ``airsurv_opt.cli_NAME`` (a typer group ``app``, and ``BENCHES`` / ``CROSSVAL``
for its ``bench`` and ``crossval`` commands).  How to add a family: docs/architecture.md.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from airsurv_opt.errors import ParameterError


def resolve(ref: str) -> Any:
    """The object a ``"package.module:attribute"`` reference names."""
    module, _, attribute = ref.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class Family:
    """One problem family: its data, its one evaluator, its methods, its benchmarks and cross-validation."""

    name: str
    title: str
    thesis: str  # chapter / sections / equations it implements
    instance_model: str | None = None  # validated instance type
    evaluator: str | None = None  # the one scorer of a solution (or of a step decision)
    solve: str | None = None  # Python entry: (instance, method, ...) -> Result, or a mission run
    methods: str | None = None  # the tuple of method names ``solve`` accepts
    benches: dict[str, str] = field(default_factory=dict)  # ``bench NAME`` -> Python entry
    crossval: str | None = None  # exact vs heuristic through the evaluator

    @property
    def cli_module(self) -> str:
        return f"airsurv_opt.cli_{self.name}"

    def method_names(self) -> tuple[str, ...]:
        return tuple(resolve(self.methods)) if self.methods else ()

    def references(self) -> list[str]:
        refs = [self.instance_model, self.evaluator, self.solve, self.methods, self.crossval, *self.benches.values()]
        return [r for r in refs if r]


FAMILIES: dict[str, Family] = {}


def register(family: Family) -> Family:
    if family.name in FAMILIES:
        raise ParameterError(f"family '{family.name}' is registered twice")
    FAMILIES[family.name] = family
    return family


def family(name: str) -> Family:
    try:
        return FAMILIES[name]
    except KeyError:
        raise ParameterError(f"family: '{name}' is not one of {', '.join(FAMILIES)}") from None


register(Family(
    "op", "Orienteering problem (single-flight paths)", "§2.3.2, (2.27)–(2.33)",
    instance_model="airsurv_opt.instances.orienteering:OPInstance",
    evaluator="airsurv_opt.evaluation.orienteering:evaluate_op",
    solve="airsurv_opt.orienteering:solve_op", methods="airsurv_opt.orienteering:METHODS",
    benches={"op": "airsurv_opt.benchmarks.op:run_op_benchmark",
             "startup": "airsurv_opt.benchmarks.startup:run_startup_benchmark"},  # the CLI's start-up, timed on op
    crossval="airsurv_opt.crossval:run_crossval_op"))
register(Family(
    "coverage", "Multi-period coverage planning and scheduling", "Ch. 2, (2.1)–(2.38), Alg. 1",
    instance_model="airsurv_opt.instances.coverage:CoverageInstance",
    evaluator="airsurv_opt.evaluation.coverage:evaluate_plan",
    solve="airsurv_opt.heuristics.moea:plan_coverage", methods="airsurv_opt.heuristics.moea.methods:PLAN_METHODS",
    benches={"coverage": "airsurv_opt.benchmarks.coverage:run_coverage_benchmark",
             "coverage-exact": "airsurv_opt.benchmarks.coverage_exact:run_coverage_exact_benchmark",
             "coverage-bound": "airsurv_opt.benchmarks.coverage_bound:run_coverage_bound_benchmark",
             "coverage-memetic": "airsurv_opt.benchmarks.coverage_memetic:run_coverage_memetic_benchmark"},
    crossval="airsurv_opt.crossval_coverage:run_crossval_coverage"))
register(Family(
    "placement", "Optimal 3D sensor placement (AOA / active)", "§3.3, §3.6",
    instance_model="airsurv_opt.instances.placement:PlacementInstance",
    evaluator="airsurv_opt.evaluation.placement:evaluate_placement",
    solve="airsurv_opt.solve.placement_solve:solve_placement", methods="airsurv_opt.solve.placement_solve:METHODS",
    benches={"placement": "airsurv_opt.benchmarks.placement:run_placement_bench"}))
register(Family(
    "estimation", "Estimation core: kinematics, radar models, PCRLB, filters, track logic", "Ch. 4, §3.4.2",
    benches={"estimation": "airsurv_opt.benchmarks.estimation:run_estimation_benchmark"}))
register(Family(
    "sat", "Joint path planning and scanning for mobile 3D search-and-track", "§3.4–3.5, §3.7",
    instance_model="airsurv_opt.instances.sat:SatInstance",
    evaluator="airsurv_opt.evaluation.sat:evaluate",
    solve="airsurv_opt.montecarlo.sat:run_task", methods="airsurv_opt.montecarlo.sat:METHODS",
    benches={"sat": "airsurv_opt.benchmarks.sat:run"}))
register(Family(
    "ecm", "Joint path planning and radar active/passive scheduling against jammers", "Ch. 4",
    instance_model="airsurv_opt.instances.ecm:EcmScenario",
    evaluator="airsurv_opt.evaluation.ecm:evaluate",
    solve="airsurv_opt.montecarlo.ecm:run_task", methods="airsurv_opt.montecarlo.ecm:METHODS",
    benches={"ecm": "airsurv_opt.benchmarks.ecm:monte_carlo",
             "ecm-global": "airsurv_opt.benchmarks.ecm_global:global_check",
             "ecm-sensitivity": "airsurv_opt.benchmarks.ecm_sensitivity:run"}))
