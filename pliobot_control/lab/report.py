"""`pliobot-report --out DIR`: run the paper's Section 3 suite, measure it from the recordings.

Each scenario runs through the real node graph (`pliobot-run NAME --record`) in its own process
and ROS domain, two at a time (this machine has two cores). Metrics come from the MCAP files
only (`pliobot_control.lab.recording`, `pliobot_control.lab.judge`), so they judge what the controller did, not what it believes.
Writes DIR/report.md (per scenario: metric, the paper's figure, ours, a verdict), DIR/metrics.json
and a PNG per scenario (x-y path with heading arrows, yaw against time) like Figs. 26-35.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from pliobot_control.lab import judge, metrics, recording, robustness
from pliobot_control.scenario import leg_kinematics, load_scenario

PAPER_SUITE = ("open-pace-quintic", "open-pace-cycloid", "open-trot-quintic",
               "open-trot-cycloid", "turn-left", "turn-right", "turn-in-place", "straight",
               "steering", "square", "circle")
TROT_SUITE = ("straight-trot", "steering-trot", "square-trot", "circle-trot", "turn-left-trot",
              "turn-right-trot", "turn-in-place-trot")
"""The closed-loop runs and the turns again in trot: our assumed robot rocks in the paper's pace gait (no double support) and is steadier in trot."""
BEYOND_SUITE = ("steering-trot-skid", "straight-pace-overlap", "steering-pace-overlap",
                "steering-pace-overlap-skid", "square-pace-overlap", "path-straight",
                "path-straight-pace-overlap", "path-square", "path-circle")
"""Beyond the paper: the skid-corrected allocation, pace with overlapping stances
(swing_fraction < 1/2, pliobot_sim.model.pace), and closing the loop on position."""
VARIANT_SUFFIXES = ("-trot", "-pace-overlap")
"""A scenario `<paper name><suffix>` is judged by the paper scenario's rows."""


def paper_family(stem: str) -> str:
    """The paper scenario a run repeats: 'steering-trot-skid' -> 'steering', 'square-pace-overlap'
    -> 'square', 'straight' -> 'straight'."""
    for suffix in VARIANT_SUFFIXES:
        if suffix in stem:
            return stem.split(suffix)[0]
    return stem


@dataclass(frozen=True)
class Row:
    """One line of the report: a metric, the paper's figure, and how ours is judged."""

    label: str
    key: str
    paper: str
    unit: str = ""
    verdict: Callable[[float, dict], str] | None = None


def _at_most(limit):
    return lambda v, _: "meets" if v is not None and abs(v) <= limit else "misses"


def _sign(expected):
    return lambda v, _: ("same direction" if v is not None and v * expected > 0
                         else "opposite direction")


def _info(v, _):
    return "in kind"


# Not in the paper: a trot's diagonal stance pair turns at L^2 / (L^2 + W^2) of Eq. 39 when its
# feet slide (pliobot_sim.model.turning.skid_efficiency); pace (a same-side pair) turns by dynamics only.
SKID_ROW = Row("rate / sliding diagonal", "skid_turning_rate_ratio",
               "not in the paper (trot: 1)", "")

# Fig. 25: what the actuators did to leg 1's foot, from the recorded actuator states.
FOOT_ROWS = (Row("leg 1 foot stroke (x range, FK of the recorded actuators)", "foot_stroke_mm",
                 "Fig. 25: S + 2 S1 quintic, S cycloid", "mm", _info),
             Row("stroke / commanded", "foot_stroke_ratio", "1", ""),
             Row("leg 1 foot lift (y range)", "foot_lift_mm", "Fig. 25: h = 1 mm", "mm", _info),
             Row("lift / commanded", "foot_lift_ratio", "1", ""))

