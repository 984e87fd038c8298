"""Small coverage instances for the exact MILP: a seeded generator and hand-made fixtures.

:func:`small_instance` (seed) draws 1-3 rectangular AOIs of 1 km cells (4-12 cells in
all), 1-2 aircraft of one type at one base, a horizon of 6-12 h and a flight time /
downtime such that an aircraft flies 2-4 flights (chosen here: speed 4 km/h, flight
time 1.5-2 h, downtime 1-2.5 h, window Tc = 3 h, step 1 h, Tr = 4 h, f2 normaliser: the
derived bound of the instance).

Hand-made fixtures (:data:`FIXTURES`) with optima derivable by hand (see
:func:`fixture_optima`):

* ``one-cell``: one cell 1 km from the base, speed 1 km/h, T^f = 2 h, T^dmin = 1 h,
  Tm = 6 h: every flight is b -> 0 -> b (2 h), at most 2 flights (2 + 1 + 2 <= 6 < 8).
  Max f2 = 2. Windows [tau, tau + 2], tau = 0..4: visits at 2 and 5 (take-off 1 and 4)
  cover every window, so max f1 = 1; Tr = 4 is met (f3 = 0). With f2_ref = 2 the
  weighted sum (2.36) is 0.25 + 0.15 + 0 = 0.4, the maximum of each term.
* ``one-cell-tight``: same with Tr = 0.5 h: the first visit is at >= 1 h (violation
  >= 0.5), a second one is >= 3 h after the first (a further 2.5): max f3 = -0.5
  (a single flight, visit at 1 h); the hard revisit constraint (2.20) is infeasible.
* ``two-cell``: two cells 1 km apart, base 1.3 km from both, speed 1 km/h,
  T^f = 4.6 h, T^dmin = 1 h, Tm = 11 h: a flight with n visits lasts >= 1.6 + n h;
  n <= 3 per flight, two flights of 3 visits fit (10.2 h), three flights give
  <= 4 visits: max f2 = 6.
* ``two-aircraft``: ``one-cell`` with two identical aircraft at the base: max f2 = 4,
  max f1 = 1 (the symmetry-breaking test instance).

Benchmark instances: :func:`ladder_instance` (``small/ladder-N[xA]``, one AOI, identical aircraft)
and :func:`twin_instance` (``small/twin-N[-trR]``, two AOIs, one base and aircraft each; ``-trR``: the
revisit interval Tr = R h instead of 4 h).
"""

from __future__ import annotations

import re

import numpy as np

from airsurv_opt.instances.coverage import CoverageInstance, make_coverage_instance


def _ac(n: int, speed: float, tf: float, dmin: float, dmax: float, base: str = "B"):
    return {"aircraft_types": [{"name": "T", "speed_kmh": speed, "max_flight_time_h": tf,
                                "min_downtime_h": dmin, "max_downtime_h": dmax}],
            "aircraft": [{"name": f"A{k + 1}", "type": "T", "base": base} for k in range(n)]}


def _one_cell(name: str, revisit: float, n_ac: int = 1) -> CoverageInstance:
    return make_coverage_instance(
        name=f"small/{name}", description="hand-made fixture (airsurv_opt.instances.coverage_small)",
        aois=[{"name": "E", "shape": "rectangle", "x_km": 0, "y_km": 0, "width_km": 1, "height_km": 1}],
        cell_size_km=1.0, bases=[{"name": "B", "x_km": 0.5, "y_km": -0.5}], **_ac(n_ac, 1.0, 2.0, 1.0, 2.0),
        horizon_h=6.0, revisit_h=revisit, window_h=2.0, window_step_h=1.0, f2_ref=2.0 * n_ac)


def _two_cell() -> CoverageInstance:
    return make_coverage_instance(
        name="small/two-cell", description="hand-made fixture (airsurv_opt.instances.coverage_small)",
        aois=[{"name": "E", "shape": "rectangle", "x_km": 0, "y_km": 0, "width_km": 2, "height_km": 1}],
        cell_size_km=1.0, bases=[{"name": "B", "x_km": 1.0, "y_km": 0.5 - 1.2}], **_ac(1, 1.0, 4.6, 1.0, 3.0),
        horizon_h=11.0, revisit_h=4.0, window_h=3.0, window_step_h=1.0, f2_ref=6.0)


