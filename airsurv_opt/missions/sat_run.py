"""One closed-loop run of the §3.7 search-and-track mission and its metrics (Figs. 3.25–3.27).

The mission (``missions.search_track.SatMission``) is handed its decision maker
``decide(problem, rng) -> StepResult``; every decision is re-scored by ``evaluation.sat.evaluate``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.instances.sat import SatInstance
from airsurv_opt.missions.search_track import SatMission
from airsurv_opt.result import Status, StepResult


@dataclass
class SatRunMetrics:
    """Metrics of one run (Figs. 3.25–3.27); :meth:`to_dict` is the JSON row of the Monte Carlo files.

    PCRLB and squared errors per step (m²); ``target_*`` per target from its detection step on.
    ``error_steps`` counts the decisions whose claimed objective disagreed with the evaluator.
    """

    end: str
    steps: int
    start_step: int | None
    steps_scanning: int
    detect_step: list[int | None]
    centroid_pcrlb: list[float]
    centroid_err2: list[float]
    target_pcrlb: list[list[float]]
    target_err2: list[list[float]]
    target_looked: list[list[bool]]
    target_offset: list[list[float]]
    n_scans: list[int]
    decision_ms_mean: float
    decision_ms_p95: float
    decision_ms_max: float
    objective_mean: float
    error_steps: int
    record: list[dict] | None = None  # per-step records (record=True)
    problems: list[SatStepProblem] | None = None  # per decision (record=True)
    results: list[StepResult] | None = None  # per decision, as verified by the evaluator (record=True)

    @property
    def decisions(self) -> list[SatDecision]:
        return [r.decision for r in self.results or []]

    def to_dict(self) -> dict:
        """JSON-able metrics (with the per-step ``record`` when it was kept)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("record", "problems", "results")}
        if self.record is not None:
            out["record"] = self.record
        return out


def _metrics(m: SatMission, end: str, records: list[dict], dec_ms: list[float], results: list[StepResult],
             record: bool, problems: list[SatStepProblem]) -> SatRunMetrics:
    dm = np.array(dec_ms) if dec_ms else np.zeros(1)
    objectives = [r.objective for r in results]
    targets = [[s["targets"][q] for s in records if s["targets"][q]["detected"]] for q in range(m.Qn)]
    return SatRunMetrics(
        end=end, steps=m.k, start_step=m.start_step,
        steps_scanning=(m.k - m.start_step) if m.start_step is not None else 0,
        detect_step=list(m.detect_step),
        centroid_pcrlb=[s["centroid_pcrlb"] for s in records], centroid_err2=[s["centroid_err2"] for s in records],
        target_pcrlb=[[e["pcrlb"] for e in t] for t in targets], target_err2=[[e["err2"] for e in t] for t in targets],
        target_looked=[[e["looked"] for e in t] for t in targets], target_offset=m.target_offsets.tolist(),
        n_scans=m.n_scans.tolist(), decision_ms_mean=float(dm.mean()),
        decision_ms_p95=float(np.percentile(dm, 95)), decision_ms_max=float(dm.max()),
        objective_mean=float(np.mean(objectives)) if objectives else float("nan"),
        error_steps=int(sum(r.status is Status.ERROR for r in results)),
        record=records if record else None, problems=problems if record else None,
        results=results if record else None)


def run_mission(inst: SatInstance, decide: Callable[[SatStepProblem, np.random.Generator], StepResult], seed: int,
                record: bool = False) -> SatRunMetrics:
    """One Monte Carlo run with decision maker ``decide(problem, rng) -> StepResult``.

    ``rng`` is ``np.random.default_rng([seed, 4])``, created once per mission and passed to every call.
    Every decision is checked and re-scored by ``evaluation.sat.evaluate`` (:meth:`StepResult.verified`:
    a claimed objective that disagrees makes the step ``error``; the decision is still flown).
    ``record=True`` also keeps the per-step records, the step problems and the verified results.
    """
    m = SatMission(inst, seed)
    rng = np.random.default_rng([int(seed), 4])
    records, problems, results, dec_ms = [], [], [], []
    decision: SatDecision | None = None
    while True:
        if records:
            m.step(m.k + 1, decision)
        rec = m.step_record()
        records.append(rec)
        end = m.finished()
        if end:
            break
        prob = m.problem()
        t0 = time.perf_counter()
        res = decide(prob, rng)
        ms = 1e3 * (time.perf_counter() - t0)
        res = res.verified(so.evaluate(prob, res.decision))  # checks (3.23), (3.24), (3.30), (3.31)
        decision = res.decision
        dec_ms.append(ms)
        results.append(res)
        rec.update({"objective": res.objective, "decision_ms": ms, "status": res.status.value})
        if record:
            problems.append(prob)
    return _metrics(m, end, records, dec_ms, results, record, problems)
