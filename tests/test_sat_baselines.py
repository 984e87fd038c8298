"""3D lawnmower / 3D spiral scan orders (Fig. 3.24) and the independent path planning."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.evaluation import sat as so
from airsurv_opt.instances.library import open_instance
from airsurv_opt.missions import baselines_sat as bl
from airsurv_opt.result import Status

GRID = (7, 3, 2)


def _ijk(c, grid=GRID):
    nx, ny, nz = grid
    return np.array([c // (ny * nz), (c // nz) % ny, c % nz])


@pytest.mark.parametrize("name", bl.PATTERNS)
def test_orders_are_permutations_of_all_cubes(name):
    for grid in (GRID, (3, 2, 2), (4, 1, 3)):
        o = bl.pattern_order(name, grid)
        assert sorted(o) == list(range(int(np.prod(grid))))


def test_lawnmower_goes_side_to_side_through_neighbours():
    o = bl.lawnmower_order(GRID)
    ijk = np.array([_ijk(c) for c in o])
    assert (np.diff(ijk[:, 0]) >= 0).all()  # x slabs from one side to the other
    assert ijk[0, 0] == 0 and ijk[-1, 0] == GRID[0] - 1
    steps = np.abs(np.diff(ijk, axis=0)).sum(1)
    assert (steps == 1).all()  # consecutive cubes are face neighbours (boustrophedon)


def test_spiral_goes_from_the_centroid_outwards():
    o = bl.spiral_order(GRID)
    c = (np.array(GRID) - 1) / 2
    r = np.array([np.linalg.norm(_ijk(k) - c) for k in o])
    assert (np.diff(r) >= -1e-12).all()
    assert _ijk(o[0])[0] == 3 and _ijk(o[-1])[0] in (0, 6)


@pytest.mark.parametrize("name", bl.PATTERNS)
def test_pattern_scans_cover_every_cube_n_end_times_and_are_feasible(name):
    rng = np.random.default_rng(4)
    inst = open_instance("sat", "sat/fixed-target")
    params = inst.sat_params()
    dm = bl.PatternDecisionMaker(name, GRID, n_end=4, n_bank=3, n_fpa=3)
    counts = np.zeros(42, int)
    for j in range(28):  # 42 cubes x 4 scans / M = 6
        pb = so.sample_problem(rng, n_cubes=42, n_targets=int(j % 3 == 0), params=params)
        r = dm(pb, rng)
        d = r.decision
        so.check_decision(pb, d)  # (3.23), (3.24), (3.30), (3.31)
        assert d.scan_targets == ((),) and len(d.scan_cubes[0]) == 6
        assert r.status is Status.FEASIBLE and r.bound is None and r.objective == so.evaluate(pb, d)
        counts[list(d.scan_cubes[0])] += 1
    assert (counts == 4).all()
    pb = so.sample_problem(rng, n_cubes=42, scanning=False, params=params)
    d = dm(pb).decision
    so.check_decision(pb, d)
    assert d.scan_cubes == ((),)


def test_two_groups_scan_disjoint_consecutive_pattern_slices():
    rng = np.random.default_rng(0)
    pb = so.sample_problem(rng, n_cubes=42, n_uavs=3, groups=((0, 1), (2,)))
    dm = bl.PatternDecisionMaker("lawnmower", GRID, n_end=1, n_bank=3, n_fpa=3)
    d = dm(pb).decision
    so.check_decision(pb, d)
    o = bl.lawnmower_order(GRID)
    assert set(d.scan_cubes[0]) == set(o[:6]) and set(d.scan_cubes[1]) == set(o[6:12])


def test_path_planning_is_the_grid_argmax_and_ignores_the_scans():
    rng = np.random.default_rng(7)
    pb = so.sample_problem(rng, n_cubes=42, n_targets=1)
    dm = bl.PatternDecisionMaker("spiral", GRID, n_end=4, n_bank=5, n_fpa=3)
    d = dm(pb).decision
    bank, fpa = bl.control_grid(pb, 5, 3)
    f = bl.path_objective(pb, bank, fpa)
    assert bl.path_objective(pb, d.bank[None], d.fpa[None])[0] == pytest.approx(f.max())
    # the path objective has no cube term: changing the cube importance does not change it
    import dataclasses

    pb2 = dataclasses.replace(pb, cube_importance=np.zeros(42))
    np.testing.assert_allclose(bl.path_objective(pb2, bank, fpa), f)
    # ... but the detected target's information counts
    pb3 = dataclasses.replace(pb, target_importance=np.zeros(1))
    assert not np.allclose(bl.path_objective(pb3, bank, fpa), f)