ROWS: dict[str, list[Row]] = {
    **{name: [Row("max abs yaw", "max_abs_yaw_deg",
                  "within +-10 deg (Fig. 27)" if "trot" in name else
                  "quintic < cycloid (Fig. 26)", "deg",
                  _at_most(10.0) if "trot" in name else None),
              Row("steady yaw rate (a straight gait: 0)", "turning_rate_deg_per_s",
                  "not stated", "deg/s", _info),
              Row("yaw kick per stride (std of the cycle-to-cycle change)",
                  "stride_yaw_jitter_deg", "not stated", "deg", _info),
              Row("forward speed", "forward_speed_cm_per_s", "not stated", "cm/s", _info),
              Row("slip ratio 1 - v/(2S/T)", "slip_ratio", "not stated", "", _info),
              Row("end offset x, y", "end_offset_cm", "Figs. 26-27 (in kind)", "cm", _info),
              *FOOT_ROWS]
       for name in PAPER_SUITE[:4]},
    "turn-left": [Row("turning rate", "turning_rate_deg_per_s", "monotonic left turn (Fig. 28)",
                      "deg/s", _sign(+1)),
                  Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
                  SKID_ROW,
                  Row("turning radius", "turning_radius_cm", "Eq. 43", "cm"),
                  Row("radius / Eq. 43", "turning_radius_ratio", "1 (model)", "")],
    "turn-right": [Row("turning rate", "turning_rate_deg_per_s",
                       "monotonic right turn (Fig. 28)", "deg/s", _sign(-1)),
                   Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
                   SKID_ROW,
                   Row("turning radius", "turning_radius_cm", "Eq. 43", "cm"),
                   Row("radius / Eq. 43", "turning_radius_ratio", "1 (model)", "")],
    "turn-in-place": [Row("turning rate", "turning_rate_deg_per_s",
                          "rotates in place (Figs. 29-30)", "deg/s", _sign(-1)),
                      Row("rate / Eq. 39", "turning_rate_ratio", "1 (model)", ""),
                      SKID_ROW,
                      Row("end offset from start", "end_offset_cm", "little translation",
                          "cm", _info)],
    "straight": [Row("max lateral deviation", "max_lateral_deviation_cm",
                     "0.4 cm (Fig. 32)", "cm", _at_most(0.4)),
                 Row("forward speed", "forward_speed_cm_per_s", "not stated", "cm/s", _info)],
    "steering": [Row("worst rise time into band", "max_rise_time_s",
                     "each step within 0.2 s (Fig. 33)", "s", _at_most(0.2)),
                 Row("worst settling time", "max_settling_time_s", "then held", "s"),
                 Row("worst steady-state error", "max_steady_state_error_deg", "held", "deg"),
                 Row("steps never settled", "unsettled_step_count", "0", "",
                     lambda v, _: "meets" if v == 0 else "misses")],
    "square": [Row("worst steady-state yaw error", "max_steady_state_error_deg",
                   "<= 1.5 deg (Fig. 34)", "deg", _at_most(1.5)),
               Row("end offset x", "end_offset_x_cm", "4.21 cm", "cm", _info),
               Row("end offset y", "end_offset_y_cm", "0.06 cm", "cm", _info)],
    "circle": [Row("end offset x", "end_offset_x_cm", "0.2 cm (Fig. 35)", "cm", _info),
               Row("end offset y", "end_offset_y_cm", "0.2 cm", "cm", _info),
               Row("rms yaw tracking error", "rms_yaw_tracking_error_deg", "not stated", "deg"),
               Row("turning radius", "turning_radius_cm", "v / omega_ref", "cm")],
    "path-straight": [Row("max cross-track error", "cross_track_error_max_cm",
                          "yaw-only straight line: 0.4 cm (Fig. 32)", "cm", _at_most(0.4)),
                      Row("rms cross-track error", "cross_track_error_rms_cm", "-", "cm"),
                      Row("final position error", "final_position_error_cm", "-", "cm"),
                      Row("time to complete", "time_to_complete_s", "-", "s")],
    "path-square": [Row("final position error", "final_position_error_cm",
                        "yaw-only square: 4.21 cm; issue 7 bound 0.5 cm", "cm", _at_most(0.5)),
                    Row("max cross-track error", "cross_track_error_max_cm", "-", "cm"),
                    Row("rms cross-track error", "cross_track_error_rms_cm", "-", "cm"),
                    Row("time to complete", "time_to_complete_s", "-", "s")],
    "path-circle": [Row("final position error", "final_position_error_cm",
                        "yaw-only circle: 0.2/0.2 cm; issue 7 bound 0.2 cm", "cm",
                        _at_most(0.2)),
                    Row("max cross-track error", "cross_track_error_max_cm", "-", "cm"),
                    Row("rms cross-track error", "cross_track_error_rms_cm", "-", "cm"),
                    Row("time to complete", "time_to_complete_s", "-", "s")],
}


