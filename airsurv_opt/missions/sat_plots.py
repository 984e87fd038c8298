"""Figs. 3.25–3.27-like plots (centroid / detected-target position PCRLB vs step, 95 % CI bands)
and a 3D trajectory plot of one recorded run (UAVs, centroid truth / estimate, target)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from airsurv_opt.instances.sat import SatInstance


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _band(ax, c: dict, label: str, x0: int = 0):
    m = np.array([np.nan if v is None else v for v in c["mean"]], dtype=float)
    lo = np.array([np.nan if v is None else v for v in c["lo"]], dtype=float)
    hi = np.array([np.nan if v is None else v for v in c["hi"]], dtype=float)
    x = np.arange(x0, x0 + m.size)
    (ln,) = ax.plot(x, m, "-o", ms=3, label=label)
    ax.fill_between(x, lo, hi, color=ln.get_color(), alpha=0.2)


def plot_curves(aggs: dict[str, dict], scenario: str, out_dir: Path, tag: str = "") -> list[Path]:
    """Centroid PCRLB from scan start (Fig. 3.25) and detected-target PCRLB vs measurement step
    (Fig. 3.26 fixed target / Fig. 3.27 random target) for several methods; one PNG each."""
    plt = _plt()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = scenario.split("/")[-1] + (f"-{tag}" if tag else "")
    paths = []
    for key, title, xlabel, fig_no in (
            ("centroid_curve", "search-space centroid", "step from the start of scanning", "3.25"),
            ("target_curve", "detected target", "measurement step (0 = detection)",
             "3.26" if "fixed" in scenario else "3.27")):
        fig, ax = plt.subplots(figsize=(7, 4))
        for method, a in aggs.items():
            _band(ax, a[key], f"{method} ({a['runs']} runs)")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("position PCRLB, tr (m²)")
        ax.set_yscale("log")
        ax.set_title(f"{scenario}: {title} (like Fig. {fig_no}); bands: 95 % CI of the mean", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        p = out_dir / f"sat-{stem}-{key.split('_')[0]}-pcrlb.png"
        fig.tight_layout()
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def plot_trajectories(result: dict, inst: SatInstance, out: Path) -> Path:
    """3D trajectories of one recorded run: UAVs, centroid truth and estimate, target, scan start."""
    plt = _plt()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = result["record"]
    uav = np.array([r["uav"] for r in rec])  # (K, S, 3)
    ct = np.array([r["centroid_true"] for r in rec])
    ce = np.array([r["centroid_est"] for r in rec])
    tt = np.array([[t["true"] for t in r["targets"]] for r in rec])  # (K, Q, 3)
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    for s in range(uav.shape[1]):
        ax.plot(uav[:, s, 0], uav[:, s, 1], uav[:, s, 2], "-", lw=1.2, label=f"UAV {s + 1}")
        ax.scatter(*uav[0, s], marker="o", s=20)
    ax.plot(ct[:, 0], ct[:, 1], ct[:, 2], "k-", lw=1, label="centroid (truth)")
    ax.plot(ce[:, 0], ce[:, 1], ce[:, 2], "k:", lw=1, label="centroid (fused estimate)")
    for q in range(tt.shape[1]):
        ax.plot(tt[:, q, 0], tt[:, q, 1], tt[:, q, 2], "r--", lw=1, label="target" if q == 0 else None)
    s0 = result.get("start_step")
    if s0 is not None:
        ax.scatter(*uav[s0].T, marker="^", s=30, c="g", label="scan start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{inst.name} {result['method']} seed {result['seed']}: {len(rec) - 1} steps")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
