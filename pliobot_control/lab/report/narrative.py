"""The report's prose: narrative.md's blocks, their placeholders filled from this run's figures.

    values = {**robot_figures(swings), **measured_figures(all_metrics, spreads, mirrors, runs)}
    text = render("head", values)

`robot_figures` computes what the configured robot implies (the body's centre of mass against
the feet, pliobot_sim.model.body; the pace's fall, landing and landing force in both leg models,
pliobot_sim.model.pace, with the first swing measured by report.first_swing; the body-on-two-legs
modes; the sliding diagonal's eta, pliobot_sim.model.turning) and reads the chosen parameters
from config/; `measured_figures` takes the rest from the judged runs (metrics.json's entries, by
leg model and scenario), their spreads over the perturbed starts (study_figures.Spread: a chaotic
figure reads as min / median / max) and the mirror runs (`suite.mirror_run`). A figure the run
does not have renders as "n/a".
"""

from __future__ import annotations

import math
import re
import string
from pathlib import Path

import numpy as np

from pliobot_control import trajectory
from pliobot_control.controller import ControllerConfig
from pliobot_control.guidance import GuidanceConfig
from pliobot_control.lab.core_loop import simulator
from pliobot_control.lab.judge import BOUNDS
from pliobot_control.lab.report.rows import fmt
from pliobot_control.lab.report.suite import LEG_MODELS
from pliobot_control.lab.study_figures import pace_pairs
from pliobot_control.scenario import load_scenario, track_and_wheelbase_m
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.model import pace, turning
from pliobot_sim.model.body import base_mass_properties, feet_centre_m, leg_mounts_m

TEMPLATE = Path(__file__).with_name("narrative.md")
_BLOCK = re.compile(r"^<!-- block: ([a-z_]+) -->\n", re.MULTILINE)
CIRCLE_PAPER_END_CM = (0.2, 0.2)
"""The paper's circle (Fig. 35) ends 0.2 cm from its start in x and in y (compared in kind)."""
PACE_CLOSED_LOOP = ("straight", "steering", "square", "circle")


def blocks(path: Path = TEMPLATE) -> dict[str, str]:
    """narrative.md's blocks by name, each without its trailing newline."""
    parts = _BLOCK.split(path.read_text(encoding="utf-8"))
    return {name: text.rstrip("\n") for name, text in zip(parts[1::2], parts[2::2])}


class _Figures(string.Formatter):
    """str.format with 'n/a' for a figure the run does not have (None or not finite)."""

    def format_field(self, value, format_spec):
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return "n/a"
        return super().format_field(value, format_spec)


def render(name: str, values: dict) -> str:
    """Block `name` of narrative.md with `values` in its placeholders."""
    return _Figures().vformat(blocks()[name], (), values)


def _stance_g(step_m: float, config: ControllerConfig, gravity: float) -> float:
    """The stance's peak fore-aft foot acceleration at step S, in g (Eqs. 44-46)."""
    period = 1.0 / config.frequency_hz
    phase = np.linspace(config.swing_fraction, 1.0, 4001, endpoint=False)
    ax = trajectory.foot_acceleration(
        phase,
        step_m,
        period,
        config.trajectory,
        config.lift_m,
        config.retraction_ratio,
        config.swing_fraction,
    )[0]
    return float(np.abs(ax).max()) / gravity


