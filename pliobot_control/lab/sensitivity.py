"""How the paper's bounds depend on our assumed robot: one assumed parameter changed at a time.

The bounds depend on parameters the paper does not give (config/ provenance comments). This
changes one assumed parameter at a time, over a physically credible range (`robot_variants()`), and
reruns the bounded scenarios through the cores (pliobot_control.lab.robustness, bit for bit the
graph's runs) at three start yaws (0, +-3 mrad), so a bound met by luck shows as 1 of 3:

    runs = robustness.study(SCENARIOS, DEFAULT_YAW0_MRAD, variants=robot_variants(), executor=...)
    lines = table(runs, DEFAULT_YAW0_MRAD)

or `pliobot-study sensitivity [--scheduler ADDRESS]`, or test/studies/bench_sensitivity.py
(which writes docs/report/sensitivity.md). Columns of `table`: pace tip = time (s) the open-loop
pace (quintic / cycloid) first tilts past 60 deg; then per bounded figure (trot scenarios, the
paper's closed-loop runs in pace, then the same in pace with overlapping stances, beyond the
paper) its value at the first start and how many of the starts meet the bound; tipped = how
many of the trot and of the pace closed-loop runs tipped over (or diverged, or failed).
"""

from __future__ import annotations

from collections.abc import Sequence

from pliobot_control.lab import study_figures
from pliobot_control.lab.robustness import Run, Variant, crank_arm, feet_at_x


def robot_variants() -> tuple[Variant, ...]:
    """The study's robots: ours, then one assumed parameter changed at a time (the leg and body
    variants computed from config/ as it is when called)."""
    return (
        Variant(
            "default",
            (),
            "our robot: lm 0.4 mm, leg damping 0.2, stick 200 N/m, feet at "
            "x +-8 mm, centre of mass 10.4 mm high, track 14 mm",
        ),
        Variant(
            "lm 0.8 mm",
            crank_arm(0.8e-3),
            "the earlier default: feet 4x as stiff, body modes 46 / 77 Hz on the gait's 40 / 80 Hz",
        ),
        Variant("lm 0.5 mm", crank_arm(0.5e-3), "feet 1.56x as stiff; default 0.4 mm"),
        Variant("lm 0.3 mm", crank_arm(0.3e-3), "feet 0.56x as stiff"),
        Variant("leg damping 0.1", (("sim.leg_damping_ratio", 0.1),), "default 0.2"),
        Variant("leg damping 0.3", (("sim.leg_damping_ratio", 0.3),)),
        Variant(
            "rigid legs",
            (("sim.leg_compliance", "rigid"),),
            "the paper's Adams model: prismatic joints driven exactly",
        ),
        Variant("stick 50 N/m", (("sim.stick_stiffness_n_per_m", 50.0),), "default 200"),
        Variant("stick 800 N/m", (("sim.stick_stiffness_n_per_m", 800.0),)),
        Variant("feet x +-6 mm", feet_at_x(6.0e-3), "shorter wheelbase; default +-8 mm"),
        Variant("feet x +-12 mm", feet_at_x(12.0e-3)),
        Variant("CoM +5 mm", (("body.leg_mount_z_m", -5.0e-3),), "frame above the crank hinges"),
        Variant("track 20 mm", (("body.leg_mount_y_m", 10.0e-3),), "default 14 mm"),
    )


PACE = ("open-pace-quintic", "open-pace-cycloid")
BOUNDED = (
    "open-trot-quintic",
    "straight-trot",
    "steering-trot",
    "steering-trot-skid",
    "square-trot",
)
PACE_CLOSED = ("straight", "steering", "square")  # the paper's closed-loop runs, in pace
PACE_OVERLAP = ("straight-pace-overlap", "steering-pace-overlap-skid", "square-pace-overlap")
"""Beyond the paper: the same in pace with overlapping stances (swing_fraction 0.3)."""

SCENARIOS = PACE + BOUNDED + PACE_CLOSED + PACE_OVERLAP
DEFAULT_YAW0_MRAD = (0.0, 3.0, -3.0)


def table(
    runs: Sequence[Run], offsets: Sequence[float], variants: Sequence[Variant] | None = None
) -> list[str]:
    """The study as markdown: a row per variant (None: `robot_variants()`)."""
    variants = robot_variants() if variants is None else variants
    rows = [
        (name, row)
        for name in BOUNDED + PACE_CLOSED + PACE_OVERLAP
        for row in study_figures.judged(name)
        if row.bound
    ]
    head = ["variant", "pace tip, s (quintic / cycloid)"]
    head += [f"{name} {row.label.split(',')[0]} <= {row.bound:g}" for name, row in rows]
    head += ["trot / pace / pace-overlap closed-loop runs tipped", "note"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for variant in variants:
        mine = [r for r in runs if r.variant == variant.label]
        nominal = {r.scenario: r for r in mine if r.yaw0_mrad == offsets[0]}
        tips = []
        for name in PACE:
            run = nominal[name]
            t = run.summary.get("tipped_over_at_s")
            tips.append("failed" if run.error else "never" if t is None else f"{t:.2f}")
        cells = [variant.label, " / ".join(tips)]
        for name, row in rows:
            values = [r.summary.get(row.key) for r in mine if r.scenario == name]
            met = row.met(values)
            v0 = nominal[name].summary.get(row.key)
            cells.append(("n/a" if v0 is None else f"{v0:.3g}") + f" ({met}/{len(values)})")
        counts = []
        for group in (BOUNDED, PACE_CLOSED, PACE_OVERLAP):
            group_runs = [r for r in mine if r.scenario in group]
            counts.append(f"{sum(study_figures.tipped(r) for r in group_runs)}/{len(group_runs)}")
        cells += [" / ".join(counts), variant.note]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


__all__ = ["DEFAULT_YAW0_MRAD", "SCENARIOS", "robot_variants", "table"]
