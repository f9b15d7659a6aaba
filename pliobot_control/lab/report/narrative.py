"""The report's prose: narrative.md's blocks, their placeholders filled from this run's figures.

    values = {**robot_figures(), **measured_figures(all_metrics, mirrors)}
    text = render("head", values)

`robot_figures` computes what the configured robot implies (the pace's tipping and hop,
pliobot_sim.model.pace; the body-on-two-legs modes; the sliding diagonal's eta,
pliobot_sim.model.turning) and reads the chosen parameters from config/; `measured_figures`
takes the rest from the judged runs (metrics.json's entries, by scenario) and the mirror runs
(`suite.mirror_run`). A figure the run does not have renders as "n/a".
"""

from __future__ import annotations

import math
import re
import string
from pathlib import Path

from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.model import pace, turning

from pliobot_control.controller import ControllerConfig
from pliobot_control.guidance import GuidanceConfig
from pliobot_control.lab.core_loop import simulator
from pliobot_control.lab.judge import BOUNDS
from pliobot_control.lab.report.rows import fmt
from pliobot_control.lab.report.suite import Mirror
from pliobot_control.scenario import load_scenario, track_and_wheelbase_m

TEMPLATE = Path(__file__).with_name("narrative.md")
_BLOCK = re.compile(r"^<!-- block: ([a-z_]+) -->\n", re.MULTILINE)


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


def robot_figures() -> dict:
    """What the configured robot and controller imply, computed: the pace closed form at the
    controller's period, the body's modes on two legs against the gait's excitation, eta, and
    the parameters chosen rather than sourced."""
    with simulator() as sim:
        body = pace.from_simulator(sim)
        k_x, k_z = sim.leg_foot_stiffness_n_per_m
        lm_m = sim.config.kinematics.geometry.crank_arm_length_m
    config = ControllerConfig.from_config()
    period = 1.0 / config.frequency_hz
    k, weight = body.leg_vertical_stiffness_n_per_m, body.mass_kg * body.gravity_m_s2
    delta = pace.free_side_drop_m(body, period / 2)
    energy = k * delta * delta                        # two legs, k delta^2 / 2 each
    overlap = load_scenario("straight-pace-overlap").controller_config().swing_fraction
    modes = [math.sqrt(2.0 * stiffness / body.mass_kg) / (2.0 * math.pi) for stiffness in (k_x, k_z)]
    ratios = [config.frequency_hz / modes[0], 2.0 * config.frequency_hz / modes[1]]
    track_m, wheelbase_m = track_and_wheelbase_m()
    heading_bound_deg = math.degrees(GuidanceConfig.from_config().max_heading_error_rad)
    p_only_deg = config.base_step_m / config.kp_m_per_deg     # |e| at which Kp e = S0
    clause = "heading_below" if heading_bound_deg < p_only_deg else "heading_above"
    return {
        "lm_mm": lm_m * 1e3, "fore_aft_hz": modes[0], "vertical_hz": modes[1],
        "stride_hz": config.frequency_hz, "support_hz": 2.0 * config.frequency_hz,
        "fore_aft_ratio": ratios[0], "vertical_ratio": ratios[1],
        "fore_aft_transmissibility": 1.0 / (ratios[0] ** 2 - 1.0),
        "vertical_transmissibility": 1.0 / (ratios[1] ** 2 - 1.0),
        "support_ms": period / 2 * 1e3, "period_ms": period * 1e3,
        "com_height_mm": body.com_height_m * 1e3, "half_track_mm": body.half_track_m * 1e3,
        "drop_mm": delta * 1e3, "lift_mm": config.lift_m * 1e3, "leg_stiffness_n_per_m": k,
        "push_weights": 2 * k * delta / weight, "stored_uj": energy * 1e6,
        "hop_mm": energy / weight * 1e3, "mass_g": body.mass_kg * 1e3,
        "sigma_star": pace.no_flight_swing_fraction(body, pace.paper_lift(config.trajectory),
                                                    config.lift_m, period),
        "overlap_swing": overlap, "overlap_double_support": 0.5 - overlap,
        "eta": turning.skid_efficiency(track_m, wheelbase_m), "track_mm": track_m * 1e3,
        "wheelbase_mm": wheelbase_m * 1e3, "steering_bound_s": BOUNDS["steering"].limit,
        "leg_damping_ratio": sim_defaults()["sim.leg_damping_ratio"],
        "heading_bound_deg": heading_bound_deg,
        "heading_bound_clause": render(clause, {"p_only_heading_deg": p_only_deg}),
    }