def robot_figures(swings: dict | None = None) -> dict:
    """What the configured robot and controller imply, computed: the centre of mass against the
    feet, the pace closed form in both leg models at the controller's period (with the measured
    first swings of `swings`, {leg model: report.first_swing.FirstSwing}, if given), the body's
    modes on two compliant legs against the gait's excitation, eta, and the parameters chosen
    rather than sourced."""
    with simulator({"sim.leg_compliance": "piezo"}) as sim:
        body = pace.from_simulator(sim)
        k_x, k_z = sim.leg_foot_stiffness_n_per_m
        lm_m = sim.config.kinematics.geometry.crank_arm_length_m
        _, com, _ = base_mass_properties(sim.config.body, sim.layout, leg_mounts_m(sim.config.body))
        feet = feet_centre_m(sim.config.body, sim.layout)
    with simulator({"sim.leg_compliance": "rigid"}) as sim:
        rigid = pace.from_simulator(sim)
    config = ControllerConfig.from_config()
    period = 1.0 / config.frequency_hz
    weight = body.weight_n
    shape = pace.paper_lift(config.trajectory)
    lift = pace.SwingLift(shape, config.lift_m, config.swing_fraction * period)
    land = pace.landing(body, lift)
    open_step = load_scenario("open-pace-quintic").mission.right_step_m
    overlap = load_scenario("straight-pace-overlap").controller_config().swing_fraction
    modes = [
        math.sqrt(2.0 * stiffness / body.mass_kg) / (2.0 * math.pi) for stiffness in (k_x, k_z)
    ]
    ratios = [config.frequency_hz / modes[0], 2.0 * config.frequency_hz / modes[1]]
    track_m, wheelbase_m = track_and_wheelbase_m()
    heading_bound_deg = math.degrees(GuidanceConfig.from_config().max_heading_error_rad)
    p_only_deg = config.base_step_m / config.kp_m_per_deg  # |e| at which Kp e = S0
    clause = "heading_below" if heading_bound_deg < p_only_deg else "heading_above"
    values = {
        "com_offset_um": float(np.hypot(*(com[:2] - feet[:2]))) * 1e6,
        "mount_shift_mm": float(feet[0]) * 1e3,
        "lm_mm": lm_m * 1e3,
        "fore_aft_hz": modes[0],
        "vertical_hz": modes[1],
        "stride_hz": config.frequency_hz,
        "support_hz": 2.0 * config.frequency_hz,
        "fore_aft_ratio": ratios[0],
        "vertical_ratio": ratios[1],
        "fore_aft_transmissibility": 1.0 / (ratios[0] ** 2 - 1.0),
        "vertical_transmissibility": 1.0 / (ratios[1] ** 2 - 1.0),
        "support_ms": period / 2 * 1e3,
        "period_ms": period * 1e3,
        "com_height_mm": body.com_height_m * 1e3,
        "half_track_mm": body.half_track_m * 1e3,
        "lift_mm": config.lift_m * 1e3,
        "leg_stiffness_n_per_m": k_z,
        "mass_g": body.mass_kg * 1e3,
        "stance_g_closed": _stance_g(config.base_step_m, config, body.gravity_m_s2),
        "stance_g_open": _stance_g(open_step, config, body.gravity_m_s2),
        "friction_g": body.static_friction,
        "alpha_sliding": pace.tipping_acceleration_rad_s2(body, "sliding"),
        "alpha_sticking": pace.tipping_acceleration_rad_s2(body, "sticking"),
        "landing_ms": land.time_s * 1e3,
        "landing_share": land.time_s / lift.swing_time_s,
        "landing_speed_m_per_s": land.speed_m_per_s,
        "stroke_left_mm": land.stroke_left_m * 1e3,
        "piezo_peak_w": pace.peak_landing_force_n(body, lift) / weight,
        "rigid_peak_w": pace.peak_landing_force_n(rigid, lift) / weight,
        "piezo_press_w": 2 * pace.pressed_force_n(body, land.stroke_left_m) / weight,
        "rigid_press_w": 2 * pace.pressed_force_n(rigid, land.stroke_left_m) / weight,
        "sigma_star": pace.no_flight_swing_fraction(body, shape, config.lift_m, period),
        "rigid_sigma_star": pace.no_flight_swing_fraction(rigid, shape, config.lift_m, period),
        "overlap_swing": overlap,
        "overlap_double_support": 0.5 - overlap,
        "eta": turning.skid_efficiency(track_m, wheelbase_m),
        "track_mm": track_m * 1e3,
        "wheelbase_mm": wheelbase_m * 1e3,
        "steering_bound_s": BOUNDS["steering"].limit,
        "leg_damping_ratio": sim_defaults()["sim.leg_damping_ratio"],
        "heading_bound_deg": heading_bound_deg,
        "heading_bound_clause": render(clause, {"p_only_heading_deg": p_only_deg}),
        "circle_paper_x_cm": CIRCLE_PAPER_END_CM[0],
        "circle_paper_y_cm": CIRCLE_PAPER_END_CM[1],
    }
    for leg in ("piezo", "rigid"):
        swing = (swings or {}).get(leg)
        values.update(
            {
                f"{leg}_roll_deg": swing and math.degrees(swing.roll_before_rad),
                f"{leg}_landed_ms": swing and swing.landed_at_s and swing.landed_at_s * 1e3,
                f"{leg}_impulse_uns": swing and swing.impulse_n_s * 1e6,
                f"{leg}_model_impulse_uns": swing and swing.model_impulse_n_s * 1e6,
            }
        )
    swing = (swings or {}).get("piezo")
    values["sliding_roll_deg"] = swing and math.degrees(swing.roll_closed_form_rad("sliding"))
    values["sticking_roll_deg"] = swing and math.degrees(swing.roll_closed_form_rad("sticking"))
    return values


