"""Every feasible plan of the EA (thesis §2.5) is an accepted MIP start of the MILP (2.1)-(2.25), and the
MILP's value of the start is the evaluator's (issue 17, item 6: on small/seed-3 the EA's plan was refused
as "outside the model's index bounds", so the MILP's incumbent, 0.2442, stayed below the EA's 0.2501)."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.evaluation.coverage import MissionPlan, decode, evaluate_plan
from airsurv_opt.heuristics.moea import Context, plan_coverage, random_plan
from airsurv_opt.heuristics.moea.operators import crossover, mutate
from airsurv_opt.heuristics.single_period import path_library
from airsurv_opt.instances.coverage_small import small_instance
from airsurv_opt.models.coverage import build_coverage_model, fix_plan, model_bounds, plan_needs, sufficient_bounds
from airsurv_opt.solve.coverage_milp import canonical_plan, load_mip_start, solve_coverage_milp

# the EA's plan of the issue (small/seed-3, NSGA-II seed 0, pop 128, 100 generations, ws 0.25014):
# POI 2 three times in one flight (2, 3, 2, 3, 2), which kappa=2 could not hold
SEED3_EA = MissionPlan([[1.0, 4.627135302281594, 8.087603937896521],
                        [0.16666666666666607, 4.125228975660306, 7.583791284653946]],
                       [[[2, 3, 2, 3, 2], [2, 3, 2, 3, 2], [1, 0]], [[1, 0], [1, 0], [2, 3, 2, 3, 2]]])


def _ea_plans(inst, n_seeds: int = 3, n_random: int = 12) -> list[tuple[str, MissionPlan]]:
    """Plans the EA produces: its answers for a few seeds (small population) and chromosomes of its own
    initial population, mutation and crossover (§2.5.3-§2.5.5), decoded by the evaluator's time table."""
    lib = path_library(inst, 0)
    plans = [(f"ea seed {s}", MissionPlan.from_dict(inst, plan_coverage(
        inst, "nsga2", seed=s, pop_size=8, max_gen=5, select="ws", library=lib).solution)) for s in range(n_seeds)]
    ctx, rng = Context(inst, lib), np.random.default_rng(7)
    for k in range(n_random):
        p, q = random_plan(ctx, rng), random_plan(ctx, rng)
        plans.append((f"initial {k}", decode(inst, p)))
        plans.append((f"mutated {k}", decode(inst, mutate(ctx, p, rng))))
        plans.append((f"crossed {k}", decode(inst, crossover(ctx, p, q, rng)[0])))
    return [(src, mp) for src, mp in plans if evaluate_plan(inst, mp)["feasible"]]


@pytest.mark.parametrize("seed", range(8))
def test_every_feasible_ea_plan_is_an_accepted_start(seed):
    inst = small_instance(seed)
    plans = _ea_plans(inst)
    assert len(plans) >= 10
    m = build_coverage_model(inst, need=("f1", "f3"))  # the default caps ("auto": the derived ones here)
    bnd = m.meta["bounds"]
    assert bnd.scope == "full"
    suff = sufficient_bounds(inst)
    for src, mp in plans:  # representable: within the derived caps, and every arc and visit index exists
        flights, kappa, visits = plan_needs(inst, canonical_plan(inst, mp))
        assert all(f <= s for f, s in zip(flights, suff.sufficient_flights)), (src, flights)
        assert all(k <= s for ka, sa in zip(kappa, suff.sufficient_kappa) for k, s in zip(ka, sa)), (src, kappa)
        assert all(n <= s for n, s in zip(visits, suff.visits_per_flight)), (src, visits)
        fix_plan(m, inst, canonical_plan(inst, mp))  # raises KeyError for a missing index
    for src, mp in plans[:4]:  # accepted, and the MILP's objective of the start is the evaluator's ws (2.36)
        info = load_mip_start(m, inst, mp)
        assert info["used"], (src, info)
        assert info["milp_objective"] == pytest.approx(evaluate_plan(inst, mp)["ws"], abs=1e-6), src


def test_the_seed_3_plan_is_accepted_also_with_restricted_caps():
    """kappa=2 cannot hold (2, 3, 2, 3, 2): the caps are widened to hold the start, for both
    interchangeable aircraft alike, so the start is used and the MILP never ends below it."""
    inst = small_instance(3)
    ws = evaluate_plan(inst, SEED3_EA)["ws"]
    assert ws == pytest.approx(0.25014204545454544)
    can = canonical_plan(inst, SEED3_EA)
    plain = build_coverage_model(inst, kappa=2, need=("f1", "f3"))
    assert not load_mip_start(plain, inst, SEED3_EA)["used"]  # the old failure, reason given
    held = model_bounds(inst, 2, hold=can)
    assert held.held and held.kappa[0] == held.kappa[1] == [1, 1, 3, 2]
    m = build_coverage_model(inst, kappa=2, need=("f1", "f3"), hold=can)
    info = load_mip_start(m, inst, SEED3_EA)
    assert info["used"] and info["milp_objective"] == pytest.approx(ws, abs=1e-9)
    # through the solver (stopping at a 50 % gap: right after the root): the incumbent is at least the start
    r = solve_coverage_milp(inst, kappa=2, warm_start=SEED3_EA, mip_gap=0.5, time_limit=120)
    assert r.stats["warm_start"]["used"] and r.stats["bounds"]["held_plan"]
    assert r.objective >= ws - 1e-9 and r.stats["agree"]
    assert r.status.value != "optimal" or r.stats["bound_scope"] == "full"


def test_widening_for_a_start_keeps_interchangeable_aircraft_alike():
    inst = small_instance(3)  # two identical aircraft at one base
    plan = MissionPlan([[0.5], []], [[[2, 3, 2]], []])
    b = model_bounds(inst, 1, 1, hold=canonical_plan(inst, plan))
    assert b.kappa[0] == b.kappa[1] and b.kappa[0][2] == 2 and b.held
    assert b.flights == [1, 1] and b.scope != "full"  # still below the derived caps elsewhere
    assert not model_bounds(inst, 1, 1, hold=MissionPlan([[0.5], []], [[[2]], []])).held  # fits already
