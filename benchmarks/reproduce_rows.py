"""Re-run a seeded sample of committed benchmark rows and compare the numbers (time fields ignored).

    python benchmarks/reproduce_rows.py benchmarks/results/ecm-4.6.1-ppa1p1.jsonl --per 10 --rtol 1e-6

prints one line per re-run row (``same`` or the first differences, committed vs now) and a summary.
``--root DIR`` runs the tasks with another checkout's package (e.g. a ``git worktree`` of an older
commit), to tell a change of the code from a stale committed row.  Reads the results; writes nothing.
"""
import argparse
import collections
import importlib
import json
import math
import re
import sys
import time
from pathlib import Path

RUNNERS = [("coverage_exact", None), ("crossval_coverage", "airsurv_opt.crossval_coverage:_task"),
           ("coverage.", "airsurv_opt.benchmarks.coverage:_task"), ("ecm-", "airsurv_opt.montecarlo.ecm:run_task"),
           ("sat-", "airsurv_opt.montecarlo.sat:run_task")]
TIME = re.compile(r"(^|_)(time|times|ms|s|seconds|wall|loadavg|elapsed|decision_ms.*|.*_ms|.*_ms_.*|time_s|.*time.*)$")


RTOL = 0.0
ROOT = ''


def runner(name):
    for prefix, ref in RUNNERS:
        if name.startswith(prefix):
            if ref is None:
                return None
            mod, _, fn = ref.partition(":")
            if ROOT and mod.startswith("airsurv_opt.montecarlo"):
                mod = {"airsurv_opt.montecarlo.ecm": "airsurv_opt.missions.ecm_montecarlo",
                       "airsurv_opt.montecarlo.sat": "airsurv_opt.missions.sat_montecarlo"}[mod]
            try:
                return getattr(importlib.import_module(mod), fn)
            except ModuleNotFoundError:  # the layout before the montecarlo/ package
                old = {"airsurv_opt.montecarlo.ecm": "airsurv_opt.missions.ecm_montecarlo",
                       "airsurv_opt.montecarlo.sat": "airsurv_opt.missions.sat_montecarlo"}[mod]
                return getattr(importlib.import_module(old), fn)
    return None


def diff(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k in ("error_steps", "claimed_mismatch"):  # the count of re-scoring disagreements, renamed
                continue
            if TIME.search(str(k)) or "time" in str(k) or str(k).endswith("_ms") or "_ms_" in str(k):
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'new' if k in b else 'old'}")
                continue
            out += diff(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} vs {len(b)}"]
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out += diff(x, y, f"{path}[{i}]")
        return out
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    if isinstance(a, float) and isinstance(b, float) and RTOL and abs(a - b) <= RTOL * max(abs(a), abs(b)):
        return []
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file"); ap.add_argument("--per", type=int, default=10); ap.add_argument("--methods", default="")
    ap.add_argument("--rename", default="", help="old=new key renames applied to the committed row, comma-separated")
    ap.add_argument("--rtol", type=float, default=0.0)
    ap.add_argument("--root", default="", help="run the tasks with the package at this checkout (e.g. /tmp/pre)")
    ap.add_argument("--keys", default="", help="file of row keys to run (one per line)")
    a = ap.parse_args()
    global ROOT
    ROOT = a.root
    if a.root:
        sys.path.insert(0, a.root)
        import airsurv_opt
        assert airsurv_opt.__file__.startswith(a.root), airsurv_opt.__file__
    only = set(Path(a.keys).read_text().split()) if a.keys else None
    global RTOL
    RTOL = a.rtol
    path = Path(a.file)
    fn = runner(path.name)
    rows = [json.loads(l) for l in path.open()]
    rows.sort(key=lambda r: (r["task"].get("method", ""), r["task"].get("seed", 0)))
    per = collections.Counter()
    ok = bad = 0
    renames = dict(kv.split("=") for kv in a.rename.split(",") if kv)
    for r in rows:
        m = r["task"].get("method", r["task"].get("spec", ""))
        if a.methods and m not in a.methods.split(","):
            continue
        if per[m] >= a.per or (only is not None and r["key"] not in only):
            continue
        per[m] += 1
        t0 = time.time()
        new = json.loads(json.dumps(fn(dict(r["task"])), default=lambda v: v.tolist() if hasattr(v, "tolist") else str(v)))
        old = {renames.get(k, k): v for k, v in r["result"].items()}
        d = diff(old, new)
        ok += not d
        bad += bool(d)
        print(f"{r['key']}: {'same' if not d else 'DIFF ' + '; '.join(d[:4]) + (f' (+{len(d) - 4})' if len(d) > 4 else '')}"
              f"  [{time.time() - t0:.1f} s]", flush=True)
    print(f"SUMMARY {path.name}: {ok} same, {bad} different")


if __name__ == "__main__":
    main()
