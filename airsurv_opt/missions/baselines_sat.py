"""Independent path planning and scanning (§3.7, Fig. 3.24): 3D lawnmower and 3D spiral.

**Scanning** follows a pre-defined cube order, repeated N_end times; each step a group takes
the next M cubes of the sequence (groups in turn), so every cube is scanned once per pass
and (3.30)–(3.31) hold by construction.  A detected target is measured only when the
pattern scans the cube it is in (the scan never goes to a target: β = 0).  After the
sequence is exhausted (the mission's end rule has then fired, or a random-target run is
still tracking) the pattern starts again.

* **3D lawnmower** (Fig. 3.24a): "from one side to the other": x-slabs from west (−x, the side
  the UAVs come from; chosen) to east; inside a slab a boustrophedon over (y, z): y rows
  alternate direction, z layers alternate so consecutive cubes are neighbours.
* **3D spiral** (Fig. 3.24b): "from the centroid to the sides": cubes by increasing distance of
  their centre from the space centre (in cube units), ties by the angle about the x axis and
  then by x, so each ring is walked around.

**Path planning** is independent of the scan decision: the controls maximize the centroid
term w_o G_o (3.34), the detected-target information Σ_t w_d ρ_t Σ_i tr Φ_{i,t} (3.36 with
β = 1 for every detected target, i.e. as if they were observed) and the penalties
bᵀP (3.39)–(3.43) — no cube term — over a grid of n_bank × n_fpa evenly spaced angles per UAV
(all combinations over the UAVs, 7 × 5 by default; chosen), with the decision helper's
``evaluation.sat`` functions.  The decision (pattern scans + these controls) is returned as a
``StepResult`` (status ``FEASIBLE``, objective = ``evaluation.sat.evaluate``) like every other method.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.result import Status, StepResult

PATTERNS = ("lawnmower", "spiral")


def lawnmower_order(grid: tuple[int, int, int]) -> list[int]:
    """Cube indices ((ix·ny + iy)·nz + iz) in 3D lawnmower order (Fig. 3.24a)."""
    nx, ny, nz = grid
    order = []
    flip_y = flip_z = False
    for ix in range(nx):
        ys = list(range(ny))[::-1] if flip_y else list(range(ny))
        for iy in ys:
            zs = list(range(nz))[::-1] if flip_z else list(range(nz))
            order += [(ix * ny + iy) * nz + iz for iz in zs]
            flip_z = not flip_z
        flip_y = not flip_y
    return order


def spiral_order(grid: tuple[int, int, int]) -> list[int]:
    """Cube indices in 3D spiral order (Fig. 3.24b): centre outwards."""
    nx, ny, nz = grid
    cells = []
    for ix, iy, iz in itertools.product(range(nx), range(ny), range(nz)):
        d = np.array([ix - (nx - 1) / 2, iy - (ny - 1) / 2, iz - (nz - 1) / 2])
        r = float(np.linalg.norm(d))
        ang = float(np.arctan2(d[2], d[1])) % (2 * np.pi)
        cells.append((round(r, 9), round(ang, 9), ix, (ix * ny + iy) * nz + iz))
    return [c[-1] for c in sorted(cells)]


def pattern_order(name: str, grid: tuple[int, int, int]) -> list[int]:
    """Cube indices in the order of pattern ``name`` (one of :data:`PATTERNS`)."""
    if name == "lawnmower":
        return lawnmower_order(grid)
    if name == "spiral":
        return spiral_order(grid)
    raise ParameterError(f"pattern must be one of {', '.join(PATTERNS)}, got {name!r}")


def control_grid(problem: SatStepProblem, n_bank: int = 7, n_fpa: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """(B, Ns) bank and fpa arrays of every combination of the evenly spaced levels (3.49)–(3.50)."""
    th, ps = so.max_angles(problem.params)
    ns = so.n_uavs(problem)
    levels = [(b, f) for b in np.linspace(-th, th, n_bank) for f in np.linspace(-ps, ps, n_fpa)]
    combos = np.array(list(itertools.product(range(len(levels)), repeat=ns)))
    lv = np.array(levels)
    return lv[combos, 0], lv[combos, 1]


def path_objective(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray) -> np.ndarray:
    """Independent path planning objective: w_o G_o + Σ_t w_d ρ_t Σ_i tr Φ_it + bᵀP (no cube term)."""
    s = so.next_positions(problem, bank, fpa)
    f = so.centroid_term(problem, s) + so.penalties(problem, s)
    if problem.scanning and so.n_targets(problem):
        v = so.scan_value(problem, s)[..., so.n_cubes(problem):]  # (B, n_groups, Nd)
        f = f + v.sum((-1, -2))
    return f


class PatternDecisionMaker:
    """Pre-defined scan order + independent grid path planning; one instance per mission.

    A decision maker of the protocol ``decide(problem, rng) -> StepResult`` (``rng`` unused).
    """

    def __init__(self, pattern: str, grid: tuple[int, int, int], n_end: int, n_bank: int = 7, n_fpa: int = 5):
        self.pattern = pattern
        self.order = pattern_order(pattern, grid)
        self.n_end = n_end
        self.n_bank, self.n_fpa = n_bank, n_fpa
        self.cursor = 0
        self._grid = None

    def next_cubes(self, m: int) -> tuple[int, ...]:
        """The next m cubes of the pattern sequence (cyclic, so always m distinct cubes when m ≤ Nc)."""
        n = len(self.order)
        out = tuple(self.order[(self.cursor + j) % n] for j in range(m))
        self.cursor += m
        return out

    def __call__(self, problem: SatStepProblem, rng: np.random.Generator | None = None) -> StepResult:
        t0 = time.perf_counter()
        if self._grid is None:
            self._grid = control_grid(problem, self.n_bank, self.n_fpa)
        bank, fpa = self._grid
        f = path_objective(problem, bank, fpa)
        j = int(np.argmax(f))
        m = so.scan_count(problem)
        if problem.scanning:
            if so.n_cubes(problem) != len(self.order):
                raise ParameterError(f"{self.pattern}: problem has {so.n_cubes(problem)} cubes, pattern "
                                     f"{len(self.order)}")
            cubes = tuple(tuple(sorted(self.next_cubes(m))) for _ in problem.groups)
        else:
            cubes = tuple(() for _ in problem.groups)
        dec = SatDecision(bank=bank[j].copy(), fpa=fpa[j].copy(), scan_cubes=cubes,
                          scan_targets=tuple(() for _ in problem.groups))
        return StepResult(status=Status.FEASIBLE, decision=dec, objective=so.evaluate(problem, dec),
                          time_s=time.perf_counter() - t0, nodes=int(bank.shape[0]))
