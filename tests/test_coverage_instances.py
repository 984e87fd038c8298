"""Coverage instances: embedded scenarios, segmentation, validation (thesis §2.6.1, §2.6.7)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances import available, load
from airsurv_opt.instances.coverage import make_coverage_instance, read_coverage_file


def test_scenario_1_matches_thesis():
    inst = load("coverage/scenario-1")
    assert inst.n_pois == 48  # 20 + 4 + 24 cells of 40 x 40 km
    assert [len(s) for s in inst.aoi_sets] == [20, 4, 24]
    assert [(b.x_km, b.y_km) for b in inst.bases] == [(0, 80), (600, 0)]
    assert list(inst.ac_speed) == [612, 612] and list(inst.ac_max_flight) == [4, 4]
    assert list(inst.ac_dmin) == [1, 1] and list(inst.ac_dmax) == [1.5, 1.5]
    assert inst.horizon_h == 24 and inst.revisit_h == 8
    assert inst.n_windows == 21  # (24 - 4) / 1 + 1 (§2.6.2)
    assert list(inst.ac_max_slots) == [3, 3]  # 0.5 h / (1/6 h)
    assert "chosen here" in inst.description
    assert load("coverage/scenario-1-tr4").revisit_h == 4


def test_realworld_matches_thesis():
    inst = load("coverage/realworld")
    assert inst.n_pois == 47
    assert [a.radius_km for a in inst.aois] == [55, 80, 110, 55]
    assert inst.n_aircraft == 3 and len(inst.bases) == 3
    assert sorted(inst.ac_speed) == [666, 666, 749]
    assert inst.horizon_h == 48 and inst.n_windows == 45
    assert "chosen here" in inst.description


def test_every_poi_inside_its_aoi_and_distances_symmetric():
    for name in [n for n in available() if n.startswith("coverage/")]:
        inst = load(name)
        for i, e in enumerate(inst.poi_aoi):
            poly = inst.aois[e].polygon()
            assert poly.buffer(inst.cell_size_km / 2).contains(__import__("shapely.geometry").geometry.Point(inst.poi_xy[i]))
        assert np.allclose(inst.dist, inst.dist.T)
        assert np.all(np.diag(inst.dist) == 0)


def _data():
    return json.loads(load("coverage/scenario-1").model_dump_json())


@pytest.mark.parametrize("patch, field", [
    (lambda d: d["aircraft"][0].update(type="nope"), "aircraft"),
    (lambda d: d["aircraft"][0].update(base="nope"), "aircraft"),
    (lambda d: d.update(window_step_h=0.7), "window_step_h"),
    (lambda d: d["aircraft_types"][0].update(max_downtime_h=0.5), "aircraft_types.0"),
    (lambda d: d["aircraft_types"][0].update(max_flight_time_h=0.1), "aircraft"),
    (lambda d: d.update(weights=[0.5, 0.5, 0.5]), "weights"),
    (lambda d: d["aois"][0].update(width_km=-1), "aois.0"),
    (lambda d: d.update(no_fly_zones=[{"name": "z", "vertices_km": [[-10, 70], [10, 70], [10, 90], [-10, 90]]}]),
     "no_fly_zones"),
])
def test_bad_fields_name_the_field(patch, field):
    d = _data()
    patch(d)
    with pytest.raises(InstanceError, match=f"field '{field}"):
        make_coverage_instance(source="x.json", **d)


def test_read_file_roundtrip_and_errors(tmp_path):
    d = _data()
    p = tmp_path / "s.json"
    p.write_text(json.dumps(d))
    inst = read_coverage_file(p)
    assert inst.n_pois == 48
    p.write_text("{\n  bad")
    with pytest.raises(InstanceError, match="line 2"):
        read_coverage_file(p)


def test_twin_instance_is_twenty_cells_two_aircraft_with_few_routes():
    """small/twin-20: two 2 x 5 AOIs, each reached only from its own base, 197 routes per aircraft."""
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.solve.coverage_timeindexed import flight_routes

    inst = open_instance("coverage", "small/twin-20")
    assert inst.n_pois == 20 and inst.n_aircraft == 2 and [len(s) for s in inst.aoi_sets] == [10, 10]
    assert [b.name for b in inst.bases] == ["B1", "B2"] and inst.revisit_h == 4.0 and inst.horizon_h == 8.0
    routes = [flight_routes(inst, a) for a in range(2)]
    assert [r.cells.shape[0] for r in routes] == [197, 197]
    for a, r in enumerate(routes):  # every route of an aircraft stays in its own AOI
        visited = set(r.cells[r.cells >= 0].ravel().tolist())
        assert visited == set(inst.aoi_sets[a])
    with pytest.raises(InstanceError, match="multiple of 4"):
        open_instance("coverage", "small/twin-6")


def test_twin_instance_takes_its_revisit_interval_from_the_name():
    """small/twin-N-trR: Tr = R h, all else as small/twin-N; at Tr = Tm the revisit term (2.34) is 0 for
    every plan (an unvisited POI costs Tm - Tr = 0, no gap passes Tm); R outside (0, Tm] is a one-line error."""
    from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
    from airsurv_opt.instances.library import open_instance

    base = open_instance("coverage", "small/twin-20")
    for spec, tr in (("small/twin-20-tr6", 6.0), ("small/twin-20-tr8", 8.0), ("small/twin-8-tr2.5", 2.5)):
        inst = open_instance("coverage", spec)
        assert inst.name == spec and inst.revisit_h == tr and inst.horizon_h == 8.0
    inst = open_instance("coverage", "small/twin-20-tr6")
    assert inst.n_pois == base.n_pois and inst.f2_norm == base.f2_norm and inst.weights == base.weights
    plan = MissionPlan([[0.0], [0.0]], [[[2]], [[12]]])  # one visit per aircraft, at 0.25 h
    assert evaluate_plan(base, plan)["f3"] == -18 * 4.0  # 18 POIs unvisited: Tm - Tr = 4 h each
    assert evaluate_plan(inst, plan)["f3"] == -18 * 2.0
    assert evaluate_plan(open_instance("coverage", "small/twin-20-tr8"), plan)["f3"] == 0.0
    for bad in ("small/twin-20-tr9", "small/twin-20-tr0"):
        with pytest.raises(InstanceError, match=r"twin-20-tr.*\(0, 8\] h"):
            open_instance("coverage", bad)