FIXTURES = {
    "one-cell": lambda: _one_cell("one-cell", 4.0),
    "one-cell-tight": lambda: _one_cell("one-cell-tight", 0.5),
    "two-cell": _two_cell,
    "two-aircraft": lambda: _one_cell("two-aircraft", 4.0, n_ac=2),
}


def fixture_optima() -> dict[str, dict[str, float]]:
    """Hand-derived optima (see the module docstring); ``None``: infeasible."""
    return {
        "one-cell": {"f1": 1.0, "f2": 2.0, "f3": 0.0, "ws": 0.4},
        "one-cell-tight": {"f2": 2.0, "f3": -0.5, "f3_hard": None},
        "two-cell": {"f2": 6.0},
        "two-aircraft": {"f1": 1.0, "f2": 4.0},
    }


def fixture(name: str) -> CoverageInstance:
    from airsurv_opt.errors import InstanceError

    if name not in FIXTURES:
        raise InstanceError(f"unknown small fixture '{name}' (one of {', '.join(FIXTURES)})")
    return FIXTURES[name]()


def small_instance(seed: int, *, max_cells: int = 12, max_aircraft: int = 2) -> CoverageInstance:
    """A seeded small coverage instance (see the module docstring)."""
    from airsurv_opt.errors import InstanceError

    rng = np.random.default_rng(seed)
    for _ in range(100):
        try:
            return _draw(rng, seed, max_cells, max_aircraft)
        except InstanceError:  # a POI out of reach: draw again (same seed stream)
            continue
    raise InstanceError(f"small_instance({seed}): no valid draw")


def _draw(rng, seed, max_cells, max_aircraft) -> CoverageInstance:
    target = int(rng.integers(4, max_cells + 1))
    n_aoi = int(rng.integers(1, 4))
    while True:
        sizes = []
        left = target
        for e in range(n_aoi):
            rest = n_aoi - e - 1
            k = left if rest == 0 else int(rng.integers(1, max(2, left - rest) + 1))
            k = max(1, min(k, left - rest))
            sizes.append(k)
            left -= k
        if left == 0 and all(s >= 1 for s in sizes):
            break
    aois, x0 = [], 0.0
    for e, k in enumerate(sizes):
        wdt = 1 if k == 1 else int(rng.choice([c for c in (1, 2, 3) if k % c == 0 or c == 1]))
        if k % wdt:
            wdt = 1
        hgt = k // wdt
        y0 = float(rng.integers(0, 3))
        aois.append({"name": f"E{e + 1}", "shape": "rectangle", "x_km": x0, "y_km": y0,
                     "width_km": float(wdt), "height_km": float(hgt)})
        x0 += wdt + float(rng.integers(1, 3))
    n_ac = int(rng.integers(1, max_aircraft + 1))
    horizon = float(rng.integers(6, 13))
    tf = float(rng.choice([1.5, 2.0]))
    dmin = float(rng.choice([1.0, 1.5]))
    base = {"name": "B", "x_km": float(round(rng.uniform(0, max(x0 - 1, 1)), 1)), "y_km": -1.0}
    return make_coverage_instance(
        name=f"small/seed-{seed}", description=f"seeded small instance (coverage_small.small_instance({seed}))",
        aois=aois, cell_size_km=1.0, bases=[base], **_ac(n_ac, 4.0, tf, dmin, dmin + 1.0),
        horizon_h=horizon, revisit_h=4.0, window_h=3.0, window_step_h=1.0)


def small_suite(n: int, start: int = 0) -> list[CoverageInstance]:
    """Seeds ``start .. start + n - 1`` of :func:`small_instance`."""
    return [small_instance(s) for s in range(start, start + n)]


