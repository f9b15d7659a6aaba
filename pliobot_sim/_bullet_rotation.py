"""Bullet's rotation matrix of a quaternion, compiled:
what pybullet.getMatrixFromQuaternion returns.

    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation(orn)    # orn: (x, y, z, w)

The kernels around Bullet need the base's rotation at every sub-step. pybullet computes it in
`getMatrixFromQuaternion` with btMatrix3x3::setRotation (Bullet 3, double precision, scalar
path): s = 2 / |q|^2, the products of the components with s, then the nine entries, in that
order. This is the same arithmetic in the same order, compiled IEEE-strict (no fastmath, so
no FMA contraction), so it returns the same bits as pybullet, one Python call and a 9-tuple
fewer per sub-step (test/sim/test_tick_kernels.py compares the two on random and on
simulated quaternions).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def rotation(orn):
    """The row-major rotation matrix (9-tuple) of the quaternion `orn` (x, y, z, w), as Bullet's
    btMatrix3x3::setRotation computes it."""
    x, y, z, w = orn[0], orn[1], orn[2], orn[3]
    d = x * x + y * y + z * z + w * w
    s = 2.0 / d
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return (
        1.0 - (yy + zz),
        xy - wz,
        xz + wy,
        xy + wz,
        1.0 - (xx + zz),
        yz - wx,
        xz - wy,
        yz + wx,
        1.0 - (xx + yy),
    )


__all__ = ["rotation"]
