"""Global verification of the exact RHC of (4.30) on sampled steps: IPOPT multistart vs a certified lower bound.

``global_check(scenario, n_steps, time_limit, ...)`` flies JPPAPS-GA missions (as ``benchmarks.ecm``'s gap
study does: the ``_GapRecorder`` decision maker, every ``every``-th step sampled, the steps shared evenly
among the mission ``seeds``), and on each sampled step runs the exact RHC (``solve.rhc_ecm.solve``) and the
global bound, ``time_limit`` s per step split over the two mode patterns, the exact plan as the start of its
pattern and the exact objective as the value the other pattern is pruned against:

* ``bound="bnb"`` (default): the spatial branch-and-bound on the path controls of ``solve.ecm_bnb``
  (``node_limit`` = boxes per pattern, default 20 000);
* ``bound="scip"``: SCIP on the MINLP model of ``solve.ecm_scip`` (``node_limit`` = SCIP nodes per cut round).

Per step: exact objective, the bound's incumbent scored by the numpy evaluator, the lower bound (valid: see
the two modules), the certified gap of the exact plan (exact − bound)/|exact|, whether exact ≤ the incumbent,
nodes, times.  With ``time_limit=None`` the bound does not depend on the machine.  Writes ``{name}.md`` /
``.json``.
"""

from __future__ import annotations

import copy
import json
import os
import shlex
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.benchmarks.ecm import _GapRecorder
from airsurv_opt.benchmarks.machine import machine_info

if TYPE_CHECKING:
    from airsurv_opt.evaluation.ecm import StepProblem


class _StepSampler(_GapRecorder):
    """The gap study's GA decision maker, recording a copy of every ``every``-th ``StepProblem``."""

    def __init__(self, every: int, seed: int, n_max: int):
        super().__init__(every, 0, seed)
        self.problems, self.n_max = [], n_max

    def __call__(self, prob, rng: np.random.Generator):
        if prob.k % self.every == 0 and len(self.problems) < self.n_max:
            self.problems.append((prob.k, copy.deepcopy(prob)))
        return self.ga(prob, rng)


