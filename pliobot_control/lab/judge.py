"""Judge a run against its scenario: the report's figures and the paper's predictions per mode.

    summary = summarize(load_run("out/square-trot.mcap"), "square-trot")
    summary["max_steady_state_error_deg"], BOUNDS["square"].met(summary[BOUNDS["square"].key])

`summarize` measures what every run shares, then calls the function of the scenario's mission
mode (`open_loop`, `yaw_schedule`, `yaw_rate`, `path`), which measures that mode's figures and
sets them against the mode's predictions: Eqs. 39-42 of `pliobot_sim.model.turning`, with the
period T = 1 / frequency_hz and stance (1 - swing_fraction) T of the scenario's controller, and
the track L and wheelbase W of the scenario's body; the commanded foot path from the control
law's gait and trajectory (Eqs. 44-46). Report units (cm, degrees), the unit in every key;
values are floats, None where undefined (a step that never settled, a ratio to zero).
`BOUNDS` holds the results the paper states as bounds, by scenario family.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from pliobot_control import trajectory
from pliobot_control.allocation import clamp_step
from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.gait_metrics import actuator_travel_m_per_s, swing_clearance
from pliobot_control.lab.metrics import (
    DEFAULT_BAND_FRACTION,
    DEFAULT_BAND_MIN_DEG,
    DEFAULT_STEADY_FRACTION,
    cycle_height_range_m,
    end_offset,
    fit_circle,
    foot_paths_leg_m,
    foot_ranges_m,
    forward_speed_m_per_s,
    lateral_deviation,
    max_abs_yaw_deg,
    path_length_m,
    setpoint_schedule,
    stride_yaw_jitter_deg,
    support_fractions,
    tilt_rad,
    turning_rate_rad_per_s,
    yaw_step_responses,
    yaw_tracking_error_deg,
)
from pliobot_control.lab.path_metrics import (
    cross_track_error,
    final_position_error_m,
    time_to_complete_s,
)
from pliobot_control.lab.run_data import DIAGNOSTIC_LEVELS, RunData
from pliobot_control.scenario import Scenario, leg_kinematics, load_scenario, track_and_wheelbase_m
from pliobot_sim.model import turning

CM_PER_M = 100.0
TIPPED_TILT_DEG = 60.0
"""Tilt (angle between body z and world z) beyond which the robot has tipped over: no stance of
this robot leans past 60 deg with its feet on the ground."""


def tipped_over(orientation_xyzw) -> bool:
    """Whether a body of orientation (x, y, z, w) has tipped over: its tilt (metrics.tilt_rad)
    beyond TIPPED_TILT_DEG."""
    return math.degrees(tilt_rad(*[float(q) for q in orientation_xyzw])) > TIPPED_TILT_DEG


DEFAULT_TRANSIENT_FRACTION = 0.1


@dataclasses.dataclass(frozen=True)
class Bound:
    """A result stated as an upper bound on one `summarize` figure: |value| <= limit."""

    key: str
    limit: float
    source: str  # where it is stated: the paper's figure, or "beyond the paper"

    def met(self, value) -> bool:
        """Whether `value` (None or NaN where undefined: not met) is within the bound."""
        return value is not None and math.isfinite(value) and abs(value) <= self.limit

    def met_by(self, summary: dict) -> bool:
        """Whether a judged run meets the bound: it never tipped over, and its figure is within
        the bound (a tipped robot's figures are no walking robot's)."""
        return summary.get("tipped_over_at_s") is None and self.met(summary.get(self.key))


BOUNDS = {
    "open-trot": Bound("max_abs_yaw_deg", 10.0, "Fig. 27"),
    "straight": Bound("max_lateral_deviation_cm", 0.4, "Fig. 32"),
    "steering": Bound("max_rise_time_s", 0.2, "Fig. 33"),
    "square": Bound("max_steady_state_error_deg", 1.5, "Fig. 34"),
    "circle": Bound("end_offset_cm", 0.2, "Fig. 35: 0.2 cm in x and in y, here of the distance"),
    "path-straight": Bound("cross_track_error_max_cm", 0.4, "Fig. 32"),
    "path-square": Bound("final_position_error_cm", 0.5, "beyond the paper"),
    "path-circle": Bound("final_position_error_cm", 0.2, "beyond the paper"),
}
"""The bounds by scenario family (a scenario's name starts with its family's). The circle's end
(Fig. 35 ends 0.2 cm from its start in x and in y) is held to 0.2 cm of the distance. The path runs,
beyond the paper, are held to the yaw-only straight line's bound on their cross-track error and
to bounds of ours on their final error."""


@dataclasses.dataclass(frozen=True)
class Plan:
    """What the predictions take from a scenario: its controller, gait timing and body."""

    scenario: Scenario
    config: ControllerConfig
    period_s: float  # T = 1 / frequency_hz
    stance_fraction: float  # 1 - swing_fraction: the paper's 1/2; Eqs. 37-40 push S back in it
    track_m: float  # L
    wheelbase_m: float  # W

    @classmethod
    def of(cls, scenario: Scenario) -> Plan:
        config = scenario.controller_config()
        track_m, wheelbase_m = track_and_wheelbase_m(scenario.sim)
        return cls(
            scenario,
            config,
            1.0 / config.frequency_hz,
            1.0 - config.swing_fraction,
            track_m,
            wheelbase_m,
        )


@dataclasses.dataclass(frozen=True)
class Settings:
    """How steps and steady gaits are cut: the `summarize` keyword arguments."""

    band_fraction: float = DEFAULT_BAND_FRACTION
    band_min_deg: float = DEFAULT_BAND_MIN_DEG
    steady_fraction: float = DEFAULT_STEADY_FRACTION
    transient_fraction: float = DEFAULT_TRANSIENT_FRACTION


def summarize(
    run: RunData,
    scenario: Scenario | str | Path,
    band_fraction: float = DEFAULT_BAND_FRACTION,
    band_min_deg: float = DEFAULT_BAND_MIN_DEG,
    steady_fraction: float = DEFAULT_STEADY_FRACTION,
    transient_fraction: float = DEFAULT_TRANSIENT_FRACTION,
) -> dict[str, float | None]:
    """The figures that judge `run` against its scenario (a Scenario, name or path).

    Every mode: duration, end offset, max |yaw|, path length (resampled once per gait period T,
    so the stride's sway does not count) and mean speed (path length / duration), tilt and the
    time it tipped over, diagnostics; with foot contacts recorded, the support pattern after the
    transient (`support_fractions`: the share of ticks in the air, on one foot, on two, on three
    or four); the body's height range per gait cycle (`cycle_height_range_m`, median). Fits that
    assume a steady gait (turning rate and radius, forward speed) skip the first
    `transient_fraction` of the run. Then the mission mode's figures (`MODES`).
    """
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    judge = MODES.get(scenario.mission.mode)
    if judge is None:
        raise ValueError(f"mission mode {scenario.mission.mode!r} has no metrics")
    plan = Plan.of(scenario)
    settings = Settings(band_fraction, band_min_deg, steady_fraction, transient_fraction)
    t = run.t_s
    t_steady = t[0] + transient_fraction * (t[-1] - t[0])
    out = _every_run(run, plan, t_steady)
    out.update(judge(run, plan, settings, t_steady))
    return {key: _json_float(value) for key, value in out.items()}


def gait_figures(run: RunData, scenario: Scenario | str | Path) -> dict[str, float | None]:
    """What a gait costs and how it lifts its feet, beyond `summarize` (the design study's
    figures, pliobot_control.lab.design): from the first whole gait period on, the soles'
    clearance in swing (`swing_clearance`, each foot's swing from the scenario's gait phases at
    the contact samples), the actuators' travel per second and the largest |P| of any actuator."""
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    config = scenario.controller_config()
    out: dict[str, float] = {}
    if len(run.contacts_t_s):
        t_start = float(run.contacts_t_s[0]) + 1.0 / config.frequency_hz
        swing = config.make_gait().phases_array(run.contacts_t_s) < config.swing_fraction
        c = swing_clearance(
            run.contacts_t_s, run.foot_height_m, run.foot_normal_force_n, swing, t_start
        )
        out.update(
            {
                "swing_clearance_mm": c.median_peak_m * 1e3,
                "swing_clearance_lowest_mm": c.lowest_peak_m * 1e3,
                "swing_drag_share": c.drag_share,
            }
        )
    if len(run.states_t_s):
        t_start = float(run.states_t_s[0]) + 1.0 / config.frequency_hz
        travel = actuator_travel_m_per_s(run.states_t_s, run.actuator_position_m, t_start)
        out["actuator_travel_mm_per_s"] = travel * 1e3
        out["peak_actuator_displacement_um"] = float(np.abs(run.actuator_position_m).max()) * 1e6
    return {key: _json_float(value) for key, value in out.items()}


def _every_run(run: RunData, plan: Plan, t_steady: float) -> dict[str, float]:
    t, x, y, yaw = run.t_s, run.x_m, run.y_m, run.yaw_rad
    out: dict[str, float] = {"duration_s": run.duration_s, "odom_samples": float(len(t))}
    dx, dy, dist = end_offset(x, y)
    length = path_length_m(t, x, y, sample_interval_s=plan.period_s)
    out.update(
        {
            "end_offset_x_cm": dx * CM_PER_M,
            "end_offset_y_cm": dy * CM_PER_M,
            "end_offset_cm": dist * CM_PER_M,
            "max_abs_yaw_deg": max_abs_yaw_deg(yaw),
            "path_length_cm": length * CM_PER_M,
            "mean_speed_cm_per_s": _ratio(length, run.duration_s) * CM_PER_M,
        }
    )
    tilt_deg = np.degrees(run.tilt_rad)
    tipped = np.nonzero(tilt_deg > TIPPED_TILT_DEG)[0]
    out["max_tilt_deg"] = float(tilt_deg.max()) if len(tilt_deg) else math.nan
    out["tipped_over_at_s"] = float(t[tipped[0]]) if len(tipped) else math.nan
    if len(run.contacts_t_s):
        share = support_fractions(run.contacts_t_s, run.foot_normal_force_n, t_steady)
        out.update(
            {
                "support_airborne_fraction": float(share[0]),
                "support_one_foot_fraction": float(share[1]),
                "support_two_feet_fraction": float(share[2]),
                "support_three_or_four_feet_fraction": float(share[3:].sum()),
            }
        )
    out["cycle_height_range_mm"] = cycle_height_range_m(t, run.z_m, plan.period_s, t_steady) * 1e3
    for level in DIAGNOSTIC_LEVELS:
        out[f"diagnostics_{level.lower()}_count"] = float(run.diagnostics_by_level.get(level, 0))
    return out


# --------------------------------------------------------------------------------------------
# One function per mission mode: (run, plan, settings, t_steady) -> that mode's figures


def open_loop(run: RunData, plan: Plan, settings: Settings, t_steady: float) -> dict:
    """Fixed steps Sl, Sr: with Sl = Sr the lateral deviation from the start pose's line; the
    stride-to-stride yaw jitter; with actuator states recorded, leg 1's foot stroke (x range)
    and lift (y range) from the forward kinematics of the recorded actuators against the
    commanded trajectory's; the turning rate and radius against Eqs. 39 and 42, the rate also
    against a sliding diagonal pair (turning.skid_efficiency); the forward speed against
    Eq. 40 (slip ratio = 1 - measured / predicted)."""
    mission, config, period_s = plan.scenario.mission, plan.config, plan.period_s
    s_l, s_r = mission.left_step_m, mission.right_step_m
    out = {}
    if s_l == s_r:
        out.update(_lateral(run, None if len(run.yaw_rad) == 0 else float(run.yaw_rad[0])))
    out["stride_yaw_jitter_deg"] = stride_yaw_jitter_deg(run.t_s, run.yaw_rad, period_s, t_steady)
    if len(run.actuator_position_m):
        feet = foot_paths_leg_m(run.actuator_position_m, leg_kinematics(plan.scenario.sim))
        stroke, lift = foot_ranges_m(run.states_t_s, feet, t_steady)
        # The commanded path at the same sample times (gait phase from sim time), so that
        # sampling (1 ms against T / 8 = 3.1 ms segments) does not count as tracking error.
        steady = run.states_t_s >= t_steady
        phase = config.make_gait().phases_array(run.states_t_s[steady])
        dx, dy = trajectory.foot_offset(
            phase[:, 0],
            clamp_step(s_r, config.max_step_m),
            config.trajectory,
            config.lift_m,
            config.retraction_ratio,
            config.swing_fraction,
            **config.landing,
        )
        out.update(
            {
                "foot_stroke_mm": stroke * 1e3,
                "foot_lift_mm": lift * 1e3,
                "commanded_foot_stroke_mm": float(np.ptp(dx)) * 1e3,
                "commanded_foot_lift_mm": float(np.ptp(dy)) * 1e3,
                "foot_stroke_ratio": _ratio(stroke, float(np.ptp(dx))),
                "foot_lift_ratio": _ratio(lift, float(np.ptp(dy))),
            }
        )
    stance, track_m = plan.stance_fraction, plan.track_m
    out.update(
        _turn(
            run,
            t_steady,
            turning.yaw_rate_rad_per_s(s_l, s_r, period_s, track_m, stance),
            turning.turning_radius_m(s_l, s_r, track_m),
            turning.skid_yaw_rate_rad_per_s(s_l, s_r, period_s, track_m, plan.wheelbase_m, stance),
        )
    )
    out.update(_speed(run, t_steady, turning.body_speed_m_per_s(s_l, s_r, period_s, stance)))
    return out


def yaw_schedule(run: RunData, plan: Plan, settings: Settings, t_steady: float) -> dict:
    """Held yaw setpoints: per hold k the `StepResponse` fields as `step{k}_<field>` (band
    max(band_fraction |step|, band_min_deg); steady state over the last steady_fraction of each
    hold); the worst rise, settling time and overshoot over the steps (holds after the first),
    the worst and mean steady-state error over every hold; with a single hold, the lateral
    deviation from the commanded line (through the start along psi_ref); the forward speed
    against 2 S0 / T. The schedule is the recorded setpoint series if there is one, else the
    scenario's."""
    mission = plan.scenario.mission
    schedule = setpoint_schedule(run.setpoint_t_s, run.yaw_setpoint_rad) or [
        tuple(entry) for entry in mission.yaw_schedule_deg
    ]
    steps = yaw_step_responses(
        run.t_s,
        run.yaw_rad,
        schedule,
        settings.band_fraction,
        settings.band_min_deg,
        settings.steady_fraction,
    )
    out = {
        "yaw_band_fraction": settings.band_fraction,
        "yaw_band_min_deg": settings.band_min_deg,
        "steady_state_fraction": settings.steady_fraction,
    }
    for k, step in enumerate(steps):
        for field in (
            "step_deg",
            "band_deg",
            "rise_time_s",
            "settling_time_s",
            "overshoot_deg",
            "overshoot_percent",
            "steady_state_error_deg",
            "steady_state_max_error_deg",
        ):
            out[f"step{k}_{field}"] = getattr(step, field)
    out["yaw_step_count"] = float(len(steps) - 1)
    later = steps[1:]
    if later:
        settle = np.array([step.settling_time_s for step in later])
        out["unsettled_step_count"] = float(np.isnan(settle).sum())
        for field in ("rise_time_s", "settling_time_s", "overshoot_deg"):
            values = np.array([getattr(step, field) for step in later])
            # One step that never entered (or never stayed in) its band: no maximum.
            out[f"max_{field}"] = math.nan if np.isnan(values).any() else values.max()
    if steps:  # every hold, the first included, has a steady state (the paper's square)
        steady = np.array([step.steady_state_error_deg for step in steps])
        out["max_steady_state_error_deg"] = steady.max()
        out["mean_steady_state_error_deg"] = steady.mean()
    if len(schedule) == 1:
        out.update(_lateral(run, math.radians(schedule[0][1])))
    out.update(_speed(run, t_steady, _base_speed_m_per_s(plan)))
    return out


def yaw_rate(run: RunData, plan: Plan, settings: Settings, t_steady: float) -> dict:
    """A yaw setpoint ramping at omega_ref: the turning rate against omega_ref, the radius
    against v / omega_ref with v = 2 S0 / T, the forward speed against v, and the yaw tracking
    error (Eq. 49) against the recorded setpoints after the transient."""
    omega_ref = math.radians(plan.scenario.mission.yaw_rate_deg_s)
    v = _base_speed_m_per_s(plan)
    out = _turn(run, t_steady, omega_ref, v / omega_ref if omega_ref else math.inf)
    out.update(_speed(run, t_steady, v))
    if len(run.setpoint_t_s):
        e = np.abs(
            yaw_tracking_error_deg(
                run.t_s, run.yaw_rad, run.setpoint_t_s, run.yaw_setpoint_rad, t_start_s=t_steady
            )
        )
        if len(e):
            out.update(
                {
                    "max_yaw_tracking_error_deg": float(e.max()),
                    "rms_yaw_tracking_error_deg": float(np.sqrt(np.mean(e * e))),
                }
            )
    return out


def path(run: RunData, plan: Plan, settings: Settings, t_steady: float) -> dict:
    """Waypoints: the cross-track error (max, rms), the final position error and the time to
    complete (arrival tolerance from the scenario, pass radius lookahead + tolerance), against
    the recorded path if there is one, else the scenario's."""
    mission = plan.scenario.mission
    x, y = run.x_m, run.y_m
    waypoints = run.path_xy_m if len(run.path_xy_m) else np.asarray(mission.waypoints_m)
    closed = mission.closed
    ct_max, ct_rms = cross_track_error(x, y, waypoints, closed)
    return {
        "cross_track_error_max_cm": ct_max * CM_PER_M,
        "cross_track_error_rms_cm": ct_rms * CM_PER_M,
        "final_position_error_cm": final_position_error_m(x, y, waypoints, closed) * CM_PER_M,
        "time_to_complete_s": time_to_complete_s(
            run.t_s,
            x,
            y,
            waypoints,
            mission.arrival_tolerance_m,
            pass_radius_m=mission.lookahead_m + mission.arrival_tolerance_m,
            closed=closed,
        ),
    }


MODES = {"open_loop": open_loop, "yaw_schedule": yaw_schedule, "yaw_rate": yaw_rate, "path": path}


# --------------------------------------------------------------------------------------------
# Figures the modes share


def _base_speed_m_per_s(plan: Plan) -> float:
    """v = 2 S0 / T (Eqs. 37-38; S0 / (stance T) beyond the paper's stance of T/2)."""
    return turning.side_velocity_m_per_s(
        plan.config.base_step_m, plan.period_s, plan.stance_fraction
    )


def _lateral(run: RunData, heading_rad: float | None) -> dict:
    dev = lateral_deviation(run.x_m, run.y_m, heading_rad=heading_rad)
    return {
        "max_lateral_deviation_cm": dev.max_abs_m * CM_PER_M,
        "signed_lateral_deviation_at_max_cm": dev.signed_at_max_m * CM_PER_M,
        "max_left_deviation_cm": dev.max_left_m * CM_PER_M,
        "max_right_deviation_cm": dev.max_right_m * CM_PER_M,
        "rms_lateral_deviation_cm": dev.rms_m * CM_PER_M,
    }


def _speed(run: RunData, t_steady: float, predicted_m_per_s: float) -> dict:
    measured = forward_speed_m_per_s(run.t_s, run.x_m, run.y_m, run.yaw_rad, t_start_s=t_steady)
    ratio = _ratio(measured, predicted_m_per_s)
    return {
        "forward_speed_cm_per_s": measured * CM_PER_M,
        "predicted_speed_cm_per_s": predicted_m_per_s * CM_PER_M,
        "speed_ratio": ratio,
        "slip_ratio": 1.0 - ratio,
    }


def _turn(
    run: RunData,
    t_steady: float,
    predicted_rate: float,
    predicted_radius: float,
    skid_rate: float | None = None,
) -> dict:
    t, x, y = run.t_s, run.x_m, run.y_m
    rate = turning_rate_rad_per_s(t, run.yaw_rad, t_start_s=t_steady)
    mask = t >= t_steady
    fit = fit_circle(x[mask], y[mask], yaw_rate_sign=rate)
    out = {
        "turning_rate_deg_per_s": math.degrees(rate),
        "predicted_turning_rate_deg_per_s": math.degrees(predicted_rate),
        "turning_rate_ratio": _ratio(rate, predicted_rate),
        "turning_radius_cm": fit.radius_m * CM_PER_M,
        "predicted_turning_radius_cm": predicted_radius * CM_PER_M,
        "turning_radius_ratio": _ratio(fit.radius_m, predicted_radius),
        "circle_fit_rms_residual_cm": fit.rms_residual_m * CM_PER_M,
    }
    if skid_rate is not None:
        out.update(
            {
                "skid_turning_rate_deg_per_s": math.degrees(skid_rate),
                "skid_turning_rate_ratio": _ratio(rate, skid_rate),
            }
        )
    return out


def _json_float(value) -> float | None:
    """A plain float, or None where the figure is undefined (NaN or infinite: not JSON)."""
    value = float(value)
    return value if math.isfinite(value) else None


def _ratio(measured: float, predicted: float) -> float:
    return measured / predicted if predicted != 0.0 and math.isfinite(predicted) else math.nan
