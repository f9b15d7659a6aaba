#!/usr/bin/env python3
"""Foot tracking (like the paper's Fig. 25): the simulated foot path of leg 1 in its leg frame
against the commanded one, quintic and cycloid, open-loop pace at 40 Hz with S = 2 mm, 4 cycles
from the gait start (test_sim_walking.open_loop). Writes docs/figures/foot_tracking.png.

Run: .venv/bin/python scripts/plot_foot_tracking.py [output.png]
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from pliobot_control.lab.open_loop import foot_tracking

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    out = (
        pathlib.Path(sys.argv[1])
        if len(sys.argv) > 1
        else ROOT / "docs" / "figures" / "foot_tracking.png"
    )
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, trajectory in zip(axes, ("quintic", "cycloid")):
        sim_feet, cmd, rms, worst = foot_tracking(trajectory)
        ax.plot(
            cmd[:, 0, 0] * 1e3, cmd[:, 0, 1] * 1e3, "k--", lw=1.2, label="commanded (controller)"
        )
        ax.plot(
            sim_feet[:, 0, 0] * 1e3,
            sim_feet[:, 0, 1] * 1e3,
            "C1",
            lw=1.0,
            label="simulated (pybullet)",
        )
        ax.set_title(
            f"{trajectory}: RMS {rms * 1e6:.0f} um, max {worst * 1e6:.0f} um (all legs)", fontsize=9
        )
        ax.set_xlabel("foot x in leg frame (mm)")
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(cmd[:, 0, 0].min() * 1e3 - 0.3, cmd[:, 0, 0].max() * 1e3 + 0.3)
        ax.set_ylim(cmd[:, 0, 1].min() * 1e3 - 0.6, cmd[:, 0, 1].max() * 1e3 + 0.3)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("foot y in leg frame (mm)")
    axes[0].legend(fontsize=8, loc="lower center", ncol=2)
    fig.suptitle(
        "Leg 1 foot path, open-loop pace 40 Hz, S = 2 mm, 4 cycles (piezo-compliant legs)",
        fontsize=10,
    )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} kB)")


if __name__ == "__main__":
    main()
