"""``bench placement``: every §3.6 example next to the thesis's stated values.

Per configuration the thesis states a result for: the IPOPT multistart (objective,
|theta_1 - theta_2| or pairwise azimuth differences, altitudes, time, the first start
that reached the best value), the certified interval branch-and-bound (status,
objective, bound, relative gap, time; for the minimum-distance examples 4, 5, 9 and
§3.6.6 also the same problem certified with every distance fixed at d_min), the cvxpy
convex lower bound, and whether the thesis's stated numbers are reproduced within
0.1° (altitudes compared as elevation angles).  Where they are not, the objective of
the thesis's configuration (its altitudes with the best azimuths) is shown beside
ours.  The full two-sensor altitude sweeps (0, 5, ..., 95 m) are run with both the
multistart and the global solver; the convex bound is computed for a subset.  Beyond
the thesis: Examples 10 and 11 (h_min = 0, 30, 60, 90 m) and §3.6.6 with FOUR sensors
(:data:`FOUR_SENSOR_SETS`), certified with the three-sensor time limit.  Writes
``placement.md`` and ``placement.json``; records stream to ``placement.jsonl`` (resumable)
through the runner, one task at a time; a record is reused only for the same task,
which names the global solver's bound (:data:`GLOBAL_SOLVER`).
"""

from __future__ import annotations

import json
import math
import os
import statistics
from pathlib import Path

import numpy as np

from airsurv_opt.benchmarks.machine import cell, machine_info
from airsurv_opt.evaluation.placement import elevation_deg, pair_geometry
from airsurv_opt.instances.placement import example_data, example_instance
from airsurv_opt.runner import run_many

FIXED = ["ex1", "ex2", "ex3", "ex6", "ex7", "ex8", "ex10", "ex11"]
MOVING = ["ex4", "ex5", "ex9", "track3"]


def _thesis_objective(inst, stated):
    """Objective of the thesis's stated configuration (best azimuth for 2 sensors)."""
    from airsurv_opt.estimation.fim import trace_inv_fim

    if "altitudes" not in stated or inst.d_target is None:
        return None
    d = inst.d_target
    sig, gam, eta = inst.noise()
    z = stated["altitudes"]
    r = [math.sqrt(d * d - zi * zi) for zi in z]
    if len(z) == 2:
        th = np.radians(np.linspace(0, 180, 36001)) if "azimuth_diff_deg" not in stated else np.radians([stated["azimuth_diff_deg"]])
        P = np.stack([np.stack([np.full_like(th, r[0]), np.zeros_like(th), np.full_like(th, z[0])], -1),
                      np.stack([r[1] * np.cos(th), r[1] * np.sin(th), np.full_like(th, z[1])], -1)], axis=1)
        return float(np.min(trace_inv_fim(P, sig, gam, eta)))
    if "azimuth_deg" in stated:
        th = np.radians(stated["azimuth_deg"])
        P = np.array([[ri * math.cos(t), ri * math.sin(t), zi] for ri, t, zi in zip(r, th, z)])
        return float(trace_inv_fim(P, sig, gam, eta))
    return None