def _counted_verdict(spread, summary: dict | None, family: str) -> str | None:
    """'meets' / 'misses' over the starts (or 'meets in k of n starts'), the run's without."""
    if spread is not None and spread.exact is False and spread.met is not None:
        if spread.met == spread.starts:
            return "meets"
        if spread.met == 0:
            return "misses"
        return f"meets in {spread.met} of {spread.starts} starts"
    if not summary or "duration_s" not in summary:
        return None
    return "meets" if BOUNDS[family].met_by(summary) else "misses"


def measured_figures(
    all_metrics: dict, spreads: dict | None = None, mirrors: dict | None = None, runs=None
) -> dict:
    """The narrative's figures from the judged runs ({leg model: {scenario: summary}}), their
    spreads ({leg model: {scenario: {key: Spread}}}), the mirror runs ({leg model: {scenario:
    Mirror}}) and the study's runs (for Fig. 26's pairs)."""
    spreads = spreads or {}

    def get(leg, stem, key):
        return all_metrics.get(leg, {}).get(stem, {}).get(key)

    def spread(leg, stem, key):
        return spreads.get(leg, {}).get(stem, {}).get(key)

    def text(leg, stem, key):
        """A figure as the tables give it: min / median / max if chaotic, else the run's."""
        s = spread(leg, stem, key)
        if s is not None and s.exact is False:
            if not s.finite:
                return "n/a (every start tipped over)" if s.tipped == s.starts else "n/a"
            return f"{fmt(s.low)} / {fmt(s.median)} / {fmt(s.high)}"
        value = get(leg, stem, key)
        if value is None and get(leg, stem, "tipped_over_at_s") is not None:
            return "n/a (tipped over)"
        return fmt(value)

    def over(leg, prefix, key, stems=None):
        """Every value of `key` over the runs starting with `prefix` (and their starts)."""
        out = []
        for stem, m in all_metrics.get(leg, {}).items():
            if not stem.startswith(prefix) or (stems and stem not in stems):
                continue
            s = spread(leg, stem, key)
            out += s.finite if s is not None else [v for v in [m.get(key)] if v is not None]
        return out

    def low(values):
        return min(values) if values else None

    def high(values):
        return max(values) if values else None

    def verdict(leg, family, stem):
        return _counted_verdict(
            spread(leg, stem, BOUNDS[family].key), all_metrics.get(leg, {}).get(stem), family
        )

    values = {
        "leg_models": len(all_metrics),
        "rigid_upright_list": None,
        "graph_legs": None,
        "core_legs": None,
    }  # write.py names the sources
    for leg in dict.fromkeys([*LEG_MODELS, *all_metrics]):
        metrics = all_metrics.get(leg, {})
        ran = {stem: m for stem, m in metrics.items() if "duration_s" in m}
        upright = [stem for stem, m in ran.items() if m.get("tipped_over_at_s") is None]
        opened = [stem for stem in ran if stem.startswith("open-")]
        values.update(
            {
                f"{leg}_upright": len(upright),
                f"{leg}_runs": len(metrics),
                f"{leg}_open_upright": sum(stem in upright for stem in opened),
                f"{leg}_open_runs": len(opened),
            }
        )
        if leg == "rigid" and metrics:
            values["rigid_upright_list"] = (
                ("upright: " + ", ".join(upright)) if upright else "none upright"
            )
    rigid_pace = [spread("rigid", stem, "max_tilt_deg") for stem in PACE_CLOSED_LOOP]
    rigid_pace = [s for s in rigid_pace if s is not None]
    values.update(
        {
            "rigid_pace_tipped": sum(s.tipped for s in rigid_pace) if rigid_pace else None,
            "rigid_pace_starts": sum(s.starts for s in rigid_pace) if rigid_pace else None,
        }
    )
    piezo = "piezo"
    trot_turns = [
        stem
        for stem in all_metrics.get(piezo, {})
        if stem.startswith("turn-") and stem.endswith("-trot")
    ]
    pace_turns = [
        stem
        for stem in ("turn-left", "turn-right", "turn-in-place")
        if stem in all_metrics.get(piezo, {})
    ]
    drift = None
    if get(piezo, "straight-pace-overlap", "end_offset_x_cm") is not None:
        drift = abs(
            math.degrees(
                math.atan2(
                    get(piezo, "straight-pace-overlap", "end_offset_y_cm"),
                    get(piezo, "straight-pace-overlap", "end_offset_x_cm"),
                )
            )
        )
    path = get(piezo, "straight", "path_length_cm")
    path_spread = spread(piezo, "straight", "path_length_cm")
    if path_spread is not None and path_spread.median is not None:
        path = path_spread.median
    step_deg, rise_s = _slowest_step(all_metrics.get(piezo, {}).get("steering-trot", {}))
    below, starts = (
        pace_pairs([r for r in runs or [] if r.variant == piezo]) if runs else (None, None)
    )

    def ratios(stems, key):
        return [v for stem in stems if (v := get(piezo, stem, key)) is not None]

    values.update(
        {
            "pace_tilt_lo": low(over(piezo, "open-pace", "max_tilt_deg")),
            "pace_tilt_hi": high(over(piezo, "open-pace", "max_tilt_deg")),
            "pace_kick_lo": low(over(piezo, "open-pace", "stride_yaw_jitter_deg")),
            "pace_kick_hi": high(over(piezo, "open-pace", "stride_yaw_jitter_deg")),
            "trot_kick_hi": high(over(piezo, "open-trot", "stride_yaw_jitter_deg")),
            "trot_rate_lo": low(over(piezo, "open-trot", "turning_rate_deg_per_s")),
            "trot_rate_hi": high(over(piezo, "open-trot", "turning_rate_deg_per_s")),
            "straight_piezo_verdict": verdict(piezo, "straight", "straight"),
            "straight_piezo_spread": text(piezo, "straight", "max_lateral_deviation_cm"),
            "straight_piezo_yaw_spread": text(piezo, "straight", "max_steady_state_error_deg"),
            "straight_path_cm": path,
            "straight_heading_allowance_deg": (
                math.degrees(BOUNDS["straight"].limit / path) if path else None
            ),
            "steering_piezo_verdict": verdict(piezo, "steering", "steering"),
            "steering_piezo_spread": text(piezo, "steering", "max_rise_time_s"),
            "square_piezo_verdict": verdict(piezo, "square", "square"),
            "square_piezo_spread": text(piezo, "square", "max_steady_state_error_deg"),
            "circle_piezo_spread": text(piezo, "circle", "end_offset_cm"),
            "pace_pair_below": below,
            "pace_pair_starts": starts,
            "overlap_airborne": high(
                [
                    m.get("support_airborne_fraction")
                    for stem, m in all_metrics.get(piezo, {}).items()
                    if "pace-overlap" in stem and m.get("support_airborne_fraction") is not None
                ]
            ),
            "square_overlap_verdict": verdict(piezo, "square", "square-pace-overlap"),
            "square_overlap_deg": text(piezo, "square-pace-overlap", "max_steady_state_error_deg"),
            "straight_overlap_verdict": verdict(piezo, "straight", "straight-pace-overlap"),
            "straight_overlap_cm": text(piezo, "straight-pace-overlap", "max_lateral_deviation_cm"),
            "straight_overlap_yaw_deg": get(
                piezo, "straight-pace-overlap", "step0_steady_state_max_error_deg"
            ),
            "straight_overlap_drift_deg": drift,
            "path_overlap_cm": text(
                piezo, "path-straight-pace-overlap", "cross_track_error_max_cm"
            ),
            "overlap_rise_s": text(piezo, "steering-pace-overlap", "max_rise_time_s"),
            "overlap_skid_rise_s": text(piezo, "steering-pace-overlap-skid", "max_rise_time_s"),
            "trot_turn_lo": low(ratios(trot_turns, "turning_rate_ratio")),
            "trot_turn_hi": high(ratios(trot_turns, "turning_rate_ratio")),
            "trot_skid_lo": low(ratios(trot_turns, "skid_turning_rate_ratio")),
            "trot_skid_hi": high(ratios(trot_turns, "skid_turning_rate_ratio")),
            "pace_turn_lo": low(ratios(pace_turns, "turning_rate_ratio")),
            "pace_turn_hi": high(ratios(pace_turns, "turning_rate_ratio")),
            "trot_step_deg": step_deg,
            "trot_rise_s": fmt(rise_s)
            if rise_s is not None
            else text(piezo, "steering-trot", "max_rise_time_s"),
            "trot_skid_rise_s": text(piezo, "steering-trot-skid", "max_rise_time_s"),
            "path_gaits": _path_gaits(all_metrics.get(piezo, {})),
        }
    )
    for prefix, leg, name in (
        ("trot", "piezo", "open-trot-quintic"),
        ("overlap", "piezo", "straight-pace-overlap"),
        ("rigid_trot", "rigid", "open-trot-quintic"),
    ):
        mirror = (mirrors or {}).get(leg, {}).get(name)
        values.update(
            {
                f"{prefix}_mirror_m": mirror and mirror.position_error_m,
                f"{prefix}_mirror_rad": mirror and mirror.yaw_error_rad,
                f"{prefix}_mirror_s": mirror and mirror.duration_s,
                f"{prefix}_mirror_sideways_mm": mirror and mirror.sideways_m * 1e3,
                f"{prefix}_mirror_yaw_deg": mirror and math.degrees(mirror.yaw_excursion_rad),
            }
        )
    return values


