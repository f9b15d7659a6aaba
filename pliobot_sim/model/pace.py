"""The paper's pace in closed form: the free side's fall, its landing and the landing force, for
stance feet that slide or stick (beyond the paper; docs/design.md section 4.7).

In pace one side's pair carries the robot while the other pair swings, for the swing time
sigma T (the paper's trajectories: T/2, no double support). The centre of mass sits d (half the
track) beside the support line and z above the ground, and the body starts to roll toward the
free side from rest. How fast depends on the support feet:

- **sliding** (the stance asks the feet for more fore-aft acceleration than friction gives, as
  the paper's quintic does at any S above ~0.3 mm: their slip is then mostly fore-aft, and the
  ground's sideways force is small): the ground pushes only up, the centre of mass moves only
  vertically and the body rolls about it,
      alpha = m g d / (I_xx + m d^2);
- **sticking** (friction suffices): the body rolls about the support line,
      alpha = m g d / (I_xx + m (d^2 + z^2)).

The free side's feet, 2 d from the support line, fall delta(t) = d alpha t^2: for sliding feet
delta = g t^2 d^2 / (r_x^2 + d^2) with r_x^2 = I_xx / m, independent of the robot's size (d and
r_x scaled together) and of its height, and larger than the sticking rule's by
(r_x^2 + d^2 + z^2) / (r_x^2 + d^2). A free foot follows its swing's lift y(t) above the falling
body, so it lands at the first t_L with y(t_L) = delta(t_L) (`landing`): early, at the approach
speed v_L = delta'(t_L) - y'(t_L), with y(t_L) of its downstroke still to come. The landing force
per foot (`landing_force`) is a reduced one-degree-of-freedom model: the free side's effective
mass per foot, m_f = (I_xx + m d^2) / (8 d^2) (the body rolling about its support line, which
can slide), carrying m g / 4 and pushed up by its foot, whose commanded downstroke goes on:

- **compliant legs** (`piezo`): the sole stops at the ground, so the leg's spring k_z and damper
  c_z compress at the approach rate: F = k_z e + c_z de/dt, the peak c_z v_L at the touch;
- **rigid legs** (`rigid`, the paper's Adams model): the foot drives into the contact law itself
  (Eq. 31, model.contact), a stiff spring with damping ramped in over d: an impact.

The landing's impulse rolls the body back and lifts it; what throws it off all four feet is the
press of the downstroke still to come. `no_flight_swing_fraction` is the largest swing fraction
sigma* (pliobot_control.trajectory's swing_fraction) whose landing pair, pressed by it, pushes
with at most the weight, 2 F(y(t_L)) <= m g, F the leg's spring (compliant) or the ground's
contact law (rigid legs); sufficient, not a threshold. test_pace holds every figure here against
the simulator's first swing in each leg model, and the rule against its hops.

    body = from_simulator(sim)                          # the simulator's robot, either leg model
    lift = SwingLift(paper_lift("quintic"), lift_m=1e-3, swing_time_s=0.0125)
    land = landing(body, lift)                          # time, speed, stroke still to come
    t, force = landing_force(body, lift, land)          # on one landing foot
    sigma = no_flight_swing_fraction(body, paper_lift("quintic"), 1e-3, period_s=0.025)

A lift shape maps the unit swing s in [0, 1] to (y / h, d(y / h) / ds); `paper_lift` gives the
paper's. No clock, no pybullet import.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.params import require_positive, require_range
from pliobot_sim.model import contact as contact_model

FEET = ("sliding", "sticking")
LEGS = ("piezo", "rigid")
UnitLift = Callable[[float], tuple[float, float]]


@dataclass(frozen=True)
class PaceBody:
    """What the pace needs of a robot, SI: from `from_simulator` or by hand. Rigid legs have no
    leg stiffness or damping (None); `contact` (Table 5) is the rigid legs' landing law."""

    mass_kg: float
    roll_inertia_kg_m2: float  # I_xx about the centre of mass
    half_track_m: float  # d: the feet's |y| from the centre of mass
    com_height_m: float  # z above the ground, standing
    gravity_m_s2: float  # g, the simulator's (no second copy of its value here)
    leg_vertical_stiffness_n_per_m: float | None = None  # k_z at one foot; None: rigid legs
    leg_vertical_damping_n_s_per_m: float | None = None  # c_z at one foot
    static_friction: float = 1.0  # mu_s (Table 5)
    contact: contact_model.ContactParams | None = None

    def __post_init__(self):
        for name in ("mass_kg", "half_track_m", "com_height_m", "gravity_m_s2", "static_friction"):
            require_positive(name, getattr(self, name))
        require_range("roll_inertia_kg_m2", self.roll_inertia_kg_m2, 0.0)
        if self.leg_vertical_stiffness_n_per_m is not None:
            require_positive("leg_vertical_stiffness_n_per_m", self.leg_vertical_stiffness_n_per_m)
            require_range(
                "leg_vertical_damping_n_s_per_m", self.leg_vertical_damping_n_s_per_m or 0.0, 0.0
            )

    @property
    def legs(self) -> str:
        """'piezo' with a leg stiffness, 'rigid' without."""
        return "rigid" if self.leg_vertical_stiffness_n_per_m is None else "piezo"

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2

    @property
    def foot_mass_kg(self) -> float:
        """m_f = (I_xx + m d^2) / (8 d^2): the free side's effective mass at one of its two feet,
        the body rolling about its support line (free to slide sideways)."""
        d = self.half_track_m
        return (self.roll_inertia_kg_m2 + self.mass_kg * d * d) / (8.0 * d * d)


