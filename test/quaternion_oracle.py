"""Rigid transforms written out in the tests' own few lines, independent of the code under test
(pliobot_msgs_py.ros.tf_message, scene): quaternions (x, y, z, w) as TF carries them.

    p_world = rotate(q, p_body) + t
    t, q = compose((t_ab, q_ab), (t_bc, q_bc))     # the pose c in a's frame
"""

from __future__ import annotations

import numpy as np


def rotate(q, v) -> np.ndarray:
    """v rotated by the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def compose(a, b):
    """(translation, quaternion) of pose b expressed in a's parent: a * b."""
    (ta, qa), (tb, qb) = a, b
    x1, y1, z1, w1 = qa
    x2, y2, z2, w2 = qb
    q = (
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    )
    return np.asarray(ta) + rotate(qa, tb), q