def generated(spec: str) -> CoverageInstance | None:
    """The instance ``small/seed-N``, ``small/<fixture>``, ``small/ladder-N[xA]`` or ``small/twin-N[-trR]`` names,
    else None."""
    key = spec.removeprefix("coverage/").removeprefix("small/")
    if key.startswith("seed-") and key[5:].isdigit():
        return small_instance(int(key[5:]))
    if key in FIXTURES:
        return fixture(key)
    if key.startswith("ladder-"):
        n, _, a = key[7:].partition("x")
        if n.isdigit() and (a == "" or a.isdigit()):
            return ladder_instance(int(n), int(a or 2))
    twin = re.fullmatch(r"twin-(\d+)(?:-tr(\d+(?:\.\d+)?))?", key)
    if twin:
        return twin_instance(int(twin[1]), float(twin[2]) if twin[2] else 4.0)
    return None


def ladder_instance(n_cells: int, n_aircraft: int = 2) -> CoverageInstance:
    """Size-ladder instance for the benchmark: one 2 x (n/2) AOI of 1 km cells (n even; a
    1 x n strip when odd), base 0.5 km below its lower edge, identical aircraft at 5 km/h,
    T^f = 1.5 h, T^dmin = 1 h, T^dmax = 2 h, Tm = 7 h (room for 3 flights each:
    3 x 1.5 + 2 x 1 = 6.5 h), Tc = 3 h, delta = 1 h, Tr = 4 h."""
    wdt, hgt = (2, n_cells // 2) if n_cells % 2 == 0 else (1, n_cells)
    return make_coverage_instance(
        name=f"small/ladder-{n_cells}x{n_aircraft}", description="benchmark size ladder (coverage_small)",
        aois=[{"name": "E", "shape": "rectangle", "x_km": 0, "y_km": 0, "width_km": float(hgt),
               "height_km": float(wdt)}],
        cell_size_km=1.0, bases=[{"name": "B", "x_km": hgt / 2, "y_km": -0.5}], **_ac(n_aircraft, 5.0, 1.5, 1.0, 2.0),
        horizon_h=7.0, revisit_h=4.0, window_h=3.0, window_step_h=1.0)


def twin_instance(n_cells: int, revisit_h: float = 4.0) -> CoverageInstance:
    """Two 2 x (n/4) AOIs of 1 km cells 25 km apart (n a multiple of 4, >= 4), each with its base
    0.5 km below its middle and one aircraft (4 km/h, T^f = 1.5 h, T^dmin = 1 h, T^dmax = 2 h),
    Tm = 8 h, Tc = 3 h, delta = 1 h, Tr = ``revisit_h`` (4 h): the benchmark's instance of >= 20 cells
    x 2 aircraft whose flight routes stay few (197 per aircraft at n = 20) while revisits cannot all be
    met. Other Tr (``small/twin-N-trR``, 0 < R <= Tm) show how the revisit term (2.34) decides the gap:
    at Tr = Tm it vanishes (no gap can pass Tm, an unvisited POI costs Tm - Tr = 0)."""
    from airsurv_opt.errors import InstanceError

    if n_cells < 4 or n_cells % 4:
        raise InstanceError(f"small/twin-{n_cells}: the number of cells must be a multiple of 4, >= 4")
    if not 0.0 < revisit_h <= 8.0:
        raise InstanceError(f"small/twin-{n_cells}-tr{revisit_h:g}: the revisit interval Tr (-tr) must lie in "
                            "(0, 8] h (Tm = 8 h)")
    name = f"small/twin-{n_cells}" + (f"-tr{revisit_h:g}" if revisit_h != 4.0 else "")
    length = n_cells // 4
    aois = [{"name": f"E{k + 1}", "shape": "rectangle", "x_km": 25.0 * k, "y_km": 0, "width_km": float(length),
             "height_km": 2.0} for k in range(2)]
    bases = [{"name": f"B{k + 1}", "x_km": 25.0 * k + length / 2, "y_km": -0.5} for k in range(2)]
    fleet = _ac(2, 4.0, 1.5, 1.0, 2.0)
    fleet["aircraft"] = [{**a, "base": f"B{k + 1}"} for k, a in enumerate(fleet["aircraft"])]
    return make_coverage_instance(
        name=name, description="benchmark instance of >= 20 cells x 2 aircraft (coverage_small)",
        aois=aois, cell_size_km=1.0, bases=bases, **fleet, horizon_h=8.0, revisit_h=revisit_h, window_h=3.0,
        window_step_h=1.0)