def _matches(ev, stated) -> tuple[bool, list[str]]:
    d = float(np.mean(ev["target_distances"]))
    alts = ev["altitudes"]
    why = []
    if "altitudes" in stated:
        got = sorted(elevation_deg(z, d) for z in alts)
        want = sorted(elevation_deg(z, d) for z in stated["altitudes"])
        if max(abs(a - b) for a, b in zip(got, want)) > 0.1:
            why.append("altitudes")
    if "azimuth_diff_deg" in stated:
        if len(alts) == 2 and abs(ev["azimuth_diff_deg"][0][1] - stated["azimuth_diff_deg"]) > 0.1:
            why.append("azimuth difference")
        if len(alts) == 3:
            daz = [ev["azimuth_diff_deg"][i][j] for i, j in ((0, 1), (0, 2), (1, 2))]
            if max(abs(x - stated["azimuth_diff_deg"]) for x in daz) > 0.1:
                why.append("azimuth differences")
    if "azimuth_deg" in stated:
        mine, theirs = pair_geometry(alts, ev["azimuth_deg"]), pair_geometry(stated["altitudes"], stated["azimuth_deg"])
        if any(abs(m[2] - t[2]) > 0.1 or abs(elevation_deg(m[0], d) - elevation_deg(t[0], d)) > 0.1 or abs(elevation_deg(m[1], d) - elevation_deg(t[1], d)) > 0.1
               for m, t in zip(mine, theirs)):
            why.append("3-sensor geometry")
    if "sensor_distance" in stated and abs(ev["sensor_distances"][0][1] - stated["sensor_distance"]) > 1e-3:
        why.append("sensor distance")
    if "azimuth_diff_min_deg" in stated and ev["azimuth_diff_deg"][0][1] < stated["azimuth_diff_min_deg"] - 1e-6:
        why.append("azimuth difference below stated minimum")
    if "azimuth_diff_range_deg" in stated:
        lo, hi = stated["azimuth_diff_range_deg"]
        if not lo - 0.1 <= ev["azimuth_diff_deg"][0][1] <= hi + 0.1:
            why.append("azimuth difference outside stated range")
    return not why, why


#: the global solver's bound, part of every task (records of another bound are not reused)
GLOBAL_SOLVER = "interval-bb, tangent bound (placement_tangent)"

#: beyond the thesis: the three-sensor examples with four sensors
FOUR_SENSOR_SETS = {
    "ex10": [{"n_sensors": 4, "h_min": h} for h in (0.0, 30.0, 60.0, 90.0)],
    "ex11": [{"n_sensors": 4, "h_min": h} for h in (0.0, 30.0, 60.0, 90.0)],
    "track3": [{"n_sensors": 4}],
}


def _instance(example: str, setting: dict, **more):
    """The example with ``setting``; a changed sensor count drops the example's start positions."""
    extra = {}
    if "n_sensors" in setting and example_data(example).get("initial_positions") is not None:
        extra["initial_positions"] = None
    return example_instance(example, **setting, **extra, **more)


def _task(task: dict) -> dict:
    from airsurv_opt.solve.placement_convex import convex_bound
    from airsurv_opt.solve.placement_global import solve_global
    from airsurv_opt.solve.placement_local import solve_local

    inst = _instance(task["example"], task["set"])
    out = {"local": solve_local(inst).to_dict()}
    if task.get("global"):
        out["global"] = solve_global(inst, time_limit=task["time_limit"]).to_dict()
    if task.get("global") and inst.d_target_min is not None:
        # the same problem with every distance fixed at d_min: the geometry the thesis
        # compares its path-planning end points with (Figs. 3.5, 3.7/3.8, 3.13/3.14, 3.21)
        fixed = _instance(task["example"], task["set"], d_target=inst.d_target_min, d_target_min=None)
        out["fixed_at_d_min"] = solve_global(fixed, time_limit=task["time_limit"]).to_dict()
    if task.get("convex") and inst.d_target is not None:
        out["convex"] = convex_bound(inst)
    return out


def _label(setting: dict) -> str:
    return ",".join(f"{k}={v:g}" for k, v in setting.items()) or "-"


#: configurations certified by the global solver (fixed-distance examples): every
#: setting with an explicit numeric statement in the text, plus sweep end points
GLOBAL_SETS = {
    "ex1": [{"h_min": 0.0}, {"h_min": 30.0}, {"h_min": 60.0}, {"h_max": 70.0}, {"h_max": 75.0}, {"h_max": 0.0}, {"h_max": 65.0}, {"h_max": 80.0}],
    "ex2": [{"h_min": 0.0}, {"h_min": 30.0}, {"h_min": 60.0}, {"h_min": 90.0}, {"h_max": 95.0}],
    "ex3": [{"h_min": 0.0}, {"h_min": 50.0}, {"h_min": 80.0}, {"h_min": 85.0}],
    "ex6": [{"h_min": 0.0}, {"h_min": 30.0}, {"h_min": 75.0}, {"h_max": 75.0}, {"h_max": 80.0}, {"h_max": 70.0}],
    "ex7": [{"h_min": 0.0}, {"h_min": 30.0}, {"h_min": 80.0}, {"h_max": 95.0}],
    "ex8": [{"h_min": 0.0}, {"h_min": 50.0}, {"h_max": 0.0}, {"h_max": 50.0}],
    "ex10": [{"h_min": 0.0}, {"h_min": 30.0}, {"h_min": 60.0}, {"h_min": 90.0}],
    "ex11": [{"h_min": 0.0}, {"h_min": 30.0}, {"h_min": 60.0}, {"h_min": 90.0}],
    # minimum sensor-to-target distance (3.17): the static problems of the path-planning examples
    "ex4": [{}],
    "ex5": [{}],
    "ex9": [{}],
    "track3": [{}],
}


