"""How a gait lifts its feet and what it asks of its drives: pure functions of numpy arrays.

The design study's figures (pliobot_control.lab.design; composed by judge.gait_figures), beside
the signal metrics of pliobot_control.lab.metrics and as pure as they are: a swing's clearance
from the sampled sole heights, normal forces and the commanded swing phases, and the actuators'
travel per second from their sampled positions.

    c = swing_clearance(run.contacts_t_s, run.foot_height_m, run.foot_normal_force_n, in_swing)
    travel = actuator_travel_m_per_s(run.states_t_s, run.actuator_position_m)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """[(start, end), ...] of the runs of True in a 1-d boolean array (end exclusive)."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


@dataclasses.dataclass(frozen=True)
class Clearance:
    """How high the soles rise in swing: over every whole swing of every foot, the median and
    the lowest of the swing's highest sole height (m), and the share of swing samples on which
    the foot touches the ground (normal force > 0: it drags). NaN with no whole swing."""

    median_peak_m: float
    lowest_peak_m: float
    drag_share: float
    swings: int


def swing_clearance(
    t_s, foot_height_m, foot_normal_force_n, in_swing, t_start_s: float | None = None
) -> Clearance:
    """The soles' clearance in swing (`Clearance`) from the sampled sole heights (N, 4) and
    normal forces (N, 4) and `in_swing` (N, 4), whether each foot is commanded in swing at each
    sample; the swings that start after t_start_s and end before the last sample count whole."""
    t = np.asarray(t_s, dtype=float)
    height = np.asarray(foot_height_m, dtype=float).reshape(len(t), -1)
    touching = np.asarray(foot_normal_force_n, dtype=float).reshape(len(t), -1) > 0.0
    swing = np.asarray(in_swing, dtype=bool).reshape(len(t), -1)
    start = -math.inf if t_start_s is None else t_start_s
    peaks, dragged, samples = [], 0, 0
    for foot in range(height.shape[1]):
        for i, j in runs_of(swing[:, foot]):
            if i == 0 or j == len(t) or t[i] < start:
                continue  # not a whole swing in the window
            peaks.append(float(height[i:j, foot].max()))
            dragged += int(touching[i:j, foot].sum())
            samples += j - i
    if not peaks:
        return Clearance(math.nan, math.nan, math.nan, 0)
    return Clearance(float(np.median(peaks)), min(peaks), dragged / samples, len(peaks))


def actuator_travel_m_per_s(t_s, actuator_position_m, t_start_s: float | None = None) -> float:
    """The eight actuators' summed travel per second, sum_m integral |dP_m/dt| dt / duration,
    over [t_start_s, end]: how much displacement the drives move for the gait (a piezo stack's
    charge is proportional to its displacement, so this is the drives' charge throughput per
    unit of their gain). NaN with fewer than two samples."""
    t = np.asarray(t_s, dtype=float)
    mask = np.ones(len(t), dtype=bool) if t_start_s is None else t >= t_start_s
    p = np.asarray(actuator_position_m, dtype=float).reshape(len(t), -1)[mask]
    tw = t[mask]
    if len(tw) < 2 or tw[-1] <= tw[0]:
        return math.nan
    return float(np.abs(np.diff(p, axis=0)).sum() / (tw[-1] - tw[0]))