def _feet(feet: str) -> str:
    if feet not in FEET:
        raise ValueError(f"feet = {feet!r} is not one of {FEET}")
    return feet


def tipping_acceleration_rad_s2(body: PaceBody, feet: str = "sliding") -> float:
    """The body's roll acceleration from rest when the free side's feet leave the ground:
    m g d / (I_xx + m d^2) about the centre of mass (sliding support feet), m g d /
    (I_xx + m (d^2 + z^2)) about the support line (sticking ones)."""
    m, d, z = body.mass_kg, body.half_track_m, body.com_height_m
    arm2 = d * d if _feet(feet) == "sliding" else d * d + z * z
    return m * body.gravity_m_s2 * d / (body.roll_inertia_kg_m2 + m * arm2)


def free_side_drop_m(body: PaceBody, time_s: float, feet: str = "sliding") -> float:
    """delta = d alpha t^2: how far the free side's feet (2 d from the support line) fall in t."""
    require_range("time_s", time_s, 0.0)
    t = float(time_s)
    return body.half_track_m * tipping_acceleration_rad_s2(body, feet) * t * t


def stance_feet(body: PaceBody, stance_acceleration_m_s2: float) -> str:
    """'sticking' if the stance's peak fore-aft foot acceleration (relative to the body, which a
    sticking foot imposes on the body) is within mu_s g, else 'sliding'."""
    require_range("stance_acceleration_m_s2", stance_acceleration_m_s2)
    a = abs(float(stance_acceleration_m_s2))
    return "sticking" if a <= body.static_friction * body.gravity_m_s2 else "sliding"


def paper_lift(kind: str = "quintic") -> UnitLift:
    """The paper's lift over the unit swing s in [0, 1] (Eqs. 44-46: up to h at s = 1/2, down to
    0 at s = 1), as (y / h, d(y / h) / ds): the quintic blend q(u) = 10 u^3 - 15 u^4 + 6 u^5 or the
    cycloid c(u) = u - sin(2 pi u) / (2 pi), u = 2 s on the way up, 2 s - 1 on the way down.
    The same shapes as pliobot_control.trajectory's (test_pace compares them); this layer does
    not import the control law."""
    if kind == "quintic":

        def blend(u):
            return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)), 30.0 * u * u * (1.0 - u) ** 2
    elif kind == "cycloid":

        def blend(u):
            return (
                u - math.sin(2.0 * math.pi * u) / (2.0 * math.pi),
                1.0 - math.cos(2.0 * math.pi * u),
            )
    else:
        raise ValueError(f"kind = {kind!r} is not 'quintic' or 'cycloid'")

    def shape(s: float) -> tuple[float, float]:
        if s < 0.5:
            y, dy = blend(2.0 * s)
            return y, 2.0 * dy
        y, dy = blend(2.0 * s - 1.0)
        return 1.0 - y, -2.0 * dy

    return shape