def _slowest_step(summary: dict) -> tuple[float | None, float | None]:
    """(|step| in deg, rise time in s) of the step (a hold after the first) slowest into its
    band; (None, None) without steps or with one that never entered it."""
    count = int(summary.get("yaw_step_count") or 0)
    rises = [
        (summary.get(f"step{k}_rise_time_s"), summary.get(f"step{k}_step_deg"))
        for k in range(1, count + 1)
    ]
    if not rises or any(rise is None for rise, _ in rises):
        return None, None
    rise, step = max(rises)
    return abs(step), rise


def _path_gaits(all_metrics: dict) -> str | None:
    """'trot (path-straight, path-square) and pace (path-straight-pace-overlap)' for the path
    runs of this suite; None without any."""
    gaits: dict[str, list[str]] = {}
    for stem in all_metrics:
        if stem.startswith("path-"):
            gaits.setdefault(load_scenario(stem).controller_config().gait, []).append(stem)
    if not gaits:
        return None
    return " and ".join(f"{gait} ({', '.join(stems)})" for gait, stems in gaits.items())


def support_compared(metrics: dict, spreads: dict | None = None) -> dict | None:
    """The open-loop quintic trot against the pace on the ground (one leg model's runs and
    spreads), None without both runs; a chaotic figure as its range over the starts."""
    pace_run, trot = metrics.get("open-pace-quintic"), metrics.get("open-trot-quintic")
    if (
        not pace_run
        or not trot
        or pace_run.get("support_airborne_fraction") is None
        or trot.get("support_airborne_fraction") is None
    ):
        return None

    def text(stem, summary, key, digits, unit=""):
        s = (spreads or {}).get(stem, {}).get(key)
        if s is not None and s.exact is False and s.finite:
            return f"{s.low:.{digits}f}-{s.high:.{digits}f}{' ' + unit if unit else ''}"
        value = summary.get(key)
        return "n/a" if value is None else f"{value:.{digits}f}{' ' + unit if unit else ''}"

    return {
        "trot_airborne": text("open-trot-quintic", trot, "support_airborne_fraction", 2),
        "trot_one_foot": text("open-trot-quintic", trot, "support_one_foot_fraction", 2),
        "pace_airborne": text("open-pace-quintic", pace_run, "support_airborne_fraction", 2),
        "pace_one_foot": text("open-pace-quintic", pace_run, "support_one_foot_fraction", 2),
        "pace_bounce": text("open-pace-quintic", pace_run, "cycle_height_range_mm", 2, "mm"),
        "trot_bounce": text("open-trot-quintic", trot, "cycle_height_range_mm", 2, "mm"),
    }