def run_suite(names, out_dir: Path, jobs: int = 2, progress=print,
              duration_s: float | None = None) -> dict[str, dict]:
    """Run each scenario as `pliobot-run NAME --record DIR/NAME.mcap`, `jobs` at a time;
    the results in the order of `names`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    base_domain = int(os.environ.get("ROS_DOMAIN_ID", "10"))
    pending = list(enumerate(names))
    running: dict[str, tuple[subprocess.Popen, float, Path]] = {}
    results: dict[str, dict] = {}
    while pending or running:
        while pending and len(running) < jobs:
            index, name = pending.pop(0)
            env = dict(os.environ, ROS_DOMAIN_ID=str((base_domain + 1 + index) % 100 + 1),
                       ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
            source = Path(name)
            if duration_s is not None:  # a shortened copy, for tests
                source = _shortened(name, duration_s, out_dir)
            record = out_dir / f"{Path(name).stem}.mcap"
            log = (out_dir / f"{Path(name).stem}.log").open("w")
            cmd = [sys.executable, "-m", "pliobot_control.lab.graph", str(source), "--record",
                   str(record)]
            running[name] = (subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT),
                             time.monotonic(), record)
        for name, (proc, start, record) in list(running.items()):
            if proc.poll() is None:
                continue
            del running[name]
            wall = time.monotonic() - start
            results[name] = {"returncode": proc.returncode, "wall_s": wall, "record": str(record)}
            if progress:
                status = "ok" if proc.returncode == 0 else f"FAILED ({proc.returncode})"
                progress(f"[report] {Path(name).stem:18s} {status:12s} {wall:7.1f} s wall")
        time.sleep(0.2)
    return {name: results[name] for name in names}   # suite order, not completion order


def _shortened(name: str, duration_s: float, out_dir: Path) -> Path:
    import yaml

    from pliobot_control.scenario import resolve
    document = yaml.safe_load(resolve(name).read_text())
    document["duration_s"] = duration_s
    path = out_dir / f"{Path(name).stem}.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def _fmt(value, unit="") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    text = f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return f"{text} {unit}".strip()


FOOT_CYCLES = 4
"""Gait cycles of leg 1's foot path drawn (the run's last ones): the paper's Fig. 25."""