@dataclass(frozen=True)
class SwingLift:
    """A swing's lift above the body: y(t) = lift_m shape(t / swing_time_s), 0 outside the swing."""

    shape: UnitLift
    lift_m: float
    swing_time_s: float

    def __call__(self, t: float) -> tuple[float, float]:
        """(y, dy/dt) at t after the swing's start."""
        if not 0.0 <= t < self.swing_time_s:
            return 0.0, 0.0
        y, dy = self.shape(t / self.swing_time_s)
        return self.lift_m * y, self.lift_m * dy / self.swing_time_s


@dataclass(frozen=True)
class Landing:
    """The free side's landing after a swing's start (`landing`)."""

    feet: str
    time_s: float  # t_L
    speed_m_per_s: float  # v_L = delta'(t_L) - y'(t_L), the feet's approach speed
    stroke_left_m: float  # y(t_L): the downstroke still to come, pressed into leg and ground
    fall_speed_m_per_s: float  # delta'(t_L): the free side's own speed at the touch


def landing(
    body: PaceBody, lift: SwingLift, feet: str = "sliding", resolution_s: float = 1e-6
) -> Landing:
    """The first t in the swing, after the feet have left the ground (the lift's start is cubic,
    the fall quadratic: they leave when y first exceeds delta, within a few hundredths of the
    swing), with y(t) <= delta(t): a scan at a two-hundredth of the swing, then bisection to
    `resolution_s`; the swing's end at the latest (y = 0 there)."""
    alpha = tipping_acceleration_rad_s2(body, feet)
    d = body.half_track_m

    def gap(t):
        return lift(t)[0] - d * alpha * t * t

    end = lift.swing_time_s
    grid = [float(t) for t in np.linspace(0.0, end, 201)[1:]]
    off = next((i for i, t in enumerate(grid) if gap(t) > 0.0), len(grid) - 1)
    hi = next((t for t in grid[off:] if gap(t) <= 0.0), end)
    lo = max(grid[off], hi - end / 200.0)
    while hi - lo > resolution_s:
        mid = 0.5 * (lo + hi)
        if gap(mid) <= 0.0:
            hi = mid
        else:
            lo = mid
    t = hi
    y, dy = lift(t) if t < end else (0.0, 0.0)
    fall = 2.0 * d * alpha * t
    return Landing(feet, t, fall - dy, y, fall)


def landing_force(
    body: PaceBody, lift: SwingLift, land: Landing, dt_s: float = 1e-6, horizon_s: float = 3e-3
) -> tuple[np.ndarray, np.ndarray]:
    """The landing's force on one foot (N) over `horizon_s` from the touch, as (t, F): the free
    side's effective mass per foot (`PaceBody.foot_mass_kg`) carrying m g / 4 at the fall speed,
    the foot's commanded downstroke going on, and the leg model's law between them (module
    docstring). Semi-implicit Euler at `dt_s`."""
    m_f, load = body.foot_mass_kg, body.weight_n / 4.0
    steps = int(round(horizon_s / dt_s))
    times = land.time_s + dt_s * np.arange(steps + 1)
    force = np.zeros(steps + 1)
    v = land.fall_speed_m_per_s  # the free side's downward speed
    e = 0.0  # leg compression (piezo) or penetration (rigid)
    rigid = body.legs == "rigid"
    if rigid and body.contact is None:
        raise ValueError("landing_force: rigid legs need the contact law (PaceBody.contact)")
    k, c = body.leg_vertical_stiffness_n_per_m, body.leg_vertical_damping_n_s_per_m or 0.0
    for i, t in enumerate(times):
        rate = v - lift(float(t))[1]  # approach: the body's fall plus the downstroke
        if rigid:
            f = float(contact_model.normal_force_n(e, rate, body.contact))
        else:
            f = max(k * e + c * rate, 0.0) if (e > 0.0 or rate > 0.0) else 0.0
        force[i] = f
        v += (load - f) / m_f * dt_s
        e = e + (v - lift(float(t) + dt_s)[1]) * dt_s
        if not rigid:
            e = max(e, 0.0)
    return times, force


