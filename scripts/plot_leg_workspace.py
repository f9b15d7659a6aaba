#!/usr/bin/env python3
"""Draw the parallel leg, its reachable foot workspace within the actuator stroke limit and both
foot trajectories at S = 2 mm (like the paper's Figs. 15-19); writes docs/figures/leg_workspace.png.

Usage: .venv/bin/python scripts/plot_leg_workspace.py [output.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pliobot_control.trajectory import foot_offset  # noqa: E402
from pliobot_sim.model.kinematics import LegKinematics  # noqa: E402

STEP_M, LIFT_M, RETRACTION = 2e-3, 1e-3, 0.275  # docs/design.md section 5.5
MM = 1e3
LINKS = [
    ("O", "A1", "OA1 (l1)"),
    ("O", "A2", "OA2 (l4)"),
    ("A1", "D", "A1D (l2+l5)"),
    ("A2", "P", "A2P (l3)"),
    ("O", "F", "OF (lm)"),
    ("O", "H", "OH (lm)"),
    ("E", "F", "EF (ln)"),
    ("G", "H", "GH (ln)"),
]
COLORS = {
    "OA1": "tab:blue",
    "OA2": "tab:orange",
    "A1D": "tab:green",
    "A2P": "tab:red",
    "OF": "tab:blue",
    "OH": "tab:orange",
    "EF": "tab:purple",
    "GH": "tab:brown",
}


def draw_leg(ax, kin, p1, p2, alpha, label=False):
    j = kin.joint_positions(p1, p2)
    for a, b, name in LINKS:
        key = name.split()[0]
        ax.plot(
            [j[a][0] * MM, j[b][0] * MM],
            [j[a][1] * MM, j[b][1] * MM],
            "-",
            lw=2.2,
            color=COLORS[key],
            alpha=alpha,
            label=name if label else None,
            solid_capstyle="round",
        )
    hinges = np.array([j[n] for n in ("O", "A1", "A2", "P", "E", "F", "G", "H")]) * MM
    ax.plot(hinges[:, 0], hinges[:, 1], "o", ms=3.5, mfc="white", mec="k", alpha=alpha)
    ax.plot(j["D"][0] * MM, j["D"][1] * MM, "s", ms=4, color="k", alpha=alpha)
    if label:
        for n in ("O", "A1", "A2", "P", "D", "E", "F", "G", "H"):
            ax.annotate(n, j[n] * MM, xytext=(4, 3), textcoords="offset points", fontsize=7)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out = (
        Path(argv[0])
        if argv
        else Path(__file__).resolve().parents[1] / "docs" / "figures" / "leg_workspace.png"
    )
    kin = LegKinematics.from_config()
    lim = kin.stroke_limit_m
    x0, y0 = kin.neutral_foot_m
    phase = np.linspace(0.0, 1.0, 400)
    traj = {
        kind: foot_offset(phase, STEP_M, kind=kind, lift_m=LIFT_M, retraction_ratio=RETRACTION)
        for kind in ("quintic", "cycloid")
    }

    fig, (ax_leg, ax_ws) = plt.subplots(
        1, 2, figsize=(11, 5.6), gridspec_kw={"width_ratios": [1.0, 1.25]}
    )

    # Left: the leg at the neutral pose and at the trajectory's extremes.
    poses = [(0.0, 0.0)]
    for dx, dy in (
        (-STEP_M / 2 - RETRACTION * STEP_M, 0.0),
        (STEP_M / 2 + RETRACTION * STEP_M, 0.0),
        (0.0, LIFT_M),
    ):
        poses.append(tuple(kin.actuators_from_foot(x0 + dx, y0 + dy)))
    for i, (p1, p2) in enumerate(poses):
        draw_leg(ax_leg, kin, p1, p2, alpha=1.0 if i == 0 else 0.3, label=i == 0)
    for kind, style in (("quintic", "-"), ("cycloid", "--")):
        dx, dy = traj[kind]
        ax_leg.plot((x0 + dx) * MM, (y0 + dy) * MM, style, color="k", lw=1)
    ax_leg.axhline(0, color="0.8", lw=0.5)
    ax_leg.axvline(0, color="0.8", lw=0.5)
    ax_leg.set_aspect("equal")
    ax_leg.set_xlabel("x forward (mm)")
    ax_leg.set_ylabel("y up (mm)")
    ax_leg.set_title("Leg at neutral (solid) and at trajectory extremes")
    ax_leg.legend(fontsize=7, loc="lower right", ncol=1)
    ax_leg.set_ylim(-10.8, 3.0)

    # Right: reachable foot workspace for |P1|, |P2| <= stroke limit, and both trajectories.
    g = np.linspace(-lim, lim, 161)
    P1, P2 = np.meshgrid(g, g)
    foot = kin.foot_from_actuators(P1, P2)
    edge = np.concatenate(
        [
            np.stack([g, np.full_like(g, -lim)], 1),
            np.stack([np.full_like(g, lim), g], 1),
            np.stack([g[::-1], np.full_like(g, lim)], 1),
            np.stack([np.full_like(g, -lim), g[::-1]], 1),
        ]
    )
    boundary = kin.foot_from_actuators(edge[:, 0], edge[:, 1]) - kin.neutral_foot_m
    ax_ws.fill(
        boundary[:, 0] * MM,
        boundary[:, 1] * MM,
        color="tab:blue",
        alpha=0.12,
        label=f"reachable, |P1|, |P2| <= {lim * 1e6:.0f} um",
    )
    ax_ws.plot(boundary[:, 0] * MM, boundary[:, 1] * MM, color="tab:blue", lw=1)
    for k in range(0, 161, 20):  # iso-actuator lines
        ax_ws.plot(
            (foot[k, :, 0] - x0) * MM,
            (foot[k, :, 1] - y0) * MM,
            color="tab:blue",
            lw=0.3,
            alpha=0.5,
        )
        ax_ws.plot(
            (foot[:, k, 0] - x0) * MM,
            (foot[:, k, 1] - y0) * MM,
            color="tab:orange",
            lw=0.3,
            alpha=0.5,
        )
    for kind, style, color in (("quintic", "-", "tab:red"), ("cycloid", "--", "tab:green")):
        dx, dy = traj[kind]
        p = kin.actuators_from_foot(x0 + dx, y0 + dy)
        ax_ws.plot(
            dx * MM,
            dy * MM,
            style,
            color=color,
            lw=1.8,
            label=f"{kind}, S = 2 mm: max |P1| {np.max(np.abs(p[:, 0])) * 1e6:.0f} um, "
            f"|P2| {np.max(np.abs(p[:, 1])) * 1e6:.0f} um",
        )
    half = STEP_M / 2 + RETRACTION * STEP_M
    ax_ws.plot(
        np.array([-half, half, half, -half, -half]) * MM,
        np.array([0, 0, LIFT_M, LIFT_M, 0]) * MM,
        ":",
        color="k",
        lw=0.8,
        label="required box, |S| <= 2 mm",
    )
    jac = kin.jacobian(P1, P2)
    cond = np.linalg.cond(jac)
    ax_ws.set_title(
        f"Foot workspace about ({x0 * MM:.1f}, {y0 * MM:.1f}) mm; "
        f"cond(J) {cond.min():.2f}-{cond.max():.2f} over it"
    )
    ax_ws.set_xlabel("dx (mm)  [thin lines: constant P2 (blue), constant P1 (orange)]")
    ax_ws.set_ylabel("dy (mm)")
    ax_ws.set_aspect("equal")
    ax_ws.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)

    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} kB)")


if __name__ == "__main__":
    main()