def sample_steps(scenario: str, n_steps: int, seeds: Sequence[int] = (0,), every: int = 5,
                 steps: int | None = None) -> list[tuple[int, int, StepProblem]]:
    """[(seed, k, StepProblem)] of GA-flown missions of ``scenario`` (every ``every``-th step, ``n_steps`` shared
    evenly by the ``seeds``)."""
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.missions.ecm_tracking import run_mission

    out = []
    for i, s in enumerate(seeds):
        need = -(-(n_steps - len(out)) // (len(seeds) - i))  # the steps left, shared evenly by the seeds left
        if need <= 0:
            break
        sc = open_ecm(scenario, steps if steps is not None else min(open_ecm(scenario).steps, every * need + 1))
        rec = _StepSampler(every, s, need)
        run_mission(sc, rec, s)
        out += [(s, k, p) for k, p in rec.problems]
    return out[:n_steps]


def global_check(scenario: str = "4.6.1", n_steps: int = 10, time_limit: float | None = 60.0,
                 seeds: Sequence[int] = (0,),
                 every: int = 5, out_dir: Path | None = Path("airsurv-runs/bench"), name: str = "ecm_global",
                 progress: bool = True, node_limit: int | None = None, bound: str = "bnb", gap: float = 5e-6) -> dict:
    """Exact RHC vs the global bound (``bound``: "bnb" | "scip", module doc) on ``n_steps`` sampled steps;
    ``gap``: the relative gap at which the branch-and-bound closes a box; writes ``{name}.md``/``.json`` under
    ``out_dir``.  Parameters are checked before any work (one-line ParameterError / InstanceError)."""
    from airsurv_opt import params
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.instances.library import open_ecm

    n_steps = params.integer(n_steps, "n_steps", minimum=1)
    if time_limit is not None:
        time_limit = params.time_limit(time_limit)
    if node_limit is not None:
        node_limit = params.integer(node_limit, "node_limit", minimum=1)
    seeds = tuple(params.seed(s) for s in seeds)
    if not seeds:
        raise ParameterError("seeds: give at least one mission seed")
    every = params.integer(every, "every", minimum=1)
    if out_dir is not None:
        params.output_dir(out_dir, "out_dir")
    if not name or "/" in name or name in (".", ".."):
        raise ParameterError(f"name: must be a file stem (no '/'), got {name!r}")
    if bound not in ("bnb", "scip"):
        raise ParameterError(f"bound: 'bnb' or 'scip', got {bound!r}")
    open_ecm(scenario)
    from airsurv_opt.evaluation.ecm import mode_patterns
    from airsurv_opt.solve import ecm_bnb, ecm_scip, rhc_ecm

    t_all = time.perf_counter()
    source = _source_state()  # at the start: the code this process imports
    probs = sample_steps(scenario, n_steps, seeds, every)
    rows = []
    load0 = os.getloadavg()
    for i, (seed, k, prob) in enumerate(probs):
        rng = np.random.default_rng([seed, k])
        if i == 0:
            rhc_ecm.solve(prob, rng)  # warm-up (CasADi / IPOPT construction), untimed
        ex = rhc_ecm.solve(prob, rng)
        pats = mode_patterns(prob.H)
        plan = ex.decision
        hints = {j: (plan.bank, plan.fpa) for j in range(len(pats)) if np.array_equal(pats[j], plan.mode)}
        if bound == "bnb":
            sr = ecm_bnb.solve_step(prob, hints=hints, primal=ex.objective, gap=gap, time_limit=time_limit,
                                    **({} if node_limit is None else {"node_limit": node_limit}))
        else:
            sr = ecm_scip.solve_step(prob, time_limit, hints=hints, primal=ex.objective, node_limit=node_limit)
        tol = 1e-9 * max(1.0, abs(ex.objective))
        den = max(abs(ex.objective), 1e-12)
        best = min(ex.objective, sr.objective)
        row = {"seed": seed, "k": k, "exact": ex.objective, "exact_per_pattern": ex.stats["per_pattern"],
               "exact_modes": plan.mode.astype(int).tolist(), "exact_s": ex.time_s,
               "scip_primal_eval": sr.objective, "scip_dual_bound": sr.bound,
               "gap_exact": (ex.objective - sr.bound) / den,
               "gap_best": (best - sr.bound) / max(abs(best), 1e-12),
               "exact_le_scip_primal": bool(ex.objective <= sr.objective + tol),
               "bound_le_exact": bool(sr.bound <= ex.objective + tol),
               "scip_s": sr.time_s, "scip_status": sr.status.value,
               "bound_method": bound, "patterns": [_pattern_row(p, bound) for p in sr.stats["patterns"]]}
        rows.append(row)
        if progress:
            print(f"[{i + 1}/{len(probs)}] seed {seed} k {k}: exact {ex.objective:.6g}, incumbent "
                  f"{sr.objective:.6g}, bound {sr.bound:.6g}, gap {row['gap_exact']:.2e} "
                  f"({sr.time_s:.0f} s)", flush=True)
        if out_dir is not None:  # write after every step (a long run interrupted keeps what it measured)
            _write(Path(out_dir), name, scenario, n_steps, time_limit, rows, load0, time.perf_counter() - t_all,
                   seeds, every, source, node_limit=node_limit)
    return {"scenario": scenario, "rows": rows, "summary": _summary(rows)}


def _pattern_row(p, bound: str) -> dict:
    """The per-pattern record of a row (the SCIP fields are absent / empty for the branch-and-bound)."""
    row = {"modes": p.decision.mode.astype(int).tolist(), "dual_bound": p.bound, "eval_primal": p.objective,
           "bb_nodes": p.nodes, "time_s": p.time_s}
    if bound == "scip":
        row.update(scip_model_primal=p.stats["scip_primal"], status=p.stats["scip_status"], rounds=p.stats["rounds"],
                   cuts=p.stats["n_cuts"], relaxed_nodes=p.stats["n_relaxed"], relaxed_why=p.stats["relaxed_why"])
    else:
        row.update(status=["limit" if p.stats["limited"] else "closed"], open_boxes=p.stats["open_boxes"],
                   relaxed_nodes=0, relaxed_why=[])
    return row


def _summary(rows):
    g = np.array([r["gap_exact"] for r in rows]) if rows else np.array([np.nan])
    return {"steps": len(rows), "bound_le_exact_violations": int(sum(not r["bound_le_exact"] for r in rows)),
            "exact_le_scip_primal": int(sum(r["exact_le_scip_primal"] for r in rows)),
            "gap_exact_median": float(np.median(g)), "gap_exact_max": float(np.max(g)),
            "gap_le_1e-5": int(np.sum(g <= 1e-5)) if rows else 0,
            "bound_s_max": float(max((r["scip_s"] for r in rows), default=np.nan)),
            "steps_with_relaxed_nodes": int(sum(any(p["relaxed_nodes"] for p in r["patterns"]) for r in rows))}


def _source_state():
    """git HEAD and uncommitted files under airsurv_opt/ (other ECM files may be edited in the same tree)."""
    try:
        import subprocess

        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=False).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "airsurv_opt"], capture_output=True,
                               text=True, check=False).stdout.split("\n")
    except OSError:
        head, dirty = None, []
    return head, dirty


