"""The report's figures: a run's x-y path and yaw, like the paper's Figs. 26-35 (and 25); and
the figure of any recording (pliobot-plot): path, yaw and the feet's contacts (a gait diagram).

plot_run(load_run("out/square-trot.mcap"), "square-trot", Path("out/square-trot.png"),
         load_scenario("square-trot"))
save_figure(recording_figure(load_run("out/square-trot.mcap"), "square-trot"), Path("f.png"))
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pliobot_control.lab.gait_metrics import runs_of
from pliobot_control.lab.metrics import feet_touching, foot_paths_leg_m
from pliobot_control.lab.run_data import RunData
from pliobot_control.scenario import Scenario, leg_kinematics
from pliobot_msgs_py.names import FOOT_NAMES

FOOT_CYCLES = 4
"""Gait cycles of leg 1's foot path drawn (the run's last ones): the paper's Fig. 25; and of the
feet's contacts in a recording's figure."""
LEG_PLACES = ("FR", "RR", "FL", "RL")
"""Where each foot's leg sits: 1 front-right, 2 rear-right, 3 front-left, 4 rear-left
(pliobot_msgs_py.names, docs/design.md section 3)."""
MARGINS_2 = dict(left=0.075, right=0.985, bottom=0.15, top=0.9, wspace=0.28)
MARGINS_3 = dict(left=0.055, right=0.99, bottom=0.15, top=0.9, wspace=0.3)
"""Fixed subplot margins (fractions of the figure) for the two- and three-panel figures, where
tight_layout measured every tick label's extent (a third of a figure's drawing time)."""


def _pyplot():
    """matplotlib.pyplot on the Agg backend, loaded when the first figure is drawn (only the
    figures need it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_path(ax, run: RunData, name: str) -> None:
    """The x-y path (cm) with heading arrows and the start, and the recorded path if any."""
    x_cm, y_cm = run.x_m * 100, run.y_m * 100
    ax.plot(x_cm, y_cm, lw=1.2)
    if len(x_cm):
        idx = np.linspace(0, len(x_cm) - 1, 12).astype(int)
        span = max(np.ptp(x_cm), np.ptp(y_cm), 0.1)
        arrow = 0.08 * span  # heading arrows 8% of the path's extent, like the paper's red arrows
        ax.quiver(
            x_cm[idx],
            y_cm[idx],
            arrow * np.cos(run.yaw_rad[idx]),
            arrow * np.sin(run.yaw_rad[idx]),
            color="tab:red",
            angles="xy",
            scale_units="xy",
            scale=1.0,
            width=0.006,
        )
        ax.plot(x_cm[0], y_cm[0], "ko", ms=4, label="start")
    if len(run.path_xy_m):
        p = np.asarray(run.path_xy_m) * 100
        ax.plot(p[:, 0], p[:, 1], "k--", lw=0.8, label="path")
    ax.set(xlabel="x (cm)", ylabel="y (cm)", title=f"{name}: path (REP 103, y left)")
    ax.axis("equal")
    ax.legend(fontsize=7, loc="best")


def draw_yaw(ax, run: RunData) -> None:
    """Yaw (deg, unwrapped) against sim time, with the recorded setpoint if any."""
    ax.plot(run.t_s, np.degrees(np.unwrap(run.yaw_rad)), lw=1.2, label="yaw")
    if len(run.setpoint_t_s):
        ax.plot(
            run.setpoint_t_s,
            np.degrees(np.unwrap(run.yaw_setpoint_rad)),
            "k--",
            lw=0.8,
            label="setpoint",
        )
    ax.set(xlabel="t (s)", ylabel="yaw (deg, unwrapped)", title="yaw")
    ax.legend(fontsize=7)


def draw_contacts(ax, run: RunData, window_s: float | None = None) -> None:
    """The gait diagram: a bar for each stretch a foot touches the ground (metrics.feet_touching),
    one row per foot, against sim time, over the run's last `window_s` (None: all of it); each
    bar lasts to the next sample."""
    t = np.asarray(run.contacts_t_s, dtype=float)
    touching = feet_touching(run.foot_normal_force_n).reshape(len(t), len(FOOT_NAMES))
    if len(t) and window_s is not None:
        keep = t >= t[-1] - window_s
        t, touching = t[keep], touching[keep]
    ends = np.append(t[1:], t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.0)) if len(t) else t
    for foot in range(len(FOOT_NAMES)):
        spans = [(t[i], ends[j - 1] - t[i]) for i, j in runs_of(touching[:, foot])]
        ax.broken_barh(spans, (foot + 1 - 0.35, 0.7), color="tab:green")
    ax.set_yticks(
        range(1, len(FOOT_NAMES) + 1),
        [f"leg {k + 1} {LEG_PLACES[k]}" for k in range(len(FOOT_NAMES))],
    )
    ax.set_ylim(0.4, len(FOOT_NAMES) + 0.6)
    ax.invert_yaxis()
    if len(t):
        ax.set_xlim(t[0], ends[-1])
    span = "" if window_s is None else f", last {window_s:.3g} s"
    ax.set(xlabel="t (s)", title=f"foot contacts (normal force > 0){span}")


