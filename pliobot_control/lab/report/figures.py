"""The report's figures: a run's x-y path and yaw, like the paper's Figs. 26-35 (and 25).

plot_run(load_run("out/square-trot.mcap"), "square-trot", Path("out/square-trot.png"),
         load_scenario("square-trot"))
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pliobot_control.lab.metrics import foot_paths_leg_m
from pliobot_control.lab.run_data import RunData
from pliobot_control.scenario import Scenario, leg_kinematics

FOOT_CYCLES = 4
"""Gait cycles of leg 1's foot path drawn (the run's last ones): the paper's Fig. 25."""
MARGINS_2 = dict(left=0.075, right=0.985, bottom=0.15, top=0.9, wspace=0.28)
MARGINS_3 = dict(left=0.055, right=0.99, bottom=0.15, top=0.9, wspace=0.3)
"""Fixed subplot margins (fractions of the figure) for the two- and three-panel figures, where
tight_layout measured every tick label's extent (a third of a figure's drawing time)."""


def plot_run(run: RunData, name: str, path: Path, scenario: Scenario | None = None) -> None:
    """x-y path with heading arrows and yaw against time (with the setpoint), like Figs. 26-35;
    for an open-loop `scenario` with actuator states recorded, also leg 1's foot path in its leg
    frame over the last FOOT_CYCLES cycles (forward kinematics of the recorded actuators), like
    Fig. 25."""
    import matplotlib  # only the figures need it: loaded when the first one is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    feet = (
        scenario is not None
        and scenario.mission.mode == "open_loop"
        and len(run.actuator_position_m) > 0
    )
    fig, axes = plt.subplots(1, 3 if feet else 2, figsize=(13 if feet else 9, 3.4), dpi=80)
    ax_xy, ax_yaw = axes[0], axes[1]
    x_cm, y_cm = run.x_m * 100, run.y_m * 100
    ax_xy.plot(x_cm, y_cm, lw=1.2)
    if len(x_cm):
        idx = np.linspace(0, len(x_cm) - 1, 12).astype(int)
        span = max(np.ptp(x_cm), np.ptp(y_cm), 0.1)
        arrow = 0.08 * span  # heading arrows 8% of the path's extent, like the paper's red arrows
        ax_xy.quiver(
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
        ax_xy.plot(x_cm[0], y_cm[0], "ko", ms=4, label="start")
    if len(run.path_xy_m):
        p = np.asarray(run.path_xy_m) * 100
        ax_xy.plot(p[:, 0], p[:, 1], "k--", lw=0.8, label="path")
    ax_xy.set(xlabel="x (cm)", ylabel="y (cm)", title=f"{name}: path (REP 103, y left)")
    ax_xy.axis("equal")
    ax_xy.legend(fontsize=7, loc="best")
    ax_yaw.plot(run.t_s, np.degrees(np.unwrap(run.yaw_rad)), lw=1.2, label="yaw")
    if len(run.setpoint_t_s):
        ax_yaw.plot(
            run.setpoint_t_s,
            np.degrees(np.unwrap(run.yaw_setpoint_rad)),
            "k--",
            lw=0.8,
            label="setpoint",
        )
    ax_yaw.set(xlabel="t (s)", ylabel="yaw (deg, unwrapped)", title="yaw")
    ax_yaw.legend(fontsize=7)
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
