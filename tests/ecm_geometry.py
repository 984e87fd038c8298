"""Test helper shared by the Chapter 4 objective and SCIP tests: a jammed geometry."""

import numpy as np


def jammed(prob, passive_now=None, angles=(4.0, 1.0)):
    """Move jammer 0 about ``angles[0]``° off the target's LOS from UAV 0 (default: between the thresholds
    2° and 6° of (4.34)), jammer 1 about ``angles[1]``° off UAV 1's; jammer estimates 0.5° off;
    ``passive_now`` set when given."""
    tp = prob.target_pred[:, :, [0, 3, 6]][0]  # (H, 3)
    for j, (s, ang) in enumerate([(0, angles[0]), (1, angles[1])]):
        los = tp - prob.pos0[s]
        perp = np.cross(los, [0, 0, 1.0])
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        prob.jammer_pred[j] = prob.pos0[s] + 2.0 * los + np.tan(np.deg2rad(ang)) * 2.0 * np.linalg.norm(
            los, axis=-1, keepdims=True) * perp
    prob.jammer_angle_error[:] = np.deg2rad(0.5)
    if passive_now is not None:
        prob.passive_now = passive_now
    return prob