def measured_figures(all_metrics: dict, mirrors: dict[str, Mirror] | None = None) -> dict:
    """The narrative's figures from the judged runs (by scenario name) and the mirror runs."""
    def get(stem, key):
        return all_metrics.get(stem, {}).get(key)

    def over(prefix, key):
        return [v for stem, m in all_metrics.items() if stem.startswith(prefix)
                and (v := m.get(key)) is not None]

    def low(values):
        return min(values) if values else None

    def high(values):
        return max(values) if values else None

    def verdict(family, stem):
        if stem not in all_metrics or "duration_s" not in all_metrics[stem]:
            return None
        return "meets" if BOUNDS[family].met(get(stem, BOUNDS[family].key)) else "misses"

    opened = [m for stem, m in all_metrics.items() if stem.startswith("open-")]
    trot_turns = [stem for stem in all_metrics if stem.startswith("turn-") and
                  stem.endswith("-trot")]
    pace_turns = [stem for stem in ("turn-left", "turn-right", "turn-in-place")
                  if stem in all_metrics]
    drift = None
    if get("straight-pace-overlap", "end_offset_x_cm") is not None:
        drift = abs(math.degrees(math.atan2(get("straight-pace-overlap", "end_offset_y_cm"),
                                            get("straight-pace-overlap", "end_offset_x_cm"))))
    step_deg, rise_s = _slowest_step(all_metrics.get("steering-trot", {}))
    values = {
        "open_upright": sum(m.get("tipped_over_at_s") is None and "duration_s" in m
                            for m in opened),
        "open_runs": len(opened),
        "pace_tilt_lo": low(over("open-pace", "max_tilt_deg")),
        "pace_tilt_hi": high(over("open-pace", "max_tilt_deg")),
        "pace_kick_lo": low(over("open-pace", "stride_yaw_jitter_deg")),
        "pace_kick_hi": high(over("open-pace", "stride_yaw_jitter_deg")),
        "trot_kick_hi": high(over("open-trot", "stride_yaw_jitter_deg")),
        "trot_rate_lo": low(over("open-trot", "turning_rate_deg_per_s")),
        "trot_rate_hi": high(over("open-trot", "turning_rate_deg_per_s")),
        "overlap_airborne": high([m.get("support_airborne_fraction") for stem, m in
                                  all_metrics.items() if "pace-overlap" in stem
                                  and m.get("support_airborne_fraction") is not None]),
        "square_overlap_verdict": verdict("square", "square-pace-overlap"),
        "square_overlap_deg": get("square-pace-overlap", "max_steady_state_error_deg"),
        "straight_overlap_verdict": verdict("straight", "straight-pace-overlap"),
        "straight_overlap_cm": get("straight-pace-overlap", "max_lateral_deviation_cm"),
        "straight_overlap_yaw_deg": get("straight-pace-overlap", "step0_steady_state_max_error_deg"),
        "straight_overlap_drift_deg": drift,
        "path_overlap_cm": get("path-straight-pace-overlap", "cross_track_error_max_cm"),
        "overlap_rise_s": get("steering-pace-overlap", "max_rise_time_s"),
        "overlap_skid_rise_s": get("steering-pace-overlap-skid", "max_rise_time_s"),
        "trot_turn_lo": low([get(s, "turning_rate_ratio") for s in trot_turns
                             if get(s, "turning_rate_ratio") is not None]),
        "trot_turn_hi": high([get(s, "turning_rate_ratio") for s in trot_turns
                              if get(s, "turning_rate_ratio") is not None]),
        "trot_skid_lo": low([get(s, "skid_turning_rate_ratio") for s in trot_turns
                             if get(s, "skid_turning_rate_ratio") is not None]),
        "trot_skid_hi": high([get(s, "skid_turning_rate_ratio") for s in trot_turns
                              if get(s, "skid_turning_rate_ratio") is not None]),
        "pace_turn_lo": low([get(s, "turning_rate_ratio") for s in pace_turns
                             if get(s, "turning_rate_ratio") is not None]),
        "pace_turn_hi": high([get(s, "turning_rate_ratio") for s in pace_turns
                              if get(s, "turning_rate_ratio") is not None]),
        "trot_step_deg": step_deg, "trot_rise_s": rise_s,
        "trot_skid_rise_s": get("steering-trot-skid", "max_rise_time_s"),
        "path_gaits": _path_gaits(all_metrics),
    }
    for prefix, name in (("trot", "open-trot-quintic"), ("overlap", "straight-pace-overlap")):
        mirror = (mirrors or {}).get(name)
        values.update({f"{prefix}_mirror_m": mirror and mirror.position_error_m,
                       f"{prefix}_mirror_rad": mirror and mirror.yaw_error_rad,
                       f"{prefix}_mirror_s": mirror and mirror.duration_s,
                       f"{prefix}_mirror_sideways_mm": mirror and mirror.sideways_m * 1e3,
                       f"{prefix}_mirror_yaw_deg": mirror and math.degrees(
                           mirror.yaw_excursion_rad)})
    return values


def _slowest_step(summary: dict) -> tuple[float | None, float | None]:
    """(|step| in deg, rise time in s) of the step (a hold after the first) slowest into its
    band; (None, None) without steps or with one that never entered it."""
    count = int(summary.get("yaw_step_count") or 0)
    rises = [(summary.get(f"step{k}_rise_time_s"), summary.get(f"step{k}_step_deg"))
             for k in range(1, count + 1)]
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


def support_compared(all_metrics: dict) -> dict | None:
    """The open-loop quintic trot against the pace on the ground, None without both runs."""
    pace_run, trot = all_metrics.get("open-pace-quintic"), all_metrics.get("open-trot-quintic")
    if not pace_run or not trot or pace_run.get("support_airborne_fraction") is None or \
            trot.get("support_airborne_fraction") is None:
        return None
    return {"trot_airborne": trot["support_airborne_fraction"],
            "trot_one_foot": trot["support_one_foot_fraction"],
            "pace_airborne": pace_run["support_airborne_fraction"],
            "pace_one_foot": pace_run["support_one_foot_fraction"],
            "pace_bounce": fmt(pace_run.get("cycle_height_range_mm"), "mm"),
            "trot_bounce": fmt(trot.get("cycle_height_range_mm"), "mm")}