def run_placement_bench(out_dir: Path | str, *, time_limit: float = 60.0, time_limit_3: float = 600.0,
                        quick: bool = False, progress: bool = True) -> dict:
    """The benchmark (module doc).  Records stream to ``out_dir/placement.jsonl``; a stored record is reused only
    for exactly the same task (example, setting, time limit, package version); ``placement.md`` / ``.json`` are
    rewritten only when something was computed (``machine.write_reports``).  Parameters are checked before any
    work.  Returns {"summary", "markdown", "note", "computed", "reused", "out"}."""
    from airsurv_opt import __version__, params
    from airsurv_opt.benchmarks.machine import write_reports
    from airsurv_opt.runner import load_records

    params.output_dir(out_dir, "out_dir")
    time_limit = params.time_limit(time_limit)
    time_limit_3 = params.time_limit(time_limit_3, "time_limit_3")
    out_dir = Path(out_dir)
    tasks, stated_of = [], {}
    seen = set()
    for ex in FIXED + MOVING:
        data = example_data(ex)
        gsets = [tuple(sorted(s.items())) for s in GLOBAL_SETS.get(ex, [])]
        for st in data["stated"]:
            key = (ex, tuple(sorted(st["set"].items())))
            stated_of.setdefault(key, []).append(st)
            if key in seen:
                continue
            seen.add(key)
            n = data["n_sensors"]
            glob = key[1] in gsets
            tasks.append({"key": f"{ex}[{_label(st['set'])}]", "example": ex, "set": st["set"], "global": glob or n == 2,
                          "convex": glob and n == 2, "time_limit": time_limit if n == 2 else time_limit_3})
        for gs in GLOBAL_SETS.get(ex, []):
            key = (ex, tuple(sorted(gs.items())))
            if key not in seen:
                seen.add(key)
                tasks.append({"key": f"{ex}[{_label(gs)}]", "example": ex, "set": gs, "global": True, "convex": data["n_sensors"] == 2,
                              "time_limit": time_limit if data["n_sensors"] == 2 else time_limit_3})
        if not quick and data.get("sweep") and data["n_sensors"] == 2:
            for sw in data["sweep"]:
                for v in sw["values"]:
                    s = {sw["param"]: float(v), **sw["fixed"]}
                    key = (ex, tuple(sorted(s.items())))
                    if key not in seen:
                        seen.add(key)
                        tasks.append({"key": f"{ex}[{_label(s)}]", "example": ex, "set": s, "global": True, "convex": False, "time_limit": time_limit})
    for ex, sets in FOUR_SENSOR_SETS.items():
        for s in sets:
            tasks.append({"key": f"{ex}[{_label(s)}]", "example": ex, "set": s, "global": True, "convex": False,
                          "time_limit": time_limit_3})
    for t in tasks:
        t["version"] = __version__
        t["global_solver"] = GLOBAL_SOLVER
    journal = out_dir / "placement.jsonl"
    stored = load_records(journal) if journal.is_file() else {}
    done_before = {t["key"] for t in tasks if "result" in stored.get(t["key"], {})
                   and json.dumps(stored[t["key"]].get("task"), sort_keys=True) == json.dumps(t, sort_keys=True)}
    load_start = [round(x, 2) for x in os.getloadavg()]
    recs = run_many(tasks, _task, out=journal, executor="serial", progress=progress)
    rows = []
    for task, rec in zip(tasks, recs):
        ex, setting = task["example"], task["set"]
        row = {"example": ex, "setting": _label(setting), "key": task["key"]}
        if "error" in rec:
            row["error"] = rec["error"]
            rows.append(row)
            continue
        res = rec["result"]
        loc = res["local"]
        ev = loc["evaluation"]
        inst = _instance(ex, setting)
        row.update({
            "n": inst.n_sensors, "mode": inst.mode,
            "local_objective": loc["objective"], "local_time_s": loc["time_s"],
            "local_first_start": loc["stats"].get("first_start_reaching_best"), "local_starts": loc["stats"].get("starts"),
            "altitudes": [round(z, 2) for z in sorted(ev["altitudes"])],
            "azimuth_diff_deg": [round(ev["azimuth_diff_deg"][i][j], 2) for i in range(inst.n_sensors) for j in range(i + 1, inst.n_sensors)],
        })
        if "global" in res:
            g = res["global"]
            row.update({"global_status": g["status"], "global_objective": g["objective"], "global_bound": g["bound"],
                        "global_gap": g["gap"], "global_time_s": g["time_s"], "global_boxes": g["stats"].get("boxes")})
            if inst.n_sensors == 4 and g.get("evaluation"):
                gev = g["evaluation"]
                row["global_altitudes"] = [round(z, 2) for z in sorted(gev["altitudes"])]
                row["global_azimuth_diff_deg"] = [round(gev["azimuth_diff_deg"][i][j], 2) for i in range(4) for j in range(i + 1, 4)]
            if g["objective"] is not None and loc["objective"] is not None:
                row["local_finds_global"] = loc["objective"] <= g["objective"] * (1 + 1e-6) or (
                    g["bound"] is not None and loc["objective"] <= g["bound"] * (1 + 1e-4))
        if "convex" in res:
            row["convex_bound"] = res["convex"]["bound"]
        if "global" in res and inst.d_target_min is not None:
            g = res["global"]
            row["min_distance"] = True
            row["local_starts_needed"] = None if loc["stats"].get("first_start_reaching_best") is None else loc["stats"]["first_start_reaching_best"] + 1
            if g.get("evaluation"):
                row["global_distances"] = [round(d, 3) for d in g["evaluation"]["target_distances"]]
                row["global_altitudes"] = [round(z, 3) for z in g["evaluation"]["altitudes"]]
                row["global_azimuth_diff_deg"] = [round(g["evaluation"]["azimuth_diff_deg"][i][j], 2) for i in range(inst.n_sensors) for j in range(i + 1, inst.n_sensors)]
            if "fixed_at_d_min" in res:
                fx = res["fixed_at_d_min"]
                row.update({"fixed_status": fx["status"], "fixed_objective": fx["objective"], "fixed_bound": fx["bound"], "fixed_time_s": fx["time_s"]})
        sts = stated_of.get((ex, tuple(sorted(setting.items()))), [])
        if sts:
            texts, ok_all, thesis_obj, whys = [], True, None, []
            for st in sts:
                ok, why = _matches(ev, st)
                ok_all &= ok
                whys += why
                texts.append(st.get("text", ""))
                if not ok:
                    thesis_obj = _thesis_objective(inst, st)
            row["thesis"] = "; ".join(sorted(set(texts)))
            row["reproduced"] = ok_all
            if not ok_all:
                row["mismatch"] = sorted(set(whys))
                row["thesis_config_objective"] = thesis_obj
        rows.append(row)
    two = [r for r in rows if r.get("n") == 2 and "local_time_s" in r]
    g2 = [r for r in rows if r.get("n") == 2 and "global_status" in r]
    g3 = [r for r in rows if r.get("n") == 3 and "global_status" in r]
    g4 = [r for r in rows if r.get("n") == 4 and "global_status" in r]
    gm = [r for r in rows if r.get("min_distance")]
    summary = {
        "configurations": len(rows),
        "errors": sum("error" in r for r in rows),
        "stated_checked": sum("reproduced" in r for r in rows),
        "stated_reproduced": sum(bool(r.get("reproduced")) for r in rows),
        "local_median_time_s_two_sensor": statistics.median(r["local_time_s"] for r in two) if two else None,
        "local_max_first_start": max((r["local_first_start"] or 0) for r in rows if "local_first_start" in r),
        "global_two_sensor": {"runs": len(g2), "optimal": sum(r["global_status"] == "optimal" for r in g2),
                              "max_gap": max((r["global_gap"] for r in g2 if r["global_gap"] is not None), default=None),
                              "max_time_s": max((r["global_time_s"] for r in g2), default=None)},
        "global_three_sensor": {"runs": len(g3), "optimal": sum(r["global_status"] == "optimal" for r in g3),
                                "max_time_s": max((r["global_time_s"] for r in g3), default=None),
                                "max_boxes": max((r["global_boxes"] or 0 for r in g3), default=None),
                                "certified": [r["key"] for r in g3 if r["global_status"] == "optimal"],
                                "not_certified": [{"key": r["key"], "gap": r["global_gap"], "bound": r["global_bound"], "objective": r["global_objective"],
                                                   "time_s": r["global_time_s"], "boxes": r["global_boxes"],
                                                   "stopped_by": "box limit (memory guard)" if (r["global_boxes"] or 0) >= 30_000_000 else "time limit"}
                                                  for r in g3 if r["global_status"] != "optimal"]},
        "global_four_sensor": {"runs": len(g4), "optimal": sum(r["global_status"] == "optimal" for r in g4),
                               "max_time_s": max((r["global_time_s"] for r in g4), default=None),
                               "rows": [{"key": r["key"], "status": r["global_status"], "objective": r["global_objective"],
                                         "bound": r["global_bound"], "gap": r["global_gap"], "time_s": r["global_time_s"],
                                         "boxes": r["global_boxes"]} for r in g4]},
        "global_min_distance": {
            "runs": len(gm),
            "optimal": sum(r["global_status"] == "optimal" for r in gm),
            "rows": [{"key": r["key"], "status": r["global_status"], "objective": r["global_objective"], "bound": r["global_bound"],
                      "gap": r["global_gap"], "time_s": r["global_time_s"], "distances": r.get("global_distances"),
                      "local_finds_global": r.get("local_finds_global"), "local_starts_needed": r.get("local_starts_needed"),
                      "local_starts": r.get("local_starts"), "fixed_at_d_min_objective": r.get("fixed_objective"),
                      "fixed_at_d_min_status": r.get("fixed_status")} for r in gm],
        },
        "local_finds_every_certified_optimum": all(r.get("local_finds_global", True) for r in rows if r.get("global_status") == "optimal"),
    }
    resumed = sorted(t["key"] for t in tasks if t["key"] in done_before)
    load_end = [round(x, 2) for x in os.getloadavg()]
    meta = {"machine": machine_info(), "time_limit_two_sensor": time_limit, "time_limit_three_sensor": time_limit_3, "quick": quick,
            "global_solver": GLOBAL_SOLVER,
            "resumed_rows": len(resumed), "run_rows": [t["key"] for t in tasks if t["key"] not in done_before],
            "load_average_start": load_start, "load_average_end": load_end}
    md = _markdown(meta, summary, rows)
    reports = {"placement.md": md, "placement.json": json.dumps({**meta, "summary": summary, "rows": rows}, indent=1,
                                                                 default=float)}
    note = write_reports(out_dir, reports, computed=recs.computed, reused=recs.reused)
    return {"summary": {"out": str(out_dir), "computed": recs.computed, "reused": recs.reused, "note": note, **summary},
            "markdown": md, "note": note, "computed": recs.computed, "reused": recs.reused, "out": str(out_dir)}


