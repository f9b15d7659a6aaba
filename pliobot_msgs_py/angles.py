"""Angles shared by the contract converters and the pure cores (no ROS import): wrapping, and
the yaw of a quaternion (the one place the controller, the core loop and the recording reader
read a heading from an attitude)."""

import math

TWO_PI = 2.0 * math.pi


def wrap_rad(angle):
    """Angle(s) in rad wrapped to [-pi, pi); floats or numpy arrays."""
    return (angle + math.pi) % TWO_PI - math.pi


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad, [-pi, pi]) of a quaternion, ZYX convention, for any attitude; ValueError for a
    non-finite or zero quaternion. (Written out: it runs on every tick of every node and core
    run; the norm's sum is taken left to right, x^2 + y^2 + z^2 + w^2.)"""
    isfinite = math.isfinite
    if not (isfinite(x) and isfinite(y) and isfinite(z) and isfinite(w)):
        raise ValueError(f"quaternion {(x, y, z, w)} is not finite")
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-12:
        raise ValueError("quaternion has zero norm")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
