"""Orienteering problem (OP) instances, thesis §2.3.2 (2.27)–(2.33).

A path starts at ``start``, ends at ``end`` (the same point for the thesis's closed
flights from a base), visits each other point at most once, has length at most
``budget`` and collects the scores of the points it visits.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from airsurv_opt.instances.validation import build_validated

#: Length tolerance (absolute, in distance units) used by the evaluator and the solvers.
LENGTH_TOLERANCE = 1e-6


class OPInstance(BaseModel):
    """Immutable, validated OP instance."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1)
    points: tuple[tuple[float, float], ...] = Field(description="(x, y) coordinates")
    scores: tuple[float, ...]
    start: int = 0
    end: int = 1
    budget: float = Field(description="maximum path length Tmax (same unit as coordinates)")
    metric: Literal["euclidean"] = "euclidean"
    description: str = ""

    @field_validator("points")
    @classmethod
    def _points_ok(cls, pts):
        if len(pts) < 2:
            raise ValueError("needs at least two points")
        for i, p in enumerate(pts):
            if not all(math.isfinite(c) for c in p):
                raise ValueError(f"point {i} has a non-finite coordinate")
        return pts

    @field_validator("scores")
    @classmethod
    def _scores_ok(cls, scores):
        for i, s in enumerate(scores):
            if not math.isfinite(s) or s < 0:
                raise ValueError(f"score of point {i} must be finite and >= 0, got {s}")
        return scores

    @field_validator("budget")
    @classmethod
    def _budget_ok(cls, b):
        if not math.isfinite(b) or b < 0:
            raise ValueError(f"must be finite and >= 0, got {b}")
        return b

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.points)
        if len(self.scores) != n:
            raise ValueError(f"scores: has {len(self.scores)} entries for {n} points")
        for field in ("start", "end"):
            v = getattr(self, field)
            if not 0 <= v < n:
                raise ValueError(f"{field}: {v} is not a point index in 0..{n - 1}")
        if self.dist[self.start, self.end] > self.budget + LENGTH_TOLERANCE:
            raise ValueError(
                f"budget: {self.budget} is shorter than the start-end distance "
                f"{self.dist[self.start, self.end]:.6g}: no feasible path"
            )
        return self

    @property
    def n(self) -> int:
        return len(self.points)

    @property
    def closed(self) -> bool:
        """True when the path returns to its start (the thesis's base flights)."""
        return self.start == self.end

    @cached_property
    def coords(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)

    @cached_property
    def score_array(self) -> np.ndarray:
        return np.asarray(self.scores, dtype=float)

    @cached_property
    def dist(self) -> np.ndarray:
        """Euclidean distance matrix (read-only)."""
        c = self.coords
        d = np.sqrt(((c[:, None, :] - c[None, :, :]) ** 2).sum(axis=2))
        d.setflags(write=False)
        return d

    @property
    def customers(self) -> list[int]:
        """Points other than start and end (the ones that carry a collectable score)."""
        return [i for i in range(self.n) if i not in (self.start, self.end)]

    @cached_property
    def reachable(self) -> np.ndarray:
        """Boolean mask: point i lies on some path start→i→end within the budget."""
        d = self.dist
        mask = d[self.start] + d[:, self.end] <= self.budget + LENGTH_TOLERANCE
        mask[[self.start, self.end]] = True
        return mask


def make_op_instance(source: str = "<data>", **fields: Any) -> OPInstance:
    """Build an :class:`OPInstance`, turning validation errors into one-line InstanceErrors."""
    return build_validated(OPInstance, source, fields)
