"""The interval branch-and-bound driver on small functions with hand-written bounds:
certificate, limits, discarded and unsplittable boxes, inherited tags."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from airsurv_opt.solve.interval_bnb import Boxes, branch_and_bound
from airsurv_opt.solve.placement_interval import I

A, B = 0.3, -0.55  # minimiser of f(x, y) = 1 + (x - A)^2 + (y - B)^2, f* = 1


def _f(x, y):
    return 1.0 + (x - A) ** 2 + (y - B) ** 2


def _bound(lo, hi, tag=None):
    lb = ((I(lo[:, 0], hi[:, 0]) - A).sqr() + (I(lo[:, 1], hi[:, 1]) - B).sqr() + 1.0).lo
    return Boxes(lo, hi, lb, np.argmax(hi - lo, axis=1), 0.5 * (lo + hi), tag)


def _centre(boxes):
    v = _f(boxes.centre[:, 0], boxes.centre[:, 1])
    j = int(np.argmin(v))
    return boxes.centre[j].copy(), float(v[j])


def _run(bound=_bound, candidate=_centre, **kw):
    opts = dict(gap=1e-6, time_limit=60.0, batch=16, max_boxes=10**6, t0=time.perf_counter())
    return branch_and_bound(np.array([-1.0, -1.0]), np.array([1.0, 1.0]), bound, candidate, **{**opts, **kw})


def test_certifies_the_minimum():
    s = _run()
    assert s.status == "optimal" and s.open_boxes == 0 and not s.unresolved
    assert s.bound <= 1.0 <= s.value <= s.bound * (1 + 1e-6)
    assert s.value == pytest.approx(_f(*s.x), rel=0, abs=0)
    assert s.x == pytest.approx([A, B], abs=2e-3)


def test_a_good_start_closes_the_root():
    s = _run(incumbent=(np.array([A, B]), 1.0))
    assert s.status == "optimal" and s.boxes == 0 and s.value == 1.0 and s.bound == pytest.approx(1.0, abs=1e-15)


def test_box_limit_stops_with_a_valid_bound():
    s = _run(gap=1e-14, max_boxes=20)
    assert s.status == "time_limit" and "box limit" in s.stop_reason
    assert s.boxes > 20 and s.open_boxes > 0
    assert s.bound <= 1.0 <= s.value


def test_all_boxes_discarded_is_optimal_without_incumbent():
    calls = []

    def bound(lo, hi, tag):
        calls.append(lo.shape[0])
        return _bound(lo, hi) if len(calls) == 1 else None  # keep the root only

    s = _run(bound=bound, candidate=lambda boxes: None)
    assert calls == [1, 2] and s.status == "optimal" and s.x is None and s.value == math.inf
    assert s.bound == math.inf and not s.unresolved


def test_an_unsplittable_box_is_closed_at_its_bound_and_flagged():
    def bound(lo, hi, tag):
        b = _bound(lo, hi)
        b.dim[:] = -1
        return b

    s = _run(bound=bound, candidate=lambda boxes: None)
    assert s.status == "optimal" and s.boxes == 0 and s.unresolved and s.x is None
    assert s.bound == pytest.approx(1.0)


def test_halves_inherit_their_parent_tag():
    seen = []

    def bound(lo, hi, tag):
        seen.append(tag.copy())
        b = _bound(lo, hi, tag)
        b.tag = tag & (lo[:, 0] < 0)  # the tag survives on the left half only
        return b

    _run(bound=bound, tag=True, max_boxes=50)
    assert seen[0].tolist() == [True] and seen[1].tolist() == [True, True]
    # second round: the halves of one tagged and one untagged box (lower halves, then upper)
    assert seen[2].sum() == 2 and seen[2][:2].tolist() == seen[2][2:].tolist()
