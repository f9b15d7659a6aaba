"""A study's runs as figures: what the report holds each scenario to, and how a figure spreads.

`judged(name)` gives a scenario family's judged metrics (`Judged`: a judge.summarize key, its
label and the bound, the paper's where it gives one); `spread` takes one figure over the runs of
pliobot_control.lab.robustness (one scenario and variant) and says its min / median / max over
the perturbed starts, how many meet the bound, how many tipped over and whether the last-bit
probe reproduces it; `pace_pairs` is the paper's Fig. 26 claim as a count; `markdown` renders a
study as the report's table (test/studies/bench_robustness.py prints it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from pliobot_control.lab.judge import BOUNDS
from pliobot_control.lab.robustness import EXACT_RELATIVE, PROBE_MRAD, Run


@dataclasses.dataclass(frozen=True)
class Judged:
    key: str  # judge.summarize key
    label: str
    bound: float | None  # the paper's (or our) upper bound, if it gives one

    def met(self, values) -> int:
        """How many of `values` (None or NaN where undefined) meet the bound."""
        return sum(v <= self.bound for v in _finite(values))


def _bounded(family: str, label: str) -> Judged:
    bound = BOUNDS[family]
    return Judged(bound.key, label, bound.limit)


JUDGED = {  # per scenario family (name prefix): the metrics the report holds to bounds
    "straight": (_bounded("straight", "max lateral deviation, cm"),),
    "steering": (
        _bounded("steering", "worst rise time, s"),
        Judged("max_steady_state_error_deg", "worst steady-state error, deg", None),
    ),
    "square": (
        _bounded("square", "worst steady-state error, deg"),
        Judged("end_offset_cm", "end offset, cm", None),
    ),
    "circle": (_bounded("circle", "end offset, cm"),),
    "open-trot": (_bounded("open-trot", "max abs yaw, deg"),),
    "open-pace": (Judged("max_abs_yaw_deg", "max abs yaw, deg", None),),  # judged as a pair
    "path-straight": (_bounded("path-straight", "max cross-track, cm"),),
    "path-square": (
        _bounded("path-square", "end error, cm"),
        Judged("cross_track_error_max_cm", "max cross-track, cm", None),
    ),
    "path-circle": (
        _bounded("path-circle", "end error, cm"),
        Judged("cross_track_error_max_cm", "max cross-track, cm", None),
    ),
}


def judged(name: str) -> tuple[Judged, ...]:
    for family, rows in JUDGED.items():
        if name.startswith(family):
            return rows
    return (Judged("end_offset_cm", "end offset, cm", None),)


def tipped(run: Run) -> bool:
    """Whether a run tipped over (or did not complete, or failed)."""
    return run.summary.get("tipped_over_at_s") is not None or not run.completed


@dataclasses.dataclass(frozen=True)
class Spread:
    """One figure of one scenario (and variant) over the perturbed starts."""

    key: str
    values: tuple  # the upright starts' figures (None: undefined)
    starts: int  # how many perturbed starts
    tipped: int  # how many of them tipped over
    nominal: float | None  # the 0 mrad start's figure
    met: int | None  # upright starts within the bound; None without a bound
    exact: bool | None  # the probe left it unchanged; None without a probe run

    @property
    def finite(self) -> list[float]:
        return _finite(self.values)

    @property
    def low(self) -> float | None:
        return min(self.finite) if self.finite else None

    @property
    def median(self) -> float | None:
        values = sorted(self.finite)
        if not values:
            return None
        mid = len(values) // 2
        return values[mid] if len(values) % 2 else 0.5 * (values[mid - 1] + values[mid])

    @property
    def high(self) -> float | None:
        return max(self.finite) if self.finite else None


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= EXACT_RELATIVE * max(abs(a), abs(b), 1e-12)


def spread(runs: Sequence[Run], key: str, bound: float | None = None, scale=lambda v: v) -> Spread:
    """`key` over `runs` (one scenario and variant): the perturbed starts' figures (tipped runs
    left out), how many meet |figure| <= bound, and whether the probe start reproduces the
    nominal one (`scale` maps a figure first, e.g. abs for a signed one)."""
    starts = [r for r in runs if r.yaw0_mrad != PROBE_MRAD]
    probe = [r for r in runs if r.yaw0_mrad == PROBE_MRAD]
    upright = [r for r in starts if not tipped(r)]

    def value(run):
        v = run.summary.get(key)
        return None if v is None or not math.isfinite(v) else scale(v)

    values = tuple(value(r) for r in upright)
    nominal_run = next((r for r in starts if r.yaw0_mrad == 0.0), None)
    nominal = None if nominal_run is None or tipped(nominal_run) else value(nominal_run)
    met = None if bound is None else sum(v is not None and abs(v) <= bound for v in values)
    exact = None
    if probe and nominal_run is not None:
        p = probe[0]
        if tipped(p) or tipped(nominal_run):
            exact = (
                tipped(p)
                and tipped(nominal_run)
                and _same(
                    p.summary.get("tipped_over_at_s"), nominal_run.summary.get("tipped_over_at_s")
                )
            )
        else:
            exact = _same(value(p), nominal)
    return Spread(key, values, len(starts), len(starts) - len(upright), nominal, met, exact)


def pace_pairs(runs: Sequence[Run]) -> tuple[int, int]:
    """Of the perturbed starts with both open-loop paces (one variant's runs), how many have the
    quintic's max |yaw| below the cycloid's (the paper's Fig. 26 claim), and how many such starts
    there are; a start where either tipped over has no such comparison."""
    yaw = {
        (r.scenario, r.yaw0_mrad): r.summary.get("max_abs_yaw_deg")
        for r in runs
        if r.yaw0_mrad != PROBE_MRAD and not tipped(r)
    }
    starts = [
        p for (name, p) in yaw if name == "open-pace-quintic" and ("open-pace-cycloid", p) in yaw
    ]
    pairs = [(yaw[("open-pace-quintic", p)], yaw[("open-pace-cycloid", p)]) for p in starts]
    pairs = [(q, c) for q, c in pairs if q is not None and c is not None]
    return sum(q < c for q, c in pairs), len(pairs)


def _finite(values) -> list[float]:
    return [v for v in values if v is not None and math.isfinite(v)]


def fmt3(value) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def markdown(runs: Sequence[Run]) -> list[str]:
    """One table row per variant, scenario and judged metric: min / median / max over the
    perturbed starts, how many meet the bound, how many tipped over, and (with a probe run)
    whether the figure is exactly reproducible."""
    offsets = ", ".join(
        f"{p:g}" for p in dict.fromkeys(r.yaw0_mrad for r in runs if r.yaw0_mrad != PROBE_MRAD)
    )
    probed = any(r.yaw0_mrad == PROBE_MRAD for r in runs)
    lines = [
        f"Each run again through the cores with the start yaw offset by {offsets} mrad "
        "(pliobot_control.lab.robustness; the nominal run is the 0 mrad one, bit for bit the "
        "graph's)"
        + (
            f", and once by {PROBE_MRAD * 1e-3:g} rad, a last-bit change: "
            "'exact' if that leaves the figure unchanged to "
            f"{EXACT_RELATIVE:g} of itself (reproducible digit for digit), "
            "'chaotic' if not (reproducible in distribution only)."
            if probed
            else "."
        ),
        "",
        "| leg model | scenario | metric | min / median / max | bound met | tipped over "
        "| reproducible |",
        "|---|---|---|---|---|---|---|",
    ]
    for variant in dict.fromkeys(r.variant for r in runs):
        mine = [r for r in runs if r.variant == variant]
        for name in dict.fromkeys(r.scenario for r in mine):
            group = [r for r in mine if r.scenario == name]
            for row in judged(name):
                s = spread(group, row.key, row.bound)
                met = "-" if s.met is None else f"{s.met} of {s.starts} (<= {row.bound:g})"
                exact = "-" if s.exact is None else ("exact" if s.exact else "chaotic")
                lines.append(
                    f"| {variant} | {name} | {row.label} | {fmt3(s.low)} / "
                    f"{fmt3(s.median)} / {fmt3(s.high)} | {met} | {s.tipped} of "
                    f"{s.starts} | {exact} |"
                )
    return lines
