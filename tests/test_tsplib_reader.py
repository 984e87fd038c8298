"""The TSPLIB / OPLib reader: keywords, sections, every weight type and explicit layout, one-line errors."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances.tsplib import EXPLICIT_FORMATS, looks_like_tsplib, read_tsplib, tsplib_weights

HEAD = "NAME : t{n}\nTYPE : OP\nDIMENSION: {n}\nCOST_LIMIT : {limit}\nEDGE_WEIGHT_TYPE : {ewt}\n"


def _write(tmp_path, body, name="t.oplib"):
    p = tmp_path / name
    p.write_text(body)
    return p


def _coords_file(tmp_path, coords, ewt="EUC_2D", limit=10, scores=None, depot=1):
    scores = scores or [1] * len(coords)
    body = HEAD.format(n=len(coords), limit=limit, ewt=ewt) + "NODE_COORD_SECTION\n"
    body += "".join(f"{i + 1} {x} {y}\n" for i, (x, y) in enumerate(coords))
    body += "NODE_SCORE_SECTION\n" + "".join(f"{i + 1} {s}\n" for i, s in enumerate(scores))
    return _write(tmp_path, body + f"DEPOT_SECTION\n {depot}\n -1\nEOF\n")


def test_euc_2d_is_rounded_to_the_nearest_integer_and_ceil_2d_up(tmp_path):
    coords = [(0, 0), (1, 1), (3, 4), (0, 2.4)]  # sqrt 2 = 1.41 -> 1, 5 -> 5, 2.4 -> 2
    d = read_tsplib(_coords_file(tmp_path, coords))
    assert d.weights[0, 1] == 1 and d.weights[0, 2] == 5 and d.weights[0, 3] == 2 and d.weights.dtype == np.int64
    assert tsplib_weights(np.array(coords, float), "CEIL_2D")[0, 1] == 2
    assert tsplib_weights(np.array(coords, float), "CEIL_2D")[0, 2] == 5


def test_att_is_the_pseudo_euclidean_distance():
    # r = sqrt((dx² + dy²) / 10); t = nint(r); d = t + 1 if t < r else t
    w = tsplib_weights(np.array([(0, 0), (10, 0), (0, 14)], float), "ATT")
    assert w[0, 1] == 4  # r = 3.162 -> t = 3 < r -> 4
    r = math.sqrt(196 / 10)  # 4.427 -> t = 4 < r -> 5
    assert w[0, 2] == math.floor(r + 0.5) + 1 == 5


def test_geo_uses_degrees_and_minutes_on_the_idealised_sphere():
    # one degree of latitude on the meridian: RRR * pi/180 = 111.3 km -> int(111.3 + 1) = 112
    w = tsplib_weights(np.array([(0.0, 0.0), (1.0, 0.0), (0.30, 0.0)], float), "GEO")
    assert w[0, 1] == int(6378.388 * 3.141592 / 180 + 1.0) == 112
    # 0.30 is 0 degrees 30 minutes = half a degree (not 0.3 degrees)
    assert w[0, 2] == int(6378.388 * 3.141592 * 0.5 / 180 + 1.0)
    assert (w == w.T).all() and (np.diag(w) == 0).all()


FULL = np.array([[0, 1, 2, 3], [1, 0, 4, 5], [2, 4, 0, 6], [3, 5, 6, 0]])


def _stream(fmt):
    n = len(FULL)
    if fmt == "FULL_MATRIX":
        return FULL.ravel().tolist()
    diag = "DIAG" in fmt
    row_upper = fmt.startswith("UPPER") == fmt.endswith("ROW")  # row-wise upper == column-wise lower
    cells = [(i, j) for i in range(n) for j in (range(i if diag else i + 1, n) if row_upper
                                                 else range(i + 1 if diag else i))]
    return [int(FULL[i, j]) for i, j in cells]


@pytest.mark.parametrize("fmt", EXPLICIT_FORMATS)
def test_every_explicit_layout_gives_the_same_matrix(tmp_path, fmt):
    body = HEAD.format(n=4, limit=5, ewt="EXPLICIT") + f"EDGE_WEIGHT_FORMAT: {fmt}\nEDGE_WEIGHT_SECTION\n"
    values = _stream(fmt)
    body += " ".join(map(str, values[:3])) + "\n" + " ".join(map(str, values[3:])) + "\n"  # wrapped anyhow
    body += "NODE_SCORE_SECTION\n1 0\n2 1\n3 1\n4 1\nDEPOT_SECTION\n1\n-1\nEOF\n"
    d = read_tsplib(_write(tmp_path, body))
    assert (d.weights == FULL).all() and d.coords is None and d.depot == 0


def test_depot_scores_and_both_keyword_spellings(tmp_path):
    p = _coords_file(tmp_path, [(0, 0), (3, 4), (6, 8)], scores=[7, 1, 2], depot=2, limit=12)
    text = p.read_text().replace("NAME : t3", "NAME: spelled").replace("COST_LIMIT : 12", "COST_LIMIT:12")
    p.write_text(text)
    d = read_tsplib(p)
    assert d.name == "spelled" and d.cost_limit == 12 and d.depot == 1 and d.scores.tolist() == [7, 1, 2]


@pytest.mark.parametrize(("edit", "match"), [
    (lambda t: t.replace("TYPE : OP", "TYPE : TSP"), r"t.oplib:2: keyword 'TYPE': expected OP"),
    (lambda t: t.replace("COST_LIMIT : 10\n", ""), r"t.oplib: keyword 'COST_LIMIT': missing"),
    (lambda t: t.replace("COST_LIMIT : 10", "COST_LIMIT : ten"), r"t.oplib:4: keyword 'COST_LIMIT': not a number"),
    (lambda t: t.replace("EUC_2D", "MAN_3D"), r"t.oplib:5: keyword 'EDGE_WEIGHT_TYPE': 'MAN_3D' is not one of"),
    (lambda t: t.replace("3 3 4\n", "3 3\n"), r"t.oplib:9: keyword 'NODE_COORD_SECTION': expected a node number"),
    (lambda t: t.replace("3 3 4\n", "9 3 4\n"), r"t.oplib:9: keyword 'NODE_COORD_SECTION': node 9 is not in 1..3"),
    (lambda t: t.replace("NODE_SCORE_SECTION\n1 1\n", "NODE_SCORE_SECTION\n"),
     r"keyword 'NODE_SCORE_SECTION': no entry for node 1"),
    (lambda t: t.replace(" 1\n -1", " 5\n -1"), r"keyword 'DEPOT_SECTION': node 5 is not in 1..3"),
    (lambda t: t.replace("DIMENSION: 3", "DIMENSION: 2.5"), r":3: keyword 'DIMENSION': must be an integer >= 2"),
])
def test_errors_name_file_line_and_keyword(tmp_path, edit, match):
    p = _coords_file(tmp_path, [(0, 0), (1, 1), (3, 4)])
    p.write_text(edit(p.read_text()))
    with pytest.raises(InstanceError, match=match) as info:
        read_tsplib(p)
    assert "\n" not in str(info.value)


def test_files_are_recognised_by_content():
    assert looks_like_tsplib("NAME : x\nTYPE : OP\n") and looks_like_tsplib("\n\nNAME: x\n")
    assert not looks_like_tsplib("15 1\n0 0 0\n") and not looks_like_tsplib("")


def test_every_shared_oplib_file_reads_with_its_published_limit(oplib_data):
    with open(oplib_data / "reference.tsv") as f:
        ref = {r["file"]: r for r in csv.DictReader(f, delimiter="\t")}
    assert len(ref) == 135
    for key, row in ref.items():
        d = read_tsplib(oplib_data / key)
        assert d.cost_limit == float(row["cost_limit"]) and len(d.scores) == int(row["dimension"]), key
        assert d.edge_weight_type == row["edge_weight_type"], key
        assert (d.weights == d.weights.T).all() and (d.weights >= 0).all(), key


# ------------------------------------------------------------------ as OP instances: read_op_file, solvers, CLI


def test_an_oplib_file_is_an_op_instance_judged_with_tsplib_weights(tmp_path):
    from airsurv_opt.evaluation.orienteering import evaluate_op
    from airsurv_opt.instances.readers import read_op_file

    # unrounded 0-1-2-0 is 1.4 + 1.4 + 2.0 = 4.8 <= 5, but with nint weights 1 + 1 + 2 = 4 and with CEIL 2 + 2 + 2 = 6
    coords = [(0, 0), (1, 1.4), (0, 2.0)]
    inst = read_op_file(_coords_file(tmp_path, [(0, 0), (1, 1), (0, 2)], limit=5, scores=[3, 1, 1]))
    assert inst.closed and inst.start == inst.end == 0 and inst.metric == "EUC_2D"
    ev = evaluate_op(inst, [0, 1, 2, 0])
    assert ev.feasible and ev.length == 4.0 and ev.objective == 5.0  # the depot's score counts
    ceil = read_op_file(_coords_file(tmp_path, coords, ewt="CEIL_2D", limit=5))
    assert not evaluate_op(ceil, [0, 1, 2, 0]).feasible and evaluate_op(ceil, [0, 1, 0]).feasible


def _explicit_file(tmp_path):
    rng = np.random.default_rng(5)
    n = 8
    w = rng.integers(1, 30, size=(n, n))
    w = np.triu(w, 1) + np.triu(w, 1).T
    rows = "\n".join(" ".join(str(w[i, j]) for j in range(i + 1)) for i in range(n))  # LOWER_DIAG_ROW
    body = HEAD.format(n=n, limit=45, ewt="EXPLICIT") + "EDGE_WEIGHT_FORMAT : LOWER_DIAG_ROW\n"
    body += "EDGE_WEIGHT_SECTION\n" + rows + "\nNODE_SCORE_SECTION\n"
    body += "".join(f"{i + 1} {1 + (7 * i) % 5}\n" for i in range(n)) + "DEPOT_SECTION\n3\n-1\nEOF\n"
    return _write(tmp_path, body, "x.oplib"), w


@pytest.mark.parametrize("method", ["bc", "highs", "mtz", "scip", "heuristic"])
def test_solvers_reach_the_brute_force_optimum_on_an_explicit_file(tmp_path, method):
    """Random integer weights break the triangle inequality: preprocessing that assumed it (a point is
    reachable iff d(start,i) + d(i,end) fits) cut off the optimum (23) and 'proved' 19."""
    from airsurv_opt.instances.readers import read_op_file
    from airsurv_opt.orienteering import solve_op
    from op_brute import brute_force_optimum

    path, w = _explicit_file(tmp_path)
    inst = read_op_file(path)
    assert (inst.dist == w).all() and inst.start == 2 and inst.metric == "EXPLICIT"
    assert (inst.shortest < inst.dist).any()  # the triangle inequality does not hold here
    res = solve_op(inst, method, time_limit=30)
    assert res.evaluation["feasible"] and res.solution["route"][0] == res.solution["route"][-1] == 2
    best = brute_force_optimum(inst)
    if method == "heuristic":
        assert res.objective <= best
    else:
        assert res.status.value == "optimal" and res.objective == best


def test_op_solve_prints_the_route_from_the_depot_back_to_it(tmp_path):
    import json

    from cli_run import run_cli

    path, _ = _explicit_file(tmp_path)
    proc = run_cli("op", "solve", str(path), "--method", "bc", "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    route = res["solution"]["route"]
    assert route[0] == route[-1] == 2 and res["status"] == "optimal"
    text = run_cli("op", "solve", str(path), "--method", "bc").stdout
    assert "route: " + " ".join(map(str, route)) in text


def test_an_invalid_oplib_file_is_refused_in_one_line(tmp_path):
    from cli_run import assert_refused

    p = _coords_file(tmp_path, [(0, 0), (1, 1), (3, 4)])
    p.write_text(p.read_text().replace("COST_LIMIT : 10", "COST_LIMIT : -3"))
    assert_refused("op", "solve", str(p), match=r"t.oplib:4: keyword 'COST_LIMIT': must be >= 0")


@pytest.mark.slow  # ~6 s
def test_bench_op_runs_the_oplib_set_next_to_the_reference(tmp_path, oplib_data):
    import json

    from cli_run import run_cli

    args = ("bench", "op", "--set", "oplib", "--only", "eil51-gen1", "--method", "highs", "--time-limit", "30",
            "--data", str(oplib_data.parent), "--out", str(tmp_path), "--json")
    proc = run_cli(*args)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["computed"] == 1 and res["summary"]["gen1"]["instances"] == 1
    doc = json.loads((tmp_path / "oplib.json").read_text())
    (row,) = doc["rows"]
    assert row["instance"] == "gen1/eil51-gen1-50.oplib" and row["optimum"] == 29.0  # EA4OP's published score
    assert row["exact_status"] == "optimal" and row["exact_objective"] >= 29  # a reference, not an optimum
    assert "--set oplib" in doc["command"] and (tmp_path / "oplib.md").is_file() and not (tmp_path / "op.md").exists()
    again = json.loads(run_cli(*args).stdout)
    assert (again["computed"], again["reused"]) == (0, 1)