def plot_run(run: RunData, name: str, path: Path, scenario: Scenario | None = None) -> None:
    """x-y path with heading arrows and yaw against time (with the setpoint), like Figs. 26-35;
    for an open-loop `scenario` with actuator states recorded, also leg 1's foot path in its leg
    frame over the last FOOT_CYCLES cycles (forward kinematics of the recorded actuators), like
    Fig. 25."""
    plt = _pyplot()
    feet = (
        scenario is not None
        and scenario.mission.mode == "open_loop"
        and len(run.actuator_position_m) > 0
    )
    fig, axes = plt.subplots(1, 3 if feet else 2, figsize=(13 if feet else 9, 3.4), dpi=80)
    draw_path(axes[0], run, name)
    draw_yaw(axes[1], run)
    if feet:
        config = scenario.controller_config()
        last = run.states_t_s >= run.states_t_s[-1] - FOOT_CYCLES / config.frequency_hz
        foot = (
            foot_paths_leg_m(run.actuator_position_m[last], leg_kinematics(scenario.sim))[:, 0]
            * 1e3
        )
        axes[2].plot(foot[:, 0], foot[:, 1], lw=1.0)
        axes[2].set(
            xlabel="foot x in leg frame (mm)",
            ylabel="foot y (mm)",
            title=f"leg 1 foot, last {FOOT_CYCLES} cycles (recorded, FK)",
        )
        axes[2].axis("equal")
    fig.subplots_adjust(**(MARGINS_3 if feet else MARGINS_2))
    fig.savefig(path)
    plt.close(fig)


def recording_figure(run: RunData, name: str, scenario: Scenario | None = None):
    """The figure of any recording (pliobot-plot): the path and the yaw against its setpoint as
    `plot_run` draws them, and the gait diagram (`draw_contacts`: with `scenario`, over the last
    FOOT_CYCLES gait cycles, else the whole run; empty without foot contacts recorded). Returns
    the matplotlib Figure, its axes in that order; the caller saves and closes it
    (`save_figure`)."""
    fig, axes = _pyplot().subplots(1, 3, figsize=(13, 3.4), dpi=80)
    draw_path(axes[0], run, name)
    draw_yaw(axes[1], run)
    window_s = None
    if scenario is not None:
        window_s = FOOT_CYCLES / scenario.controller_config().frequency_hz
    draw_contacts(axes[2], run, window_s)
    fig.subplots_adjust(**MARGINS_3)
    return fig


def save_figure(fig, path: Path) -> None:
    """Write `fig` to `path` (the format from its suffix) and free it."""
    try:
        fig.savefig(path)
    finally:
        _pyplot().close(fig)
