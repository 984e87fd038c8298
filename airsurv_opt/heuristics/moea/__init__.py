"""Multi-objective EA for multi-period coverage path planning and scheduling (thesis §2.5).

``plan_coverage(inst, method=..., seed=..., pop_size=...)`` -> :class:`~airsurv_opt.result.Result`.
"""

from __future__ import annotations

from airsurv_opt.heuristics.moea.chromosome import Context, Plan, random_plan  # noqa: F401
from airsurv_opt.heuristics.moea.methods import METHODS, plan_coverage  # noqa: F401
