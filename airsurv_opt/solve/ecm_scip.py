"""Global (SCIP) lower bound for one step of the JPPAPS receding-horizon problem (4.30).

``solve_step(prob, ...)`` solves each of the two mode patterns of (4.30) (``mode_patterns``; the
mixed-integer form with the mode bit binary is the minimum over the two patterns) with PySCIPOpt's
spatial branch-and-bound on a model that **underestimates the objective of
``evaluation.ecm.evaluate`` pointwise in the controls**, so that SCIP's dual bound is a valid lower
bound of the per-step optimum.  It returns a :class:`result.StepResult`: the decision is SCIP's best
incumbent, ``objective`` the numpy evaluator's value there, ``bound`` the dual bound; ``optimal`` only
when that bound proves the incumbent within ``optimal_gap``, else ``time_limit`` (a time or node limit
stopped the search before the proof).  ``stats["patterns"]`` holds the per-pattern StepResults.

The model, by responsibility:

* ``solve.ecm_reach``: rigorous reachable sets of the waypoints and the interval analysis that decides
  the branches of P_d (4.33)–(4.35) and of the FOV over them;
* ``solve.ecm_scip_forms``: the P_d forms (exact ≤ forms, binary forms, sigma points), the IRF by SOS2,
  the FIM (3.5b)/(3.11b) and the penalties (4.23)–(4.29);
* ``solve.ecm_trace_cuts``: the convex predicted-PCRLB traces (4.16)–(4.19) and their gradient cuts;
* ``solve.ecm_scip_model``: the model of one pattern built from these parts (exact kinematics (4.2)–(4.4));
* this module: the cut-refinement rounds (Kelley) and the two patterns.  After each SCIP solve a cut at
  the incumbent's information is added and SCIP is run again.  Every round's model underestimates the
  objective, so every round's dual bound is valid; the reported bound is the best of them.

Why the ``≤``/epigraph forms are exact at the optimum and valid always: φ_h is nonincreasing in each
I (Loewner), I is Σ r·FIM with FIM ⪰ 0, r(P_d) is nondecreasing (checked at build time), so the model
minimum over the auxiliary variables at fixed controls equals max_cuts(I(controls)) ≤ the true value,
with equality when a cut at that point is present (``model_value_at`` adds it; tests compare with
``evaluate``: agreement to ~1e-6 relative with SCIP 9, ~1e-5 with SCIP 10).

Caveats (what "valid" rests on):

* SCIP's tolerances: the solves use ``numerics/feastol`` = ``FEASTOL`` = 1e-7 (relative for large
  values).  The information equalities enter the cuts with gradients ~1e3–1e4 m², so the model's value can
  sit up to ~1e-6 relative *below* the evaluator with SCIP 9 (1e-5 with SCIP's default feastol 1e-6), and
  up to ~1e-5 with SCIP 10 (PySCIPOpt 6.x: measured 1.0e-5 on 4.6.1, 1.3e-4 at feastol 1e-6, 8e-8 at
  1e-8).  The bound is therefore valid up to that; gaps below it are not resolved.
* SCIP itself: point boxes make the presolve round to "infeasible", so ``model_value_at`` fixes the
  controls to small boxes.  A solve that ends "infeasible" never contributes a bound (except under
  ``objlimit``, where it is SCIP's proof that no plan beats the limit).
* Relaxed nodes (a branch without a binary form undecided over the reachable set) make the bound valid but
  loose; the relaxed bound is max(base, 0.02) for ``detection.pd_model`` with a constant base.
* The mixed-integer form (mode bit as a binary) is solved as its two mode patterns; with a known value
  (``solve_step(primal=…)``) the pattern that cannot beat it is closed by SCIP under an objective limit.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate, mode_patterns
from airsurv_opt.result import Status, StepResult, relative_gap
from airsurv_opt.solve.ecm_scip_model import build_model, plan_of
from airsurv_opt.solve.ecm_trace_cuts import cut

FEASTOL = 1e-7  # SCIP numerics/feastol of the solves
OPTIMAL_GAP = 1e-6  # relative gap at which a SCIP bound proves a plan optimal (the model's validity: ~1e-6)


def model_value_at(prob: StepProblem, modes: np.ndarray, bank: np.ndarray, fpa: np.ndarray,
                   feastol: float | None = FEASTOL,
                   time_limit: float = 30.0) -> dict:
    """The SCIP model's objective with the controls fixed to (bank, fpa) (a box of half-width ``fix_tol``) and a
    cut at their information (so the trace epigraph is tight there): equals ``evaluate`` when no node is
    relaxed, up to SCIP's tolerances and the box (tests).  Returns value, status, fix_tol, ref (the
    evaluator), n_relaxed, nodes (the pd_nodes) and I (the information at the solution)."""
    c = cut(prob, bank, fpa, modes)
    ref = float(evaluate(prob, np.asarray(bank)[None], np.asarray(fpa)[None], np.asarray(modes)[None])[0])
    # smallest control box on which SCIP is numerically sound: on near-point boxes its presolve can round to
    # "infeasible" or (binary P_d nodes) stop above the evaluator's value, which a box containing the point
    # cannot have if the model is valid — such results are discarded and the box widened
    for fix_tol in (1e-8, 1e-6, 1e-4):
        b = build_model(prob, modes, [c], 1.0, fix=(bank, fpa), time_limit=time_limit, feastol=feastol,
                        fix_tol=fix_tol)
        b.m.optimize()
        ok = b.m.getNSols() > 0 and b.m.getStatus() in ("optimal", "gaplimit")
        if ok and b.m.getObjVal() <= ref + 2e-6 * abs(ref):
            break
    return {"value": b.m.getObjVal() if ok else float("nan"), "status": b.m.getStatus(), "fix_tol": fix_tol, "ref": ref,
            "n_relaxed": b.n_relaxed, "nodes": b.nodes,
            "I": np.array([[b.m.getVal(v) for v in b.Ivars[k]] for k in sorted(b.Ivars)]) if ok else None}


def _initial_points(prob: StepProblem, n_sobol: int, hints) -> list:
    """Cut points: level flight, the four corner plans, ``n_sobol`` scrambled-Sobol plans, ``hints``."""
    S, H = prob.S, prob.H
    pts = [(np.zeros((S, H)), np.zeros((S, H)))]
    for sb in (-1.0, 1.0):
        for sf in (-1.0, 1.0):
            pts.append((np.full((S, H), sb * prob.max_bank), np.full((S, H), sf * prob.max_fpa)))
    if n_sobol:
        from scipy.stats import qmc

        u = qmc.Sobol(2 * S * H, scramble=True, seed=7).random(n_sobol)
        for row in 2 * u - 1:
            pts.append((row[: S * H].reshape(S, H) * prob.max_bank, row[S * H:].reshape(S, H) * prob.max_fpa))
    pts += list(hints or [])
    return pts


def _status(objective: float, bound: float, optimal_gap: float) -> Status:
    gap = relative_gap(objective, bound)
    return Status.OPTIMAL if gap is not None and gap <= optimal_gap else Status.TIME_LIMIT


def solve_pattern(prob: StepProblem, modes: np.ndarray, time_limit: float | None = 60.0,
                  hint: tuple[np.ndarray, np.ndarray] | None = None, max_rounds: int = 2,
                  n_sobol: int = 16, tol: float = 1e-6, quiet: bool = True, feastol: float | None = FEASTOL,
                  objlimit: float | None = None, node_limit: int | None = None,
                  optimal_gap: float = OPTIMAL_GAP) -> StepResult:
    """SCIP on one mode pattern with gradient-cut rounds (module doc); ``hint`` = (bank, fpa) start.

    ``time_limit`` (s over all rounds, None: none) and ``node_limit`` (branch-and-bound nodes per round,
    None: none; with a node limit and no time limit the result does not depend on the machine).
    ``objlimit``: a known objective value (e.g. the other pattern's); SCIP then only looks for plans below it
    and, when it proves there are none, the pattern's bound is ``objlimit`` (valid: the model underestimates).
    Returns the pattern's StepResult: decision = the best plan found (SCIP's incumbents and the start, scored by
    the evaluator), bound = the best dual bound of the rounds; ``stats``: scip_primal (SCIP's incumbent value in
    its underestimating model, last round), scip_status (per round), rounds, n_cuts, n_relaxed, relaxed_why,
    trail (per round: time limit, dual bound, model / evaluator primal, status, nodes)."""
    t0 = time.perf_counter()
    modes = np.asarray(modes, bool)
    cuts = [cut(prob, b, f, modes) for b, f in _initial_points(prob, n_sobol, [hint] if hint is not None else [])]
    base_pts = _initial_points(prob, 0, [])
    vals = evaluate(prob, np.array([b for b, _ in base_pts]), np.array([f for _, f in base_pts]),
                    np.broadcast_to(modes, (len(base_pts), prob.H)))
    sigma = max(1.0, float(np.min(np.abs(vals))))
    best = {"dual": -np.inf, "eval": np.inf, "bank": None, "fpa": None}
    if hint is None:  # SCIP's start: the best of the cut points
        pts = _initial_points(prob, n_sobol, [])
        ev = evaluate(prob, np.array([b_ for b_, _ in pts]), np.array([f_ for _, f_ in pts]),
                      np.broadcast_to(modes, (len(pts), prob.H)))
        hint = pts[int(np.argmin(ev))]
    best.update(eval=float(evaluate(prob, hint[0][None], hint[1][None], modes[None])[0]), bank=hint[0], fpa=hint[1])
    status, rounds, nodes, scip_primal, n_rel, why, trail = [], 0, 0, np.nan, 0, [], []
    message = ""
    for rnd in range(max_rounds):
        if time_limit is None:
            tl = None
        else:
            left = time_limit - (time.perf_counter() - t0)
            if left <= 1.0:
                break
            tl = left / (max_rounds - rnd) if rnd < max_rounds - 1 else left
        b = build_model(prob, modes, cuts, sigma, hint=(best["bank"], best["fpa"]) if best["bank"] is not None else None,
                        time_limit=tl, quiet=quiet, feastol=feastol, node_limit=node_limit)
        n_rel = b.n_relaxed
        why = sorted({nd.get("why") for nd in b.nodes.values() if nd["kind"] == "relaxed"})
        if objlimit is not None:
            b.m.setObjlimit(objlimit / sigma)
        b.m.optimize()
        rounds += 1
        status.append(b.m.getStatus())
        nodes += int(b.m.getNNodes())
        if objlimit is not None and status[-1] == "infeasible":  # proved: nothing below objlimit
            best["dual"] = max(best["dual"], float(objlimit))
            trail.append({"time_limit": tl, "dual": float(objlimit), "status": "no plan below objlimit",
                          "nodes": int(b.m.getNNodes())})
            message = "closed: no plan below the objective limit"
            break
        db = float(b.m.getDualbound())
        if status[-1] != "infeasible" and np.isfinite(db) and abs(db) < 1e19:  # never take +inf from a failed solve
            best["dual"] = max(best["dual"], sigma * db)
        if b.m.getNSols() == 0:
            continue
        sol = b.m.getBestSol()
        scip_primal = sigma * float(b.m.getSolObjVal(sol))
        bank, fpa = plan_of(b, prob, sol)
        ev = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
        trail.append({"time_limit": tl, "dual": sigma * float(b.m.getDualbound()), "model_primal": scip_primal,
                      "eval": ev, "status": status[-1], "nodes": int(b.m.getNNodes())})
        if ev < best["eval"]:
            best.update(eval=ev, bank=bank, fpa=fpa)
        # stop when the model is tight at its incumbent and the gap is closed
        if ev - scip_primal <= tol * max(abs(ev), 1.0) and status[-1] == "optimal":
            break
        cuts.append(cut(prob, bank, fpa, modes))
    return StepResult(status=_status(best["eval"], best["dual"], optimal_gap),
                      decision=Decision(bank=best["bank"], fpa=best["fpa"], mode=modes), objective=best["eval"],
                      bound=best["dual"], time_s=time.perf_counter() - t0, sense="min", nodes=nodes, message=message,
                      stats={"scip_primal": scip_primal, "scip_status": status, "rounds": rounds, "n_cuts": len(cuts),
                             "n_relaxed": n_rel, "relaxed_why": why, "trail": trail})


def solve_step(prob: StepProblem, time_limit: float | None = 120.0, hints: dict | None = None,
               primal: float | None = None, optimal_gap: float = OPTIMAL_GAP, **kw: Any) -> StepResult:
    """Both mode patterns of (4.30); ``hints`` {pattern index: (bank, fpa)}; ``kw``: ``solve_pattern``'s
    options (``node_limit``, ``max_rounds``, …).  The step's valid lower bound is the minimum of the two
    patterns' bounds; the decision is the better pattern's plan; ``stats["patterns"]``: the pattern
    StepResults in the order of ``mode_patterns``.

    With a known objective value ``primal`` (e.g. the exact RHC's), the patterns without a hint are solved
    first, each with at most its even share of ``time_limit`` and ``objlimit=primal`` (a pattern that
    cannot beat ``primal`` is closed as soon as SCIP proves it); the time left goes to the hinted pattern."""
    t0 = time.perf_counter()
    pats = mode_patterns(prob.H)
    hints = hints or {}
    order = sorted(range(len(pats)), key=lambda i: i in hints)  # hinted pattern(s) last
    res = [None] * len(pats)
    for n_done, i in enumerate(order):
        share = None
        if time_limit is not None:
            left = time_limit - (time.perf_counter() - t0)
            share = left / (len(pats) - n_done)
        lim = primal if (primal is not None and i not in hints) else None
        res[i] = solve_pattern(prob, pats[i], share, hint=hints.get(i), objlimit=lim, optimal_gap=optimal_gap, **kw)
    j = int(np.argmin([r.objective for r in res]))
    bound = float(min(r.bound for r in res))
    return StepResult(status=_status(res[j].objective, bound, optimal_gap), decision=res[j].decision,
                      objective=res[j].objective, bound=bound, time_s=time.perf_counter() - t0, sense="min",
                      nodes=sum(r.nodes for r in res), stats={"patterns": res})