def _write(out_dir: Path, name, scenario, n_steps, time_limit, rows, load0, wall, seeds=(0,), every=5, source=None,
           load1=None, mi=None, node_limit=None):
    out_dir.mkdir(parents=True, exist_ok=True)
    limits = ("no time limit" if time_limit is None else f"time limit {time_limit:g} s") + \
        ("" if node_limit is None else f", node limit {node_limit}")
    mi = mi or machine_info()
    head, dirty = source or _source_state()
    data = {"machine": mi, "seeds": list(seeds), "every": every, "git_head": head, "uncommitted": [d for d in dirty if d.strip()], "scenario": scenario, "n_steps_requested": n_steps, "time_limit_s": time_limit,
            "node_limit": node_limit,
            "loadavg_start": load0, "loadavg_end": load1 or os.getloadavg(), "wall_s": wall, "summary": _summary(rows),
            "rows": rows}
    (out_dir / f"{name}.json").write_text(json.dumps(data, indent=1, default=float))
    sm = data["summary"]
    seeds_s = ", ".join(str(x) for x in seeds)
    method = rows[0].get("bound_method", "scip") if rows else "bnb"
    engine = ("branch-and-bound on the path controls (solve/ecm_bnb.py)" if method == "bnb" else
              f"SCIP (PySCIPOpt {mi['versions'].get('pyscipopt')}, solve/ecm_scip.py)")
    md = [(f"# Exact RHC (4.30) vs certified lower bound — {mi['date']} on {mi['cpu']} ({mi['cores']} cores, "
           "shared)"), "",
          (f"Scenario {scenario}; every {every}th step of JPPAPS-GA missions (seeds {seeds_s}); bound: {engine}, "
           f"{limits} per step (both mode patterns); load "
           f"average {load0[0]:.1f} → {data['loadavg_end'][0]:.1f}; wall {wall:.0f} s; objective source: git "
           f"{data['git_head'] or '?'}{' + uncommitted ' + str(len(data['uncommitted'])) + ' file(s)' if data['uncommitted'] else ''}."),
          "",
          ("| seed | k | exact (IPOPT multistart) | incumbent of the bound (evaluator) | lower bound | gap (exact − bound)/exact "
           "| exact ≤ incumbent | status per pattern (passive-first / active-first) | nodes per pattern | exact s | bound s |"),
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = " / ".join(("closed: no plan < exact" if p["status"][-1] == "infeasible" else p["status"][-1])
                        if p["status"] else "–" for p in r["patterns"])
        nn = " / ".join(str(p["bb_nodes"]) for p in r["patterns"])
        md.append(f"| {r['seed']} | {r['k']} | {r['exact']:.6f} | {r['scip_primal_eval']:.6f} | {r['scip_dual_bound']:.6f} "
                  f"| {r['gap_exact']:.2e} | {'yes' if r['exact_le_scip_primal'] else 'no'} | {st} | {nn} | "
                  f"{r['exact_s']:.2f} | {r['scip_s']:.0f} |")
    viol = sm["bound_le_exact_violations"]
    md += ["", (f"Summary: {sm['steps']} steps; bound ≤ exact on every step: "
                f"**{'yes' if viol == 0 else 'NO (' + str(viol) + ')'}**; certified gap ≤ 1e-5 on "
                f"**{sm['gap_le_1e-5']} of {sm['steps']}** steps; gap of the exact plan median "
                f"{sm['gap_exact_median']:.2e}, max {sm['gap_exact_max']:.2e}; slowest bound {sm['bound_s_max']:.0f} s; "
                f"exact ≤ incumbent on {sm['exact_le_scip_primal']} of {sm['steps']} steps."), ""]
    if method == "bnb":
        md += [("The bound is that of a best-first branch-and-bound over boxes of the 2SH path controls: per box, "
                "a gradient cut of the convex predicted-PCRLB traces (at the exact plan and at the box centre), "
                "P_d replaced by the node's rigorous upper bound or — where every branch of (4.33)–(4.35) is decided "
                "on the box (a base M_c/N_c below 0.02 included; a LOS straddling ρ1 or ρ2 where (4.35) cannot switch "
                "as the clipped (4.34)) — kept as a Lipschitz function of the waypoint (an undecided FOV: the in-FOV "
                "node's upper bound, P_d = 0 outside), and a mean-value form with interval "
                "gradients (outward rounding) of the separable remainder; penalties by interval extension. Nodes = "
                "boxes bounded; \"closed\" = every box is within the gap of the best known value (for the pattern "
                "without the exact plan: of the exact value). Valid up to floating point, ~1e-12 relative "
                "(`airsurv_opt/solve/ecm_bnb.py`)."), ""]
    else:
        md += [("The bound is SCIP's dual bound of a model that underestimates the objective pointwise (exact "
                "kinematics, FIM, IRF, penalties, P_d — branches the reachable set does not decide by binaries; "
                "gradient cuts of the convex predicted-PCRLB traces), valid up to SCIP's tolerances, ~1e-6 relative "
                "(`airsurv_opt/solve/ecm_scip.py`). \"closed\" = SCIP proved the pattern has no plan below the exact "
                "value."), ""]
    command = ["airsurv-opt", "bench", "ecm-global", "--scenario", str(scenario), "--steps", str(n_steps),
               *([] if time_limit is None else ["--time-limit", f"{time_limit:g}"]), "--seeds", ",".join(str(x) for x in seeds), "--every", str(every),
               *([] if node_limit is None else ["--node-limit", str(node_limit)]),
               *([] if method == "bnb" else ["--bound", method]), "--name", name, "--out", str(out_dir)]
    md += [f"Command: `{shlex.join(command)}`", ""]
    (out_dir / f"{name}.md").write_text("\n".join(md) + "\n")


def rewrite(path: Path = Path("benchmarks/results/ecm_global.json")) -> None:
    """Re-render ``.md`` (and ``.json``) from a stored ``.json`` (same rows, machine stamp, load, source state)."""
    d = json.loads(Path(path).read_text())
    _write(Path(path).parent, Path(path).stem, d["scenario"], d["n_steps_requested"], d["time_limit_s"], d["rows"],
           tuple(d["loadavg_start"]), d["wall_s"], tuple(d.get("seeds", (0,))), d.get("every", 5),
           (d.get("git_head"), d.get("uncommitted", [])), tuple(d["loadavg_end"]), d["machine"], d.get("node_limit"))