def peak_landing_force_n(body: PaceBody, lift: SwingLift, feet: str = "sliding") -> float:
    """The largest force on one landing foot (`landing_force`) after the swing's landing."""
    return float(landing_force(body, lift, landing(body, lift, feet))[1].max())


def pressed_force_n(body: PaceBody, depth_m: float) -> float:
    """The force of one foot pressed quasi-statically by `depth_m` (its downstroke still to come
    at the landing): k_z depth on compliant legs, the contact law's k depth^e (Eq. 36) on rigid
    ones, whose only compliance is the ground's."""
    require_range("depth_m", depth_m, 0.0)
    if body.legs == "piezo":
        return body.leg_vertical_stiffness_n_per_m * float(depth_m)
    if body.contact is None:
        raise ValueError("pressed_force_n: rigid legs need the contact law (PaceBody.contact)")
    return contact_model.surface_contact_force_n(float(depth_m), body.contact)


def no_flight_swing_fraction(
    body: PaceBody, unit_lift: UnitLift, lift_m: float, period_s: float, feet: str = "sliding"
) -> float:
    """sigma*: the largest swing fraction in (0, 1/2] whose landing pair, pressed by the stroke
    still to come (`landing`), pushes with at most the weight, 2 `pressed_force_n` <= m g. On
    four legs of stiffness k that is the press from which the body's heave, undamped, just
    reaches the legs' full extension (a sufficient rule: damping and the other pair's stance
    keep the body down beyond it). Bisection to 1e-4; 1/2 if the paper's swing already keeps
    within the weight."""
    period = require_positive("period_s", period_s)

    def pushes(sigma):
        land = landing(body, SwingLift(unit_lift, lift_m, sigma * period), feet)
        return 2.0 * pressed_force_n(body, land.stroke_left_m) > body.weight_n

    if not pushes(0.5):
        return 0.5
    lo, hi = 1e-3, 0.5
    if pushes(lo):
        return lo
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if pushes(mid) else (mid, hi)
    return lo


def from_simulator(sim) -> PaceBody:
    """The PaceBody of a pliobot_sim.simulator.Simulator's robot, read at its reset pose (feet on
    the ground; the standing sag, ~0.2 mm of 10.4, is left out), with its leg model's vertical
    stiffness and damping (none for rigid legs) and the contact law."""
    state = sim.reset()
    feet_y = [abs(float(y - state.position_m[1])) for y in state.foot_position_m[:, 1]]
    stiffness = sim.leg_foot_stiffness_n_per_m
    damping = sim.leg_foot_damping_n_s_per_m
    return PaceBody(
        mass_kg=sim.total_mass_kg,
        roll_inertia_kg_m2=float(sim.robot.base_inertia_kg_m2[0]),
        half_track_m=sum(feet_y) / len(feet_y),
        com_height_m=float(state.position_m[2] - state.foot_position_m[:, 2].mean()),
        gravity_m_s2=sim.config.leg_dynamics.gravity_m_per_s2,
        leg_vertical_stiffness_n_per_m=None if stiffness is None else float(stiffness[1]),
        leg_vertical_damping_n_s_per_m=None if damping is None else float(damping[1]),
        static_friction=sim.config.contact.static_friction,
        contact=sim.config.contact,
    )