_SHOWN = {ex: {_label(s) for s in sets} for ex, sets in GLOBAL_SETS.items()}


def _f(v: object, spec: str = ".5g") -> str:
    return cell(v, spec, missing="-")


def _min_distance_section(rows) -> list[str]:
    gm = [r for r in rows if r.get("min_distance")]
    if not gm:
        return []
    out = [
        "",
        "## Minimum sensor-to-target distance (3.17): static problems of Examples 4, 5, 9 and §3.6.6",
        "",
        "Certified by the interval branch-and-bound over (sin φ_i, azimuth_i, d_min/d_i) "
        "(`solve/placement_global_min.py`); 'fixed d = d_min' is the same problem with every distance fixed at d_min, "
        "the geometry the thesis says the trajectories end in (Figs. 3.5, 3.7/3.8, 3.14, 3.21). "
        "IPOPT: the first start (1-based) of the seeded multistart that reached its best value.",
        "",
        "| example | thesis states | status | incumbent tr(FIM⁻¹) | bound | gap | global s | altitudes (m) | distances (m) | Δθ (°) | IPOPT same optimum | IPOPT starts needed | fixed d = d_min: certified obj | fixed status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for r in gm:
        same = r.get("local_finds_global")
        name = r["example"] if r.get("setting", "-") == "-" else r.get("key", r["example"])
        out.append(
            f"| {name} | {r.get('thesis', '-').replace('|', chr(92) + '|')} | {r['global_status']} | {_f(r.get('global_objective'), '.7g')} | "
            f"{_f(r.get('global_bound'), '.7g')} | {_f(r.get('global_gap'), '.1e')} | {_f(r.get('global_time_s'), '.2f')} | "
            f"{r.get('global_altitudes', '-')} | {r.get('global_distances', '-')} | {r.get('global_azimuth_diff_deg', '-')} | "
            f"{'-' if same is None else ('yes' if same else 'no')} | {_f(r.get('local_starts_needed'))} of {_f(r.get('local_starts'))} | "
            f"{_f(r.get('fixed_objective'), '.7g')} | {r.get('fixed_status', '-')} |"
        )
        dist = r.get("global_distances") or []
        dmin = min(dist) if dist else None
        if dist and max(dist) - dmin > 1e-3 or (r.get("fixed_objective") is not None and r.get("global_objective") is not None
                                                 and r["global_objective"] < r["fixed_objective"] * (1 - 1e-6)):
            what = ("the certified optimum" if r["global_status"] == "optimal" else
                    f"the best configuration found (not certified: gap {_f(r.get('global_gap'), '.1e')}, but feasible and better than "
                    "the certified fixed-distance optimum, so the optimum is not at d_min either)")
            notes.append(
                f"* {name}: {what} is **not** at the minimum distance: sensors at {dist} m "
                f"(altitudes {r.get('global_altitudes')} m), tr(FIM⁻¹) = {_f(r.get('global_objective'), '.6g')} "
                f"(bound {_f(r.get('global_bound'), '.6g')}), against {_f(r.get('fixed_objective'), '.6g')} for the best "
                f"configuration with every distance at d_min ({r.get('fixed_status')}) — the fixed-distance geometry the thesis "
                "says its trajectories end in. The thesis states only the altitudes, which agree."
            )
        elif r.get("fixed_objective") is not None:
            notes.append(f"* {name}: the certified optimum has every sensor at d_min, as the thesis says "
                         f"(same objective as the fixed-distance problem, {_f(r.get('fixed_objective'), '.6g')}).")
    return out + [""] + notes


def _four_sensor_section(rows) -> list[str]:
    g4 = [r for r in rows if r.get("n") == 4 and "global_status" in r]
    if not g4:
        return []
    out = ["", "## Four sensors (beyond the thesis): Examples 10 and 11, §3.6.6", "",
           "The three-sensor examples with a fourth identical sensor, certified by the same branch-and-bound "
           "(7 variables with a fixed distance, 11 with the minimum distance of §3.6.6).", "",
           "| example | setting | status | incumbent tr(FIM⁻¹) | bound | gap | global s | boxes | altitudes (m) | Δθ (°) | "
           "IPOPT tr(FIM⁻¹) | IPOPT same optimum |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in g4:
        same = r.get("local_finds_global")
        out.append(f"| {r['example']} | {r['setting']} | {r['global_status']} | {_f(r.get('global_objective'), '.7g')} | "
                   f"{_f(r.get('global_bound'), '.7g')} | {_f(r.get('global_gap'), '.1e')} | {_f(r.get('global_time_s'), '.2f')} | "
                   f"{_f(r.get('global_boxes'))} | {r.get('global_altitudes', '-')} | {r.get('global_azimuth_diff_deg', '-')} | "
                   f"{_f(r.get('local_objective'), '.7g')} | "
                   f"{'-' if same is None else ('yes' if same else 'no')} |")
    return out


def _markdown(meta, summary, rows) -> str:
    m = meta["machine"]
    lines = [
        "# Placement benchmark (thesis §3.6, Examples 1–11, 4/5/9 final geometry, §3.6.6)",
        "",
        f"Date {m['date']}, host {m['host']}, {m['cpu']} ({m['cores']} cores, shared), Python {m['python']}.",
        f"Global: verified interval branch-and-bound, target relative gap 1e-4, limit {meta['time_limit_two_sensor']:g} s "
        f"(two sensors) / {meta['time_limit_three_sensor']:g} s (three and four sensors); lower bound: {meta.get('global_solver', '-')}. "
        "Local: IPOPT multistart (8 starts for N = 2, 24 for N = 3 and 4, seed 0).",
        "Convex: cvxpy A-optimal relaxation over Lipschitz-enlarged cells (a valid but loose lower bound).",
        f"This invocation ran {len(meta.get('run_rows', []))} configuration(s) ({', '.join(meta.get('run_rows', [])) or 'none'}); "
        f"the other {meta.get('resumed_rows', 0)} were resumed from placement.jsonl, i.e. measured by an earlier run "
        "(their times are from that run). "
        f"Load average (1, 5, 15 min) at the start of this invocation {meta.get('load_average_start')}, at the end {meta.get('load_average_end')}.",
        "",
        "## Summary",
        "",
        "```",
        json.dumps(summary, indent=1, default=float),
        "```",
        "",
        "## Where the certified optimum differs from the thesis's text",
        "",
    ]
    for r in rows:
        if r.get("reproduced") is False:
            lines.append(
                f"* {r['example']} ({r['setting']}): the text says \"{r.get('thesis', '')}\"; the certified optimum is altitudes "
                f"{r['altitudes']} m, azimuth differences {r['azimuth_diff_deg']}°, tr(FIM⁻¹) = {_f(r.get('global_objective'), '.6g')} "
                f"(bound {_f(r.get('global_bound'), '.6g')}), against {_f(r.get('thesis_config_objective'), '.6g')} for the thesis's "
                "configuration (its altitudes with the best azimuth separation, or its stated azimuths)."
            )
    lines += _min_distance_section(rows)
    lines += _four_sensor_section(rows)
    lines += [
        "",
        "## Configurations with a statement in the thesis text or a global run",
        "",
        "| example | setting | thesis states | reproduced | altitudes (m) | Δθ (°) | local tr(FIM⁻¹) | local s | start | global status | global obj | bound | gap | global s | convex bound | thesis config obj |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['example']} | {r['setting']} | error: {r['error']} |" + " |" * 13)
            continue
        if "thesis" not in r and r.get("setting") not in _SHOWN.get(r["example"], ()):
            continue
        rep = "-" if "reproduced" not in r else ("yes" if r["reproduced"] else "**no** (" + ", ".join(r.get("mismatch", [])) + ")")
        lines.append(
            f"| {r['example']} | {r['setting']} | {r.get('thesis', '-').replace('|', chr(92) + '|')} | {rep} | {r['altitudes']} | {r['azimuth_diff_deg']} | "
            f"{_f(r['local_objective'], '.6g')} | {_f(r['local_time_s'], '.2f')} | {r['local_first_start']} | {r.get('global_status', '-')} | "
            f"{_f(r.get('global_objective'), '.6g')} | {_f(r.get('global_bound'), '.6g')} | {_f(r.get('global_gap'), '.1e')} | "
            f"{_f(r.get('global_time_s'), '.2f')} | {_f(r.get('convex_bound'), '.4g')} | {_f(r.get('thesis_config_objective'), '.6g')} |"
        )
    lines += ["", "Sweep points without a statement in the text are in placement.json (local and global for every two-sensor point).", ""]
    return "\n".join(lines)