def plot_run(run: metrics.RunData, name: str, path: Path, scenario=None) -> None:
    """x-y path with heading arrows and yaw against time (with the setpoint), like Figs. 26-35;
    for an open-loop `scenario` with actuator states recorded, also leg 1's foot path in its leg
    frame over the last FOOT_CYCLES cycles (forward kinematics of the recorded actuators), like
    Fig. 25."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    feet = scenario is not None and scenario.mission.mode == "open_loop" and \
        len(run.actuator_position_m) > 0
    fig, axes = plt.subplots(1, 3 if feet else 2, figsize=(13 if feet else 9, 3.4), dpi=80)
    ax_xy, ax_yaw = axes[0], axes[1]
    x_cm, y_cm = run.x_m * 100, run.y_m * 100
    ax_xy.plot(x_cm, y_cm, lw=1.2)
    if len(x_cm):
        idx = np.linspace(0, len(x_cm) - 1, 12).astype(int)
        span = max(np.ptp(x_cm), np.ptp(y_cm), 0.1)
        arrow = 0.08 * span  # heading arrows 8% of the path's extent, like the paper's red arrows
        ax_xy.quiver(x_cm[idx], y_cm[idx], arrow * np.cos(run.yaw_rad[idx]),
                     arrow * np.sin(run.yaw_rad[idx]), color="tab:red", angles="xy",
                     scale_units="xy", scale=1.0, width=0.006)
        ax_xy.plot(x_cm[0], y_cm[0], "ko", ms=4, label="start")
    if len(run.path_xy_m):
        p = np.asarray(run.path_xy_m) * 100
        ax_xy.plot(p[:, 0], p[:, 1], "k--", lw=0.8, label="path")
    ax_xy.set(xlabel="x (cm)", ylabel="y (cm)", title=f"{name}: path (REP 103, y left)")
    ax_xy.axis("equal")
    ax_xy.legend(fontsize=7, loc="best")
    ax_yaw.plot(run.t_s, np.degrees(np.unwrap(run.yaw_rad)), lw=1.2, label="yaw")
    if len(run.setpoint_t_s):
        ax_yaw.plot(run.setpoint_t_s, np.degrees(np.unwrap(run.yaw_setpoint_rad)), "k--",
                    lw=0.8, label="setpoint")
    ax_yaw.set(xlabel="t (s)", ylabel="yaw (deg, unwrapped)", title="yaw")
    ax_yaw.legend(fontsize=7)
    if feet:
        config = scenario.controller_config()
        last = run.states_t_s >= run.states_t_s[-1] - FOOT_CYCLES / config.frequency_hz
        foot = metrics.foot_paths_leg_m(run.actuator_position_m[last],
                                        leg_kinematics(scenario.sim))[:, 0] * 1e3
        axes[2].plot(foot[:, 0], foot[:, 1], lw=1.0)
        axes[2].set(xlabel="foot x in leg frame (mm)", ylabel="foot y (mm)",
                    title=f"leg 1 foot, last {FOOT_CYCLES} cycles (recorded, FK)")
        axes[2].axis("equal")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _measure(job) -> dict:
    """Load one recording, judge it against its scenario and draw its figure; the summary."""
    name, record, figure = job
    scenario = load_scenario(name)
    run = recording.load_run(record)
    plot_run(run, Path(name).stem, Path(figure), scenario)
    return judge.summarize(run, scenario)


def write_report(results: dict[str, dict], out_dir: Path, suite_wall_s: float,
                 robustness_runs=None, jobs: int = 2) -> dict:
    """Metrics from each recording, figures, DIR/report.md and DIR/metrics.json; with
    `robustness_runs` (pliobot_control.lab.robustness.study), a section on their spread. The
    recordings are read, judged and drawn `jobs` at a time."""
    import multiprocessing

    recorded = [name for name, result in results.items()
                if result["returncode"] == 0 and Path(result["record"]).is_file()]
    work = [(name, results[name]["record"], str(out_dir / f"{Path(name).stem}.png"))
            for name in recorded]
    if jobs > 1 and len(work) > 1:
        with multiprocessing.Pool(min(jobs, len(work))) as pool:
            summaries = dict(zip(recorded, pool.map(_measure, work)))
    else:
        summaries = {name: _measure(job) for name, job in zip(recorded, work)}
    all_metrics: dict[str, dict] = {}
    lines = ["# PLioBot: the paper's Section 3, reproduced through the node graph", "",
             "Generated by `pliobot-report` from the MCAP recordings of the runs. Our robot's "
             "leg geometry, body and foot are assumptions (see the provenance comments in "
             "`config/`), so figures compare in kind and order of magnitude; verdicts judge "
             "the paper's stated bounds.", "",
             "What differs from the paper, and why (read before the tables):", "",
             "- **Our legs' transmission was chosen from the gait, after the first reports "
             "failed**: the piezo's series spring seen through the legs' 1/lm transmission sets "
             "the body-on-two-legs modes. With lm = 0.8 mm (the stiffest legs the stroke allows) "
             "they were 46 Hz fore-aft and 77 Hz vertical, on the 40 Hz strides and the 80 Hz "
             "alternation of support: trot bounced chaotically and pace tipped over within "
             "0.2 s. lm = 0.4 mm (config/leg.yaml) puts them at 23 / 38 Hz, below the "
             "excitation by sqrt(3) and 2.1 (vibration isolation: an undamped transmissibility "
             "of 0.5 at sqrt(3)); both gaits now walk upright. Said plainly: 0.4 mm was found by "
             "a sweep (0.4-0.53 mm, then 0.3-0.8 mm in the sensitivity study) after the bounds "
             "failed, as the lm that walked best; the isolation rule is why, not how, it was "
             "found.",
             *pace_bullets(),
             "- **Steering with the paper's gains is slower than the paper's, and why**: Eq. 39 "
             "is the kinematics of wheels that cannot slide sideways; our legs move their feet "
             "only fore-aft, so a turn must slide the stance feet. A trot stands on a diagonal "
             "pair; sliding under Coulomb friction, its force and moment balance give omega = "
             "(v_r - v_l) L / (L^2 + W^2) (`pliobot_sim.model.turning.skid_efficiency`, W the "
             "wheelbase): 0.434 of Eq. 39 for our 14 mm track and 16 mm wheelbase. The simulated "
             "trot turns reach 0.37-0.41 of Eq. 39 (rows 'rate / sliding diagonal'), and less "
             "at small step differences, where the feet stick. With the paper's steering gains "
             "our loop gain Kp eta is so 0.43 of the paper's model's, and a 30 deg step takes "
             "0.36 s into its band. **steering-trot-skid** (beyond the paper) divides Eq. 48's u "
             "by eta, computed from the geometry, not tuned: the same loop gain as the paper's "
             "model, and each step within 0.2 s. A pace stands on one side's pair, which cannot "
             "yaw the body by sliding at all (the same balance gives omega = 0): pace turns only "
             "through its dynamics, while the rocking lands the free side early and both sides "
             "touch, and through the inertia of each side's push (0.25-0.33 of Eq. 39 here), so "
             "eta does not carry over to it. Nor does another body rescue the pace rows: track "
             "14-26 mm x centre of mass raised 0-10 mm (test/studies/bench_pace_geometry.py) "
             "meets straight in 1 of 27 runs, steering in none, square in all 3 starts only "
             "with a 26 mm track and a raised centre of mass.",
             "- **Open-loop trot is periodic but turns slowly** (row 'steady yaw rate'): the "
             "model is exactly mirror-symmetric (test_sim_walking), but the periodic gait it "
             "settles into need not be; which pair swings first sets the sense of the turn, and "
             "its rate depends on the assumptions (with a 20 mm track +5.8 deg/s, at lm = 0.5 mm "
             "-55 deg/s: the sensitivity study's large open-loop yaws are such steady turns).",
             "- **Two more parameters are chosen, not sourced**: the legs' structural damping "
             "ratio `sim.leg_damping_ratio` = 0.2 (config/sim.yaml) is the smallest of the study "
             "(0, 0.05, 0.1, 0.2) at which trot and both open-loop paces stay upright from three "
             "starts. The path guidance's heading-error bound `guidance.max_heading_error_rad` "
             "= 6 deg (config/guidance.yaml, beyond the paper) is below S0 / Kp = 6.7 deg, so the "
             "P term alone never drives the inner side backwards at a corner. "
             "Nothing else was tuned to hit a number.",
             "- **How the bounds depend on the assumptions**: [sensitivity.md](sensitivity.md) "
             "(test/studies/bench_sensitivity.py) changes one assumed parameter at a time "
             "(lm, leg damping, rigid legs as in the paper's Adams model, stick-anchor "
             "stiffness, wheelbase, centre-of-mass height, track width) and reruns the bounded "
             "scenarios from three starts.",
             "- The path-following runs (beyond the paper) use trot.", "",
             f"Suite wall time: {suite_wall_s:.0f} s for {len(results)} scenarios "
             "(two at a time)" + (f", and {len(robustness_runs)} perturbed core runs "
                                  "(last section)" if robustness_runs else "") + ".", ""]
    for name, result in results.items():
        stem = Path(name).stem
        scenario = load_scenario(name)
        entry = {"returncode": result["returncode"], "wall_s": result["wall_s"]}
        lines += [f"## {stem}", "", f"{scenario.description}", ""]
        if name not in summaries:
            lines += [f"Run FAILED (exit {result['returncode']}); see {stem}.log.", ""]
            all_metrics[stem] = entry
            continue
        summary = summaries[name]
        entry.update(summary)
        all_metrics[stem] = entry
        lines += ["| metric | paper | ours | verdict |", "|---|---|---|---|"]
        tipped = summary.get("tipped_over_at_s")
        lines.append("| stays upright (tilt < 60 deg) | walks | " + (
            f"tipped over at {tipped:.2f} s | misses |" if tipped is not None else
            f"upright, max tilt {summary.get('max_tilt_deg', 0.0):.1f} deg | meets |"))
        for row in ROWS.get(stem) or ROWS.get(paper_family(stem), []):
            value = summary.get(row.key)
            verdict = row.verdict(value, summary) if row.verdict else ""
            lines.append(f"| {row.label} | {row.paper} | {_fmt(value, row.unit)} | {verdict} |")
        lines += ["", f"![{stem}]({stem}.png)", ""]
    lines += support_section(all_metrics)
    pace = [all_metrics.get(f"open-pace-{k}", {}).get("max_abs_yaw_deg") for k in
            ("quintic", "cycloid")]
    if all(v is not None for v in pace):
        verdict = "meets" if pace[0] < pace[1] else "misses"
        lines += ["## Pace: quintic against cycloid", "",
                  f"Paper (Fig. 26): the quintic trajectory's max |yaw| is below the cycloid's. "
                  f"Ours: quintic {pace[0]:.2f} deg, cycloid {pace[1]:.2f} deg: {verdict}."]
        below, starts = robustness.pace_pairs(robustness_runs or [])
        if starts:
            lines.append(f"Over the {starts} perturbed starts of the last section the quintic's is "
                         f"below the cycloid's in {below} of {starts}.")
        lines.append("")
    if robustness_runs:
        lines += ["## How much of this is luck", ""] + robustness.markdown(robustness_runs) + [
            "", "The starts differ by at most 0.57 deg of yaw: a figure whose range over them "
            "is wide is chaotic, and one run's value of it is luck; a narrow range is the "
            "robot's own figure.", ""]
    (out_dir / "report.md").write_text("\n".join(lines))
    (out_dir / "metrics.json").write_text(json.dumps(all_metrics, indent=1, sort_keys=True,
                                                     allow_nan=False, default=str))
    return all_metrics


def pace_bullets() -> tuple[str, str]:
    """The report's two paragraphs on pace, 'Pace rocks' and the overlapping stances, their
    figures computed by pliobot_sim.model.pace for config/body.yaml's robot at the paper's 40 Hz."""
    from pliobot_sim.model import pace

    from pliobot_control.controller import ControllerConfig
    from pliobot_control.lab.core_loop import simulator

    with simulator() as sim:
        body = pace.from_simulator(sim)
    period = 1.0 / ControllerConfig.from_config().frequency_hz          # the paper's 40 Hz
    used = load_scenario("straight-pace-overlap").controller_config().swing_fraction
    k, weight = body.leg_vertical_stiffness_n_per_m, body.mass_kg * body.gravity_m_s2
    delta = pace.free_side_drop_m(body, period / 2)
    energy = k * delta * delta                        # two legs, k delta^2 / 2 each
    sigma = pace.no_flight_swing_fraction(body, period)
    rocks = ("- **Pace rocks and hops**: the paper's trajectories have no double support (swing "
             "[0, T/2], stance [T/2, T]), so in pace the robot stands on one side's two feet "
             f"for {period / 2 * 1e3:.1f} ms with its centre of mass "
             f"{body.com_height_m * 1e3:.1f} mm high and {body.half_track_m * 1e3:.0f} mm "
             "beside that line. It tips about the line (`pliobot_sim.model.pace`: alpha = m g d / "
             "(I_xx + m (d^2 + z^2))), and in the half cycle the free side falls delta = d "
             f"alpha (T/2)^2 = {delta * 1e3:.2f} mm of the 1 mm lift: it lands that much early. "
             "The rest of its downstroke is position-driven: it presses the landing pair's legs "
             f"({k:.0f} N/m each at the foot) in by up to delta, 2 k delta = "
             f"{2 * k * delta / weight:.1f} times the weight, storing 2 k delta^2 / 2 = "
             f"{energy * 1e6:.1f} uJ, the energy of a {energy / weight * 1e3:.2f} mm hop of the "
             f"{body.mass_kg * 1e3:.2f} g robot, and the body is thrown up: it rocks (up to "
             "14-18 deg of tilt), hops from side to side (measured in the section 'How the "
             "robot stands') and yaws with it. The row 'yaw kick per stride' of the open-loop "
             "runs measures the heading's random change from one cycle to the next: degrees in "
             "pace, nil in trot (whose gait is periodic), a disturbance every 25 ms that the "
             "paper's yaw loop, acting through whole strides, cannot reject; so our pace walks "
             "but steers poorly. The paper's closed-loop runs are pace; we run them as the "
             "paper does and again in **trot** (`*-trot`), where our robot is steadier.")
    overlap = ("- **Pace with overlapping stances (beyond the paper)**: in a swing of sigma T the "
               "free side falls d alpha (sigma T)^2, so the largest sigma that keeps the landing "
               f"legs' push 2 k delta within the weight is sigma* = {sigma:.2f} for our body "
               "(`pliobot_sim.model.pace.no_flight_swing_fraction`), and the simulated pace stops "
               "hopping between sigma* and 1.15 sigma* (test_pace). "
               "`*-pace-overlap` run the paper's closed-loop pace scenarios with swing_fraction "
               f"{used:g} (four feet down for {0.5 - used:g} T at each exchange, the trajectory's "
               "shape otherwise the paper's): no tick in the air, and their figures no longer depend on the "
               "start (last section). The square then meets its bound in pace. The straight "
               "line does not: with the yaw held within 0.1 deg the body walks about 0.9 deg "
               "off its heading, a steady sideways slip that a yaw loop cannot see (the path "
               "runs close the loop on position: path-straight-pace-overlap). Its sign is set by which side steps first: "
               "started half a period later, the run is the exact mirror image (test_pace), so "
               "the robot keeps a memory of its start that the mirror-symmetric body and gait "
               "do not have. Steering takes as long as the trot's with the paper's allocation, "
               "for the reason below, and meets its bound with the same correction "
               "(steering-pace-overlap-skid: four feet sliding turn at the diagonal pair's eta).")
    return rocks, overlap


SUPPORT_KEYS = ("support_airborne_fraction", "support_one_foot_fraction",
                "support_two_feet_fraction", "support_three_or_four_feet_fraction")


def support_section(all_metrics: dict) -> list[str]:
    """How each run stood on the ground (/pliobot/foot_contacts, after the transient): the
    share of ticks in the air, on one foot, on two, on three or four. Not in the paper, which
    plans two feet down at every instant; the measurement behind 'Pace rocks and hops'."""
    stood = {name: m for name, m in all_metrics.items() if m.get(SUPPORT_KEYS[0]) is not None}
    if not stood:
        return []
    lines = ["## How the robot stands (not in the paper)", "",
             "Share of the ticks after the transient on which 0, 1, 2 and 3-4 feet touch the "
             "ground (normal force > 0, /pliobot/foot_contacts). The paper's trajectories plan "
             "two feet down at every instant (trot: a diagonal pair, pace: one side's), with "
             "brief exchanges on four. A path run stands still on four feet once it has "
             "arrived.", "",
             "| run | gait | in the air | one foot | two feet | three or four | body height "
             "range per cycle (median) |", "|---|---|---|---|---|---|---|"]
    for name, m in stood.items():
        gait = load_scenario(name).controller_config().gait
        lines.append(f"| {name} | {gait} | " + " | ".join(f"{m[k]:.2f}" for k in SUPPORT_KEYS)
                     + f" | {_fmt(m.get('cycle_height_range_mm'), 'mm')} |")
    pace, trot = stood.get("open-pace-quintic"), stood.get("open-trot-quintic")
    if pace and trot:
        lines += ["", f"Open loop, quintic: the trot is in the air on "
                  f"{trot[SUPPORT_KEYS[0]]:.2f} of its ticks and on one foot on "
                  f"{trot[SUPPORT_KEYS[1]]:.2f}; the pace is in the air on "
                  f"{pace[SUPPORT_KEYS[0]]:.2f} and on one foot on "
                  f"{pace[SUPPORT_KEYS[1]]:.2f}, and its body rises and falls "
                  f"{_fmt(pace.get('cycle_height_range_mm'), 'mm')} a cycle (trot "
                  f"{_fmt(trot.get('cycle_height_range_mm'), 'mm')}): it hops from side to "
                  f"side, and where and how it lands sets its heading. That is the yaw kick per "
                  f"stride of its rows."]
    return lines + [""]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="pliobot-report", description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--scenarios", nargs="*", default=None,
                        help="names or paths (default: the paper's suite and the path runs)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--duration-s", type=float, default=None,
                        help="shorten every scenario to this sim time (quick checks)")
    parser.add_argument("--keep-recordings", action="store_true")
    parser.add_argument("--no-robustness", action="store_true",
                        help="skip the start-perturbation study (pliobot_control.lab.robustness)")
    args = parser.parse_args(argv)
    names = args.scenarios or list(PAPER_SUITE + TROT_SUITE + BEYOND_SUITE)
    start = time.monotonic()
    results = run_suite(names, args.out, args.jobs, duration_s=args.duration_s)
    runs = None
    if not args.no_robustness and args.scenarios is None and args.duration_s is None:
        print("[report] robustness: the bounded runs again from perturbed starts (cores only)")
        runs = robustness.study(processes=args.jobs)
    wall = time.monotonic() - start
    write_report(results, args.out, wall, runs, jobs=args.jobs)
    if not args.keep_recordings:
        for result in results.values():
            Path(result["record"]).unlink(missing_ok=True)
    print(f"[report] wrote {args.out / 'report.md'} and {args.out / 'metrics.json'} "
          f"({wall:.0f} s)")
    return 0 if all(r["returncode"] == 0 for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
