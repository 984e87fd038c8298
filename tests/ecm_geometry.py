"""Test helper shared by the Chapter 4 objective and SCIP tests: a jammed geometry."""

import numpy as np


def jammed(prob, passive_now=None):
    """Move jammer 0 onto the target's LOS from UAV 0 (between 2° and 6°), jammer 1 within 2° of UAV 1's;
    jammer estimates 0.5° off; ``passive_now`` set when given."""
    tp = prob.target_pred[:, :, [0, 3, 6]][0]  # (H, 3)
    for j, (s, ang) in enumerate([(0, 4.0), (1, 1.0)]):
        los = tp - prob.pos0[s]
        perp = np.cross(los, [0, 0, 1.0])
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        prob.jammer_pred[j] = prob.pos0[s] + 2.0 * los + np.tan(np.deg2rad(ang)) * 2.0 * np.linalg.norm(
            los, axis=-1, keepdims=True) * perp
    prob.jammer_angle_error[:] = np.deg2rad(0.5)
    if passive_now is not None:
        prob.passive_now = passive_now
    return prob
