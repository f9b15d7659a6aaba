"""PLioBot multibody simulation core in pybullet (paper Section 3.1; issue 4). No ROS import.

Models (`sim.leg_model`):

- `reduced` (default). Bullet integrates one rigid body: the base, carrying the frame, the fixed
  part of the eight bimorphs and every leg link's mass lumped at its neutral pose (total mass
  unchanged, 0.9904 g; body frame origin = that base's centre of mass, 1.29 mm ahead of and
  0.37 mm above the frame centre because the actuator tips sit at the leg mounts; principal
  moments from the real dimensions and lumped masses, robot_model.base_mass_properties; the
  product I_xz = -1.9e-9 kg m^2, 9% of I_xx, is dropped because pybullet reports the base pose in
  its inertial frame). The legs' motion is prescribed, exactly the closed-chain kinematics of the
  commanded actuator displacements (pliobot_sim.model.kinematics), linear in time inside a tick;
  the sole turns with the lower leg A1D. The legs' inertial reaction on the body (-sum m_k a_k and
  its moment, second differences of nine lumped leg points per leg, robot_model.leg_point_masses)
  is applied each tick. Why not Bullet links driven by velocity motors along the same angles
  (crank at O, lower leg at A1, as first planned): measured, the motor constraints of that
  two-link chain (1 mg links on a 1 g body) do not hold under a 50 uN foot force (8e-4 rad drift in
  2 ms at 10 solver iterations, 1e-6 rad even at 1000), the feet wobble and the contact diverges
  within two ticks.
  Leg compliance (`sim.leg_compliance: piezo`, default): every foot is massless on its leg's
  stiffness through the piezo's series spring, leg_dynamics.foot_stiffness('piezo') at the
  neutral pose: 29 N/m vertical, 10.5 N/m fore-aft (k_piezo 6.5 kN/m through the transmission,
  lm = 0.4 mm, config/leg.yaml). Massless is sound at the gait's frequencies: the lifted leg's own
  modes, with the links' and the piezo's masses, are 558 and 625 Hz (pliobot_sim/lifted_leg.py, an
  independent pybullet closed chain that matches the Lagrangian model), 7x the trot's 80 Hz
  support switching, so between a foot's loads the leg is quasi-static.
  That is much softer than the contact itself (e F / delta ~ 250 N/m per standing foot, ~1000 N/m
  at landing), so it matters: with rigid legs (`rigid`) every landing short of the commanded depth
  is a velocity kick. Vertically, force balance k_l e = sum Fn(delta_i0 - e) with backward-Euler
  de/dt (stiff first-order dynamics) is solved per foot by Newton (`_substep_compliant`); fore-aft,
  the leg's compliance is put in series with the four corners' stick springs.
  Leg damping (`sim.leg_damping_ratio` zeta, default 0.2, assumed: see config/sim.yaml): a
  Kelvin-Voigt damper in parallel with each leg spring, c = 2 zeta sqrt(k m_eff) with m_eff = M /
  `leg_damping_stance_feet` (2): zeta is the damping ratio of the body-on-two-stance-feet modes
  (23 Hz fore-aft, 38 Hz vertical), i.e. a hysteretic loss factor eta = 2 zeta at those
  frequencies (not the leg's own modal mass: the legs are massless here, and a material loss
  factor gives the same zeta on every mode of the spring). It acts on the sole's velocity relative
  to the leg's commanded point, backward Euler inside the sole's force balance: vertically
  k e + c (e - e_prev)/dt = sum Fn (a sole off the ground relaxes, e -> e c/dt / (k + c/dt));
  fore-aft per corner, deflection q = s - n: -(k_x q + c_x (q - q_prev)/dt)/4 = stick force. It
  only dissipates (drop test, test_sim_damping). The legs have no mass and no own mode here: the lifted-leg frequency check of the issue cannot be made with this
  model, and its stiffness check is true by construction (test_sim_standing states it).
  Actuator forces: virtual work of the prescribed motion, tau = sum m_k J_k^T (a_k - g) + K(p)
  - J_D^T F_D - (dphi/dp) M_D (hinge springs K through the full chain's coordinates); at rest
  they match leg_dynamics.actuator_force_locked within 2% (test_sim_standing).
- `full`: the previous model, 32 links (per leg sliders P1, P2, links EF, GH, cranks, coupler,
  lower leg), every joint servoed (velocity motor, once per tick) along the exact closed-chain
  coordinates; actuator force = G^T (tau_servo + B^T K B q) by virtual work. It needs 10 sub-steps
  and 50 solver iterations (the same motor drift) and runs at RTF 0.15; kept for comparison.
  `actuator_model: closed_chain` (full only) is the issue's literal model: the 12 JOINT_POINT2POINT
  loop closures, every hinge a free revolute joint with its Table 3 spring as a torque, only the
  sliders servoed (force capped at the blocked force). It held nothing until the links' inertias
  reached Bullet (robot_model.build_robot; they were all zero, not the 25 mg / 0.1 mg mass ratio
  first blamed). At 20 sub-steps (50 us) and 300 solver iterations it stands (height steady to
  0.1 um, the feet carry 97.4 % of the weight, unevenly: the constraint solver's residual and
  compliance; at 50 iterations it rocks). With the 0.4 mm transmission it does not walk: open-loop
  trot at S = 1 mm diverges 0.45 s after the gait start and pace after 0.11 s (a penetration past
  0.9 mm; it has no leg damping, the default's assumed zeta 0.2). At the earlier lm = 0.8 mm it
  stood at 50 iterations and trotted like the default model in kind until it tipped at 1.6 s.
  RTF ~0.07: a cross-check in kind, not the default: its sliders are velocity-servoed, so its
  legs' compliance is the constraint solver's, not the piezo's (not measured against leg_dynamics).

Contact (issue item 3): Bullet computes none (no collision shapes). Each sub-step the four sole
corners of every foot get the paper's law (pliobot_sim.model.contact, each corner a quarter of k and
cmax): Fn = k delta^e + STEP(delta, 0, 0, d, cmax) ddelta/dt (Eq. 27). Friction: the paper's
stiction velocity 1e-4 m/s makes an explicit mu(v) chatter at any practical step, so each touching
corner holds a tangential anchor (spring `stick_stiffness_n_per_m` in series with the leg, damper
`stick_damping_n_s_per_m`), capped at mu_s Fn; beyond the cap it slides with mu(|v|) Fn (the
paper's STEP blend, floored at mu_k) and the anchor is dragged along. Rigid legs: the damping is
taken implicitly over the rigid robot (`contact_damping: implicit`, `_implicit_normal_velocity`):
explicitly its roll mode has c dt / I ~ 2 at 0.25 ms (the previous chatter), implicitly every
damped mode is stopped in one sub-step at most, never reversed. The 16 corner forces are summed
into one force and moment on the base (one applyExternalForce + one applyExternalTorque, both
WORLD_FRAME, checked against force couples); in `full`, one wrench per foot link. The frame
plate's 8 corners get the same normal law with kinetic friction, so a tipped robot lands on its
frame instead of falling through the ground.

Compliant feet in the default path (`_substep_compliant`, pliobot_sim/_reference.py, plain Python floats, the reference;
`sim.kernel: numba`, the default, runs the same sub-step compiled, pliobot_sim/_kernels.py,
bit-identical: test_sim_kernel): normally, the
sole's rise e solves k_l e = sum Fn_j(delta_j0 - e, rate_j) to |residual| < 1e-10 N by bracketed
Newton (`_substep_compliant`); tangentially, each corner's massless sole s sits between the leg's
fore-aft spring (k_x / 4 to the nominal corner n) and the ground's stick spring + damper (to
the anchor), backward Euler, the body feeling k_x (s - n); a sliding corner keeps the paper's
mu(|v_slip|) Fn until its slip speed falls below vt. Rigid legs keep the vectorised path.

Energy audit (sim.actuator_work_j = work of the prescribed legs through the feet, -sum f . R
v_rel): D = W_act - change of (base kinetic + potential + leg spring + contact spring) must be
>= 0. Three defects were found and fixed (2026-12): (1) the compliant sole was solved by 3
unguarded Newton steps: at landings and lift-offs the force on the body and the stored e
disagreed and energy was created (1 mm drop test, no actuator work: D = -1.9 uJ after the first
bounce, i.e. the robot left the ground with more energy than it was dropped with; now D >= 0,
monotone); (2) a sliding corner was re-tested for stick every sub-step with the stick damper's
c v in the trial force, so kinetic friction was effectively mu_k + c |v| / Fn (up to mu_s) for
slip speeds up to ~20 mm/s, not the paper's mu_k beyond 0.3 mm/s; (3) with compliant legs that
stick damper acted on the nominal (rigid-leg) corner velocity, i.e. in parallel with the leg's
compliance, a ground-to-body damper (zeta ~0.7 on the fore-aft mode) the model does not have.
After (1): trot S = 1 mm, 1 s, D grows monotonically (150 uJ/s dissipated), base energy bounded.

Sub-step (`sim.substeps`, default 4: 0.25 ms): the pace's first cycle roll at 25 ms is -7.92,
-7.78, -7.68 deg at 4, 8, 16 sub-steps (before the fixes: -12.0, -10.3, -9.0). The walking
motion converges at first order over the first ~100 ms (trot S = 1 mm: pitch at 75 ms 0.35,
0.47, 0.53, 0.56 deg at 8, 16, 32, 64); beyond, the rocking gait is sensitive (chaotic) and
runs at different sub-steps agree in statistics, not in trajectory.
Real-time factor (bench_sim.py, 2-core machine, controller core included; noisy, +-20%):
with `sim.kernel: numba` (default: the sub-step contact, the per-tick legs' kinematics and the
actuator forces compiled, pliobot_sim/_kernels.py, bit-identical to the python reference,
test_sim_kernel) walking (trot S = 1 mm) ~8 at 0.25 ms, standing ~8; the controller core is then a
third of the tick. With `sim.kernel: python` ~2.0 walking and ~1.6 standing: the per-sub-step
contact in Python floats (~60% walking) is ~4 us per touching corner plus ~1.5 us per corner and
Newton iteration of the sole solve. Bullet is ~1.5% (python) to ~5% (numba). The kernels' first
call compiles them, ~4 s once per checkout (cached in pliobot_sim/__pycache__), ~0.1 s to load.

What the model shows (test_sim_walking, bench_sim.py, test/studies/bench_sensitivity.py): both
gaits walk upright at the paper's amplitudes with the default legs, for these reasons:
(a) the legs' transmission lm = 0.4 mm (config/leg.yaml) puts the body-on-two-stance-feet modes,
23 Hz fore-aft and 38 Hz vertical, below the 40 Hz strides and the 80 Hz pair switches (the
isolation side). At the earlier lm = 0.8 mm (feet 4x as stiff: 42 / 116 N/m) they were 46 / 77 Hz,
on the excitation: the rocking grew until a swing foot struck the ground mid-descent and threw
the body up (a flight phase); trot bounced chaotically and tipped within 0.2 s undamped, and pace
tipped within 0.2 s at every leg damping tried (docs/report/sensitivity.md keeps that row).
(b) pace has no double support (quintic swing [0, T/2], stance [T/2, T]) and the centre of mass,
10.4 mm high, is 7 mm outside the two-foot side line: in half a cycle the free side falls about
0.42 mm and lands early (pliobot_sim.model.pace), so pace rocks (up to 14-18 deg of tilt) and hops;
with leg damping zeta = 0.2 the rocking stays bounded (at 0.1 pace-cycloid tips at 2.4 s; at 0
both gaits tip).
(c) in trot the support is a diagonal line passing 0.86 mm from the centre of mass, and the
quintic's stance asks for 3.8 g of forward acceleration (S q''max / (T/2)^2 at S = 1 mm), far
beyond friction (mu_s = 1): the feet push at the friction limit, 10.4 mm below the centre of
mass; even so trot at S = 1 mm tilts < 1 deg (test_sim_walking).

Errors: rates of the wrong shape, NaN or inf raise ValueError naming the actuator; a NaN state,
a penetration beyond `diverge_penetration_factor * d` or a body speed beyond `diverge_speed_m_s`
raises SimDivergedError naming the tick and the quantity.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.names import ACTUATOR_NAMES

from pliobot_sim.model import contact as contact_law
from pliobot_sim.model import hinge as hinge_model
from pliobot_sim.model import piezo as piezo_model
from pliobot_sim._reference import CompliantSubstepReference
from pliobot_sim.config import SimConfig, SimParams  # noqa: F401 (re-exported: Simulator(SimConfig()))
from pliobot_sim.robot_model import (HINGE_MATRIX, LEG_POINTS, SLIDER1, SLIDER2, RobotHandles, build_robot, hinge_stiffness_vector, leg_layout, leg_point_masses,
                          leg_tree_coordinates)

def _load_kernels():
    """pliobot_sim._kernels, or None with a RuntimeWarning where numba is not installed (the
    `python` kernel is then used: the same physics, bit for bit, ~4x slower)."""
    global _KERNELS
    if _KERNELS is None:
        try:
            from pliobot_sim import _kernels
            _KERNELS = _kernels
        except ImportError as error:
            warnings.warn(f"sim.kernel = numba needs the numba package ({error}); using sim.kernel = python",
                          RuntimeWarning, stacklevel=3)
            _KERNELS = False
    return _KERNELS or None


_KERNELS = None


class SimDivergedError(RuntimeError):
    """The simulated state left the physically meaningful range; names the tick and quantity."""

    def __init__(self, tick: int, quantity: str, value):
        self.tick, self.quantity, self.value = tick, quantity, value
        super().__init__(f"simulation diverged at tick {tick}: {quantity} = {value!r}")


@dataclass
class SimState:
    time_s: float
    tick: int
    position_m: np.ndarray             # body frame origin = base centre of mass (robot_model.build_robot)
    orientation_xyzw: np.ndarray
    linear_velocity_m_s: np.ndarray
    angular_velocity_rad_s: np.ndarray
    yaw_rad: float
    actuator_position_m: np.ndarray
    actuator_velocity_m_s: np.ndarray
    actuator_force_n: np.ndarray
    foot_position_m: np.ndarray        # (4, 3) sole centre D, world
    foot_normal_force_n: np.ndarray
    foot_tangential_force_n: np.ndarray
    max_penetration_m: float
    clamped_rate_count: int


def _quat_to_matrices(q: np.ndarray) -> np.ndarray:
    """(n, 4) xyzw -> (n, 3, 3)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ~5x more for small n)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.column_stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))


class Simulator(CompliantSubstepReference):
    """One PLioBot world on its own BulletClient; `step(rates)` advances one control period."""

    def __init__(self, config: SimConfig | None = None, gui: bool = False):
        import pybullet as pb
        from pybullet_utils import bullet_client

        self._pb = pb
        self.config = config if config is not None else SimConfig.from_config()
        self.gui = gui
        self.client = bullet_client.BulletClient(connection_mode=pb.GUI if gui else pb.DIRECT)
        c = self.config
        self.stroke_m = piezo_model.free_stroke_m(c.piezo)
        self.blocked_force_n = piezo_model.blocked_force_n(c.piezo)
        self.series_stiffness_n_per_m = piezo_model.series_stiffness_n_per_m(c.piezo)
        self.hinge_stiffness = hinge_stiffness_vector(hinge_model.hinge_stiffnesses_nm_per_rad(c.hinges))
        self.layout = leg_layout(c.kinematics, c.link_masses, c.body.piezo_mass_kg)
        a, b = c.contact.foot_length_m, c.contact.foot_width_m
        signs = contact_law.CORNER_SIGNS
        self.foot_corners_leg = np.column_stack([signs[:, 0] * a / 2, signs[:, 1] * b / 2, np.zeros(4)])
        self.robot: RobotHandles | None = None
        self.time_s = 0.0
        self.tick = 0
        self.bullet_wall_s = 0.0

    # -- world ---------------------------------------------------------------------------------

    def reset(self) -> SimState:
        """Rebuild the world: the robot standing on its neutral feet, actuators at 0."""
        pb, cl, c = self._pb, self.client, self.config
        s = c.sim
        cl.resetSimulation()
        cl.setGravity(0.0, 0.0, -s.gravity_m_s2)
        cl.setPhysicsEngineParameter(fixedTimeStep=s.physics_dt_s, numSubSteps=0,
                                     numSolverIterations=s.solver_iterations,
                                     deterministicOverlappingPairs=1)
        if self.gui:
            cl.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0)
        yaw = s.initial_yaw_rad
        orn = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
        r = self.robot = build_robot(cl, c.body, self.layout, self.hinge_stiffness, self.foot_corners_leg,
                                     [0.0, 0.0, 0.0], orn, s.constraint_max_force_n, s.constraint_erp,
                                     visual=self.gui, close_loops=s.actuator_model == "closed_chain",
                                     leg_model=s.leg_model)
        # Place the body so that the neutral soles touch z = 0 (plus the clearance).
        z_sole = -(r.mounts_m[0, 2] + float(self.layout.points["D"][1]))
        cl.resetBasePositionAndOrientation(r.body_id, [s.initial_x_m, s.initial_y_m,
                                                       z_sole + s.initial_clearance_m], orn)
        self._id = r.body_id
        self._full = s.leg_model == "full"
        self._kinematic = s.actuator_model == "kinematic"
        self._implicit = s.contact_damping == "implicit"
        # Reduced model with piezo compliance: each foot is massless on the leg's stiffness through
        # the piezo's series spring (leg_dynamics.foot_stiffness('piezo') at the neutral pose).
        self._compliant = (not self._full) and s.leg_compliance == "piezo"
        self._e_foot = np.zeros(4)
        self._stick_k = s.stick_stiffness_n_per_m
        self.leg_foot_stiffness_n_per_m = None
        self.leg_foot_damping_n_s_per_m = None
        if self._compliant:
            from pliobot_sim.model.leg_dynamics import LegDynamics, LegDynamicsParams
            lp = c.link_masses
            ld = LegDynamics(c.kinematics, LegDynamicsParams(lp.link_density_kg_per_m3, lp.link_width_m,
                                                             lp.link_thickness_m, lp.foot_mass_kg,
                                                             lp.piezo_effective_mass_ratio, s.gravity_m_s2),
                             hinge_model.hinge_stiffnesses_nm_per_rad(c.hinges), c.body.piezo_mass_kg,
                             self.series_stiffness_n_per_m)
            compliance = np.linalg.inv(ld.foot_stiffness("piezo"))
            k_x, k_z = 1.0 / compliance[0, 0], 1.0 / compliance[1, 1]
            self.leg_foot_stiffness_n_per_m = (k_x, k_z)
            self._leg_kz = k_z
            # Kelvin-Voigt damper in parallel with each leg spring: c = 2 zeta sqrt(k m_eff), m_eff =
            # the robot's mass share per stance foot (M / leg_damping_stance_feet), so that zeta is
            # the damping ratio of the body-on-legs modes the gaits excite (23 Hz fore-aft, 38 Hz
            # vertical on two stance feet); for a hysteretic (structural) loss factor eta this is
            # eta = 2 zeta at those modes' frequencies (c = eta k / omega).
            m_eff = r.total_mass_kg / s.leg_damping_stance_feet
            self.leg_foot_damping_n_s_per_m = tuple(2.0 * s.leg_damping_ratio * math.sqrt(k * m_eff)
                                                    for k in (k_x, k_z))
            self._leg_cz = self.leg_foot_damping_n_s_per_m[1]
            # fore-aft: the leg's compliance in series with the four corners' stick springs
            self._stick_k = 1.0 / (1.0 / s.stick_stiffness_n_per_m + 4.0 / k_x)
        n_joints = cl.getNumJoints(r.body_id)
        self._all_joints = list(range(n_joints))
        cl.setJointMotorControlArray(r.body_id, self._all_joints, pb.VELOCITY_CONTROL,
                                     targetVelocities=[0.0] * n_joints, forces=[0.0] * n_joints)
        self._passive = list(r.revolute_joints)
        lever_m = 0.01  # assumed: revolute servo torque cap = blocked force x 1 cm, never reached
        kinds = [r.leg_links[j % len(r.leg_links)] for j in range(n_joints)]
        self._servo_force = [self.blocked_force_n * (1.0 if k in (SLIDER1, SLIDER2) else lever_m) for k in kinds]
        self._q = np.zeros(n_joints)
        # Contact geometry and preallocated work arrays (16 corners = 4 feet x 4 corners).
        self._foot_links = list(r.foot_links)
        self._corner_offsets = np.ascontiguousarray((r.foot_corners_link[0] - r.foot_d_link).T)  # (3, 4)
        self._d_link = r.foot_d_link
        L, W, H = c.body.frame_length_m, c.body.frame_width_m, c.body.frame_thickness_m
        self._box_corners_b = r.frame_centre_m + np.array(
            [[sx * L / 2, sy * W / 2, sz * H / 2] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        self._anchor = np.zeros((16, 2))
        self._anchored = np.zeros(16, dtype=bool)
        self._sliding = np.zeros(16, dtype=bool)
        self._u = np.empty((16, 4))
        mass = r.total_mass_kg
        self._inv_sqrt_m = np.array([1.0 / math.sqrt(mass), *(1.0 / np.sqrt(r.base_inertia_kg_m2))])
        self._eye4 = np.eye(4)
        self._body_rot = np.eye(3)
        self._body_com = np.zeros(3)
        # Reduced model: prescribed legs (per-tick foot path in the body frame, legs' reaction).
        self._point_mass = leg_point_masses(self.layout, c.link_masses)                 # (9,)
        self._mounts = r.mounts_m
        g = c.kinematics.geometry
        self._theta2_0 = g.crank2_neutral_angle_rad
        pts0 = {k: np.broadcast_to(v, (4, 2)) for k, v in self.layout.points.items()}
        self._pts_hist = [self._points_body(pts0)] * 2                                 # t_{k-1}, t_k
        self._foot_d0 = self._pts_hist[1][LEG_POINTS.index("D")].copy()               # (4, 3) body frame
        self._foot_dd = np.zeros((4, 3))
        self._phi0 = np.zeros(4)
        self._dphi = np.zeros(4)
        self._leg_force_b = np.zeros(3)
        self._leg_moment_b = np.zeros(3)
        self._leg_acc = np.zeros((9, 4, 3))
        self._sx = np.tile(self._corner_offsets[0], 4)                                 # (16,) corner x in the foot
        self._sy = np.tile(self._corner_offsets[1], 4)
        self._base_force_w = np.zeros(3)
        self._foot_force_w = np.zeros((4, 3))
        self._foot_moment_w = np.zeros((4, 3))
        self._p_cmd = np.zeros(8)
        self._p = np.zeros(8)
        self._v = np.zeros(8)
        self._force = np.zeros(8)
        self._fn = np.zeros(16)
        self._ft = np.zeros((16, 2))
        self._max_pen = 0.0
        self._clamped = 0
        self.time_s = 0.0
        self.tick = 0
        self.bullet_wall_s = 0.0
        self.python_contact_wall_s = 0.0
        self._fast = self._compliant
        self._kernels = _load_kernels() if self._fast and s.kernel == "numba" else None
        self.actuator_work_j = 0.0
        self._init_fast_contact()
        self._set_tick_lists()
        self._init_tick_kinematics()
        if self._kernels is not None:
            self._init_tick_kernels()
        state = self._state()
        if s.settle_s > 0.0:
            for _ in range(int(round(s.settle_s / s.control_period_s))):
                state = self.step(np.zeros(8))
        return state

    def close(self) -> None:
        if self.client is not None:
            try:
                self.client.disconnect()
            finally:
                self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def total_mass_kg(self) -> float:
        if self.robot is None:
            raise RuntimeError("total_mass_kg: the robot is built by reset(); call it first")
        return self.robot.total_mass_kg

    # -- stepping ------------------------------------------------------------------------------

    def ramp_to(self, target_m, duration_s: float, hold_s: float = 0.0) -> SimState:
        """Move the actuators linearly to `target_m` (8,) over `duration_s`, then hold for `hold_s`.

        Used to put the feet on a gait's first targets before the gait starts (a gait started from
        the neutral stance asks the stance feet to jump by S, see test_sim_walking).
        """
        target = np.asarray(target_m, dtype=float)
        ts = self.config.sim.control_period_s
        n = max(1, int(round(duration_s / ts)))
        start = self._p_cmd.copy()
        state = None
        for k in range(1, n + 1):
            state = self.step((start + (target - start) * k / n - self._p_cmd) / ts)
        for _ in range(int(round(hold_s / ts))):
            state = self.step(np.zeros(8))
        return state

    def _check_rates(self, rates) -> np.ndarray:
        array = np.asarray(rates, dtype=float)
        if array.shape != (8,):
            raise ValueError(f"rates must have shape (8,) in order {', '.join(ACTUATOR_NAMES)}; "
                             f"got shape {array.shape}")
        bad = ~np.isfinite(array)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"rate of actuator {ACTUATOR_NAMES[i]} is {array[i]!r} (must be finite)")
        return array

    def step(self, rates_m_per_s) -> SimState:
        """Advance one control period with the 8 displacement rates (actuator order)."""
        if self.robot is None:
            raise RuntimeError("call reset() before step()")
        pb, cl, s = self._pb, self.client, self.config.sim
        rates = self._check_rates(rates_m_per_s)
        ts = s.control_period_s
        limited = np.clip(rates, -s.max_rate_m_per_s, s.max_rate_m_per_s)
        target = self._p_cmd + limited * ts
        clipped = np.clip(target, -self.stroke_m, self.stroke_m)
        self._clamped += int(np.count_nonzero((limited != rates) | (clipped != target)))
        eff_rate = (clipped - self._p_cmd) / ts
        p_start = self._p_cmd
        self._p_cmd = clipped
        body = self._id
        if not self._full:
            if self._kernels is not None:
                self._prescribe_legs_numba(clipped, ts)
            else:
                self._prescribe_legs(p_start, clipped, ts)
        elif self._kinematic:
            # Every joint follows the exact closed-chain coordinates of the command: hold the joint
            # rates that reach q(p_cmd) at the end of the tick from where the joints are now.
            vel = (self._tree_coordinates(clipped) - self._q) * (1.0 / ts)
            cl.setJointMotorControlArray(body, self._all_joints, pb.VELOCITY_CONTROL,
                                         targetVelocities=vel.tolist(), forces=self._servo_force)
        else:
            sliders = self.robot.slider_joints
            vel = eff_rate + (p_start - self._p) / ts
            cl.setJointMotorControlArray(body, sliders, pb.VELOCITY_CONTROL, targetVelocities=vel.tolist(),
                                         forces=[self.blocked_force_n] * 8)
        pos, orn = cl.getBasePositionAndOrientation(body)
        self._body_com = np.array(pos)
        self._body_rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
        dt = s.physics_dt_s
        bullet = python = 0.0
        self._max_pen = 0.0
        passive = self._passive
        clock = time.perf_counter
        self._pen_l = 0.0
        fast = self._fast
        kernels = self._kernels
        if kernels is not None:  # _prescribe_legs_numba has filled _k_feet and _k_legw
            substep = self._substep_compliant_numba
        else:
            substep = self._substep_compliant
        step_sim = pb.stepSimulation
        cid = self.client._client
        for j in range(s.substeps):
            t0 = clock()
            if fast:
                substep(dt, j * dt)
            elif not self._full:
                self._apply_contact_reduced(dt, j * dt)
            elif not self._kinematic:  # hinge springs as joint torques (closed-chain model only)
                js = cl.getJointStates(body, passive)
                q = np.fromiter((j[0] for j in js), float, len(js))
                cl.setJointMotorControlArray(body, passive, pb.TORQUE_CONTROL,
                                             forces=(-(self.robot.spring_matrix @ q)).tolist())
                self._apply_contact(dt)
            else:
                self._apply_contact(dt)
            t1 = clock()
            step_sim(physicsClientId=cid)
            bullet += clock() - t1
            python += t1 - t0
        self.bullet_wall_s += bullet
        self.python_contact_wall_s += python
        self.tick += 1
        self.time_s = self.tick * ts
        if kernels is not None:
            self._fnl = self._k_fn.tolist()          # _state sums them as the python kernel does
            self._ftl = self._k_ft.ravel().tolist()
            self._fn = self._k_fn.copy()
            self._ft = self._k_ft.copy()
            self._e_foot = self._k_e.copy()
            self._foot_force_w = self._k_fw[:, :3].copy()
            self._foot_moment_w = self._k_fw[:, 3:].copy()
            self._body_rot = np.array(self._rot_l).reshape(3, 3)
            self._max_pen = self._pen_l
        elif fast:
            self._fn = np.array(self._fnl)
            self._ft = np.array(self._ftl).reshape(16, 2)
            self._e_foot = np.array(self._el)
            self._foot_force_w = np.array(self._ffl).reshape(4, 3)
            self._foot_moment_w = np.array(self._fml).reshape(4, 3)
            self._body_rot = np.array(self._rot_l).reshape(3, 3)
            self._max_pen = self._pen_l
        if self._full:
            js = cl.getJointStates(body, self._all_joints)
            self._q = np.array([j[0] for j in js])
            motor = np.array([j[3] for j in js])
            qd = np.array([j[1] for j in js])
            sl = self.robot.slider_joints
            self._p, self._v = self._q[sl], qd[sl]
            self._force = self._actuator_forces(motor) if self._kinematic else motor[sl]
        else:  # prescribed legs: the actuator tips follow the command exactly
            self._v = eff_rate
            self._p = clipped.copy()
            self._force = (self._actuator_forces_numba() if self._kernels is not None
                           else self._actuator_forces_prescribed())
        state = self._state()
        self._check_divergence(state)
        return state

    def _feet_world(self) -> np.ndarray:
        """Sole centres D (4, 3) in the world."""
        if self._full:
            return self._foot_kinematics()[0]
        pos, orn = self.client.getBasePositionAndOrientation(self._id)
        rot = np.array(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        o = 12 * LEG_POINTS.index("D")
        feet = np.array(self._xh[1][o:o + 12]).reshape(4, 3) @ rot.T + pos
        feet[:, 2] += self._e_foot  # the compliant sole's rise (world vertical)
        return feet

    def _foot_kinematics(self):
        """Full model: sole centres D (4, 3), rotations (4, 3, 3), link COM (4, 3), velocities v, w (4, 3)."""
        ls = self.client.getLinkStates(self._id, self._foot_links, computeLinkVelocity=1,
                                       computeForwardKinematics=1)
        a = np.array([l[0] + l[4] + l[5] + l[6] + l[7] for l in ls])  # one conversion for all four feet
        rot = _quat_to_matrices(a[:, 6:10])
        d = a[:, 3:6] + rot @ self._d_link
        return d, rot, a[:, 0:3], a[:, 10:13], a[:, 13:16]

    def _apply_contact(self, dt: float) -> None:
        """Full model: corners from the foot links' states, one wrench per foot link in contact."""
        d, rot, com, v, w = self._foot_kinematics()
        rel = (rot @ self._corner_offsets).transpose(0, 2, 1).reshape(16, 3)  # corner - D
        corners = np.repeat(d, 4, axis=0) + rel
        vel = np.repeat(v, 4, axis=0) + _cross(np.repeat(w, 4, axis=0), corners - np.repeat(com, 4, axis=0))
        force = self._contact_forces(corners, vel, corners - self._body_com, self._body_rot, dt)
        if force is None:
            return
        foot_force = force.reshape(4, 4, 3).sum(axis=1)
        foot_moment = _cross(rel, force).reshape(4, 4, 3).sum(axis=1)
        apply_f, apply_t = self.client.applyExternalForce, self.client.applyExternalTorque
        world = self._pb.WORLD_FRAME
        for i in np.nonzero(self._fn.reshape(4, 4).any(axis=1))[0].tolist():
            link = self._foot_links[i]
            apply_f(self._id, link, foot_force[i].tolist(), d[i].tolist(), world)
            apply_t(self._id, link, foot_moment[i].tolist(), world)

    def _apply_contact_reduced(self, dt: float, tau: float) -> None:
        """Reduced model: corners from the base state and the prescribed feet (tau s into the tick);
        the summed wrench of the 16 corners and of the legs' reaction on the base's centre of mass."""
        cl = self.client
        pos, orn = cl.getBasePositionAndOrientation(self._id)
        lin, ang = cl.getBaseVelocity(self._id)
        rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
        phi = np.repeat(self._phi0 + self._dphi * tau, 4)
        dphi = np.repeat(self._dphi, 4)
        cos, sin, sx = np.cos(phi), np.sin(phi), self._sx
        # The sole turns with the lower leg about the hinge axis (-y): x -> x cos(phi) + z sin(phi).
        rel_b = np.column_stack((sx * cos, self._sy, sx * sin))
        rel_rate_b = np.column_stack((-sx * sin * dphi, np.zeros(16), sx * cos * dphi))
        corner_b = np.repeat(self._foot_d0 + self._foot_dd * tau, 4, axis=0) + rel_b
        arm = corner_b @ rot.T                                                     # base COM -> corner, world
        corners = arm + pos
        vel = (np.asarray(lin) + _cross(np.broadcast_to(ang, (16, 3)), arm)
               + (np.repeat(self._foot_dd, 4, axis=0) + rel_rate_b) @ rot.T)
        force = self._contact_forces(corners, vel, arm, rot, dt)
        total = rot @ self._leg_force_b
        moment = rot @ self._leg_moment_b
        box = self._box_corners_b @ rot.T                                          # frame plate corners
        low = box[:, 2] + pos[2] < 0.0
        if low.any():  # a tipped robot rests on its frame: same normal law, kinetic friction
            cp = self.config.contact
            arm_b = box[low]
            v_b = np.asarray(lin) + _cross(np.broadcast_to(ang, arm_b.shape), arm_b)
            depth = -(arm_b[:, 2] + pos[2])
            x = np.minimum(depth / cp.damping_depth_m, 1.0)
            c = cp.corner_fraction * cp.damping_max_n_s_per_m * x * x * (3.0 - 2.0 * x)
            c = np.minimum(c, self.robot.total_mass_kg / (8.0 * dt))  # implicit-Euler bound
            fn_b = np.maximum(cp.corner_fraction * cp.stiffness_si * depth ** cp.force_exponent - c * v_b[:, 2], 0.0)
            speed = np.sqrt(v_b[:, 0] ** 2 + v_b[:, 1] ** 2)
            mu = contact_law.friction_coefficient(speed, cp)
            scale = mu * fn_b / np.maximum(speed, 1e-12)
            f_b = np.column_stack((-scale * v_b[:, 0], -scale * v_b[:, 1], fn_b))
            total = total + f_b.sum(axis=0)
            moment = moment + _cross(arm_b, f_b).sum(axis=0)
        if force is not None:
            total = total + force.sum(axis=0)
            moment = moment + _cross(arm, force).sum(axis=0)
            self._foot_force_w = force.reshape(4, 4, 3).sum(axis=1)
            self._foot_moment_w = _cross(rel_b @ rot.T, force).reshape(4, 4, 3).sum(axis=1)
        else:
            self._foot_force_w[:] = 0.0
            self._foot_moment_w[:] = 0.0
        self._body_rot = rot
        world = self._pb.WORLD_FRAME
        cl.applyExternalForce(self._id, -1, total.tolist(), pos, world)
        cl.applyExternalTorque(self._id, -1, moment.tolist(), world)

    # -- reduced model, compliant feet: the per-sub-step contact in plain Python floats ---------

    def _init_fast_contact(self) -> None:
        """Constants and state of `_substep_compliant` as Python floats and lists (16-element numpy
        arrays cost ~1 us per call each; the contact is ~40 short expressions per corner)."""
        c, s = self.config, self.config.sim
        cp = c.contact
        self._cid = self.client._client
        self._kf = cp.corner_fraction * cp.stiffness_si
        self._ex = cp.force_exponent
        self._dd = cp.damping_depth_m
        self._cm = cp.corner_fraction * cp.damping_max_n_s_per_m
        self._mu_s, self._mu_k = cp.static_friction, cp.kinetic_friction
        self._vs, self._vt = cp.stiction_velocity_m_per_s, cp.friction_velocity_m_per_s
        self._stick_c = s.stick_damping_n_s_per_m
        self._sxl = [float(v) for v in self._sx[:4]]
        self._syl = [float(v) for v in self._sy[:4]]
        # no corner of a sole can reach below its centre D by more than the half-diagonal
        self._sole_reach = math.hypot(cp.foot_length_m / 2, cp.foot_width_m / 2)
        self._box_l = [tuple(float(v) for v in b) for b in self._box_corners_b]
        self._anch = [[0.0, 0.0] for _ in range(16)]
        self._anch_on = [False] * 16
        self._slide_on = [False] * 16
        self._sole = [[0.0, 0.0] for _ in range(16)]
        self._slip = [0.0] * 16
        # the leg's tangential stiffness per corner (the fore-aft one; the leg's lateral stiffness is
        # not modelled, assumed the same), and the ground's own stick spring (not the series value)
        self._kx_corner = self.leg_foot_stiffness_n_per_m[0] / 4.0 if self._compliant else math.inf
        self._cx_corner = self.leg_foot_damping_n_s_per_m[0] / 4.0 if self._compliant else 0.0
        self._dlt = [[0.0, 0.0] for _ in range(16)]  # per corner: sole minus nominal corner (leg deflection)
        self._stick_ground_k = s.stick_stiffness_n_per_m
        self._el = [0.0] * 4
        self._fnl = [0.0] * 16
        self._ftl = [0.0] * 32
        self._ffl = [0.0] * 12           # per foot force, world
        self._fml = [0.0] * 12           # per foot moment about D, world
        self._rot_l = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        self._pen_l = 0.0
        self._newton_max = 0
        if self._kernels is not None:  # the numba kernel's constants and state as arrays
            kn = self._kernels
            prm = np.zeros(kn.P_SIZE)
            for i, v in ((kn.P_KF, self._kf), (kn.P_EX, self._ex), (kn.P_DD, self._dd), (kn.P_CM, self._cm),
                         (kn.P_MU_S, self._mu_s), (kn.P_MU_K, self._mu_k), (kn.P_VS, self._vs),
                         (kn.P_VT, self._vt), (kn.P_KS, self._stick_ground_k), (kn.P_CS, self._stick_c),
                         (kn.P_KX, self._kx_corner), (kn.P_CX, self._cx_corner), (kn.P_KZ, self._leg_kz),
                         (kn.P_CZ, self._leg_cz), (kn.P_REACH, self._sole_reach),
                         (kn.P_MASS, self.robot.total_mass_kg)):
                prm[i] = v
            prm[kn.P_SX:kn.P_SX + 4] = self._sxl
            prm[kn.P_SY:kn.P_SY + 4] = self._syl
            self._k_prm = prm
            self._k_box = np.array(self._box_l)
            self._k_feet = np.zeros((4, 8))      # per foot: D0 (3), dD/dt (3), phi0, dphi (body frame)
            self._k_legw = np.zeros(6)           # legs' reaction force, moment (body frame)
            self._k_corner = np.zeros((16, 7))   # anchor xy, sole xy, leg deflection xy, slip speed
            self._k_flags = np.zeros((16, 2), dtype=bool)  # anchored, sliding
            self._k_e = np.zeros(4)
            self._k_fn = np.zeros(16)
            self._k_ft = np.zeros((16, 2))
            self._k_fw = np.zeros((4, 6))        # per foot force, moment about D (world)

    def _apply_substep_wrench(self, pos, force, moment, work: float, dt: float) -> None:
        """The sub-step's summed ground wrench on the base (world frame, at its centre of mass),
        and the actuators' work on the ground through the prescribed feet, -sum f . R v_rel, for
        the energy audit."""
        pb, cid, bid = self._pb, self._cid, self._id
        self.actuator_work_j += work * dt
        world = pb.WORLD_FRAME
        pb.applyExternalForce(bid, -1, force, pos, world, physicsClientId=cid)
        pb.applyExternalTorque(bid, -1, moment, world, physicsClientId=cid)

    def _substep_compliant_numba(self, dt: float, tau: float) -> None:
        """`_substep_compliant` through the compiled kernel (_kernels.substep_compliant), bit-identical."""
        pb, cid, bid = self._pb, self._cid, self._id
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=cid)
        lin, ang = pb.getBaseVelocity(bid, physicsClientId=cid)
        rot = pb.getMatrixFromQuaternion(orn)
        fx, fy, fz, mx, my, mz, self._pen_l, iterations, work = self._kernels.substep_compliant(
            pos, lin, ang, rot, tau, dt, self._k_prm, self._k_feet, self._k_legw, self._k_box, self._k_corner,
            self._k_flags, self._k_e, self._k_fn, self._k_ft, self._k_fw, self._pen_l)
        if iterations > self._newton_max:
            self._newton_max = iterations
        self._rot_l = rot
        self._apply_substep_wrench(pos, (fx, fy, fz), (mx, my, mz), work, dt)

    def _contact_forces(self, corners, vel, arm, rot, dt: float):
        """Corner forces (16, 3), world, of the paper's law (Eq. 27 normal, stick anchor + mu(v)
        tangential), or None if no corner touches; updates anchors, penetration and _fn, _ft."""
        cp, s = self.config.contact, self.config.sim
        depth = -corners[:, 2]
        touching = depth > 0.0
        if not touching.any():
            self._anchored[:] = False
            self._e_foot[:] = 0.0
            self._fn = np.zeros(16)
            self._ft = np.zeros((16, 2))
            return None
        frac = cp.corner_fraction
        dpos = np.maximum(depth, 0.0)
        spring = frac * cp.stiffness_si * dpos ** cp.force_exponent                 # Eq. 27, k delta^e
        c = frac * contact_law.step(dpos, 0.0, 0.0, cp.damping_depth_m, cp.damping_max_n_s_per_m)
        vz = vel[:, 2]
        if self._compliant:
            fn = self._compliant_normal(depth, vz, dt)
            depth = depth - np.repeat(self._e_foot, 4)                               # the sole rose by e
        else:
            if self._implicit:
                vz = self._implicit_normal_velocity(arm, rot, vz, spring, c, dt)
            fn = np.maximum(spring - c * vz, 0.0) * touching                        # ddelta/dt = -vz
        pen = float(depth.max())
        if pen > self._max_pen:
            self._max_pen = pen
        on = fn > 0.0
        new = on & ~self._anchored
        self._anchor[new] = corners[new, :2]
        self._sliding[new] = False
        self._anchored = on
        ft = np.zeros((16, 2))
        idx = np.nonzero(on)[0]
        if idx.size:
            xy, vxy = corners[idx, :2], vel[idx, :2]
            tang = -self._stick_k * (xy - self._anchor[idx]) - s.stick_damping_n_s_per_m * vxy
            cap = cp.static_friction * fn[idx]
            mag = np.sqrt(np.einsum("ij,ij->i", tang, tang))
            # a sliding corner keeps sliding (the paper's mu(|v|)) until |v| < vt (see _substep_compliant)
            keep = self._sliding[idx] & (np.sqrt(np.einsum("ij,ij->i", vxy, vxy)) >= cp.friction_velocity_m_per_s)
            slide = (mag > cap) | keep
            self._sliding[:] = False
            self._sliding[idx] = slide
            if slide.any():
                speed = np.sqrt(np.einsum("ij,ij->i", vxy[slide], vxy[slide]))
                mu = np.maximum(contact_law.friction_coefficient(speed, cp), cp.kinetic_friction)
                direction = np.where(speed[:, None] > 0.0, -vxy[slide] / np.maximum(speed, 1e-300)[:, None],
                                     tang[slide] / mag[slide, None])
                f_slide = (mu * fn[idx][slide])[:, None] * direction
                tang[slide] = f_slide
                self._anchor[idx[slide]] = xy[slide] + f_slide / self._stick_k
            ft[idx] = tang
        self._fn = fn
        self._ft = ft
        return np.column_stack((ft, fn))

    def _compliant_normal(self, depth0: np.ndarray, vz: np.ndarray, dt: float) -> np.ndarray:
        """Corner normal forces (16,) with each foot massless on its leg's vertical stiffness k_l.

        The sole rises by e >= 0 against the leg (e = 0 in the air); force balance k_l e = sum_i
        Fn_i(delta_i0 - e, rate_i0 - de/dt), Eq. 27 at every corner, with de/dt = (e - e_prev)/dt
        (backward Euler: the foot's first-order dynamics, time constant ~ c / k, is stiff). g(e) is
        increasing in e, solved per foot by Newton from the previous sub-step's e. The body feels
        k_l e, a spring far softer than the contact (series connection), so it is stable explicitly.
        """
        cp = self.config.contact
        frac = cp.corner_fraction
        kf, ex, dd, cm = frac * cp.stiffness_si, cp.force_exponent, cp.damping_depth_m, frac * cp.damping_max_n_s_per_m
        k_l, e_prev = self._leg_kz, self._e_foot
        base_rate = -vz + np.repeat(e_prev, 4) / dt
        e = e_prev.copy()
        for _ in range(self.config.sim.compliance_newton_iterations):
            er = np.repeat(e, 4)
            dp = depth0 - er
            pos = np.maximum(dp, 0.0)
            x = np.minimum(pos / dd, 1.0)
            c = cm * x * x * (3.0 - 2.0 * x)
            spring = kf * pos ** ex
            f = spring + c * (base_rate - er / dt)
            on = (f > 0.0) & (dp > 0.0)
            fsum = (f * on).reshape(4, 4).sum(axis=1)
            slope = ((ex * spring / np.maximum(pos, 1e-12) + c / dt) * on).reshape(4, 4).sum(axis=1)
            e = np.maximum(e - (k_l * e - fsum) / (k_l + slope), 0.0)
        er = np.repeat(e, 4)
        dp = depth0 - er
        pos = np.maximum(dp, 0.0)
        x = np.minimum(pos / dd, 1.0)
        f = kf * pos ** ex + cm * x * x * (3.0 - 2.0 * x) * (base_rate - er / dt)
        self._e_foot = e
        return np.maximum(f, 0.0) * (dp > 0.0)

    def _implicit_normal_velocity(self, arm, rot, vz, spring, c, dt):
        """Corner normal velocities v+ at the end of the sub-step with the damping taken implicitly.

        Rigid-robot approximation (legs servo-locked to the body): the vertical velocities respond to
        vertical corner forces f through A = U U^T, U_i = [1/sqrt(m), (R^T (r_i x z)) / sqrt(I)]
        (m total mass, I the base's principal moments, r_i from the base centre of mass). Backward
        Euler on the damping, f = spring - C v+, gives (1 + dt A C) v+ = v + dt (A spring - g),
        solved with the push-through identity through a 4 x 4 system. As C dt -> inf every damped
        mode is stopped in one sub-step, never reversed (the explicit c dt / m > 2 instability).
        """
        u = self._u
        u[:, 0] = self._inv_sqrt_m[0]
        ang = np.column_stack((arm[:, 1], -arm[:, 0], np.zeros(16)))  # r x z
        u[:, 1:] = (ang @ rot) * self._inv_sqrt_m[1:]
        b = vz + dt * (u @ (u.T @ spring) - self.config.sim.gravity_m_s2)
        cu = c[:, None] * u
        y = np.linalg.solve(self._eye4 + dt * (u.T @ cu), cu.T @ b)
        return b - dt * (u @ y)

    def _points_body(self, pts: dict) -> np.ndarray:
        """(9, 4, 3) LEG_POINTS of the four legs in the body frame from leg-frame points (4, 2) each."""
        out = np.empty((len(LEG_POINTS), 4, 3))
        for i, name in enumerate(LEG_POINTS):
            xy = pts[name]
            out[i, :, 0] = xy[..., 0]
            out[i, :, 1] = 0.0
            out[i, :, 2] = xy[..., 1]
        return out + self._mounts

    def _init_tick_kinematics(self) -> None:
        """Constants of the per-tick leg kinematics (`_prescribe_legs`) as Python floats."""
        kin = self.config.kinematics
        self._kc = (kin._l1, kin._l4, kin._l2, kin._lleg, kin._lm, kin._ln)
        self._kth0 = tuple(float(v) for v in kin._theta0)
        self._kbeta = tuple(float(v) for v in kin._beta)
        self._kside = tuple(float(v) for v in kin._side)
        self._ku = tuple(tuple(float(v) for v in row) for row in kin._u)
        self._ke0 = tuple(tuple(float(v) for v in row) for row in kin._e0)
        self._mnt = tuple(tuple(float(v) for v in row) for row in self._mounts)
        self._pm = tuple(float(v) for v in self._point_mass)
        n = self.layout.points
        ang = {(a, b): math.atan2(float(n[b][1] - n[a][1]), float(n[b][0] - n[a][0]))
               for a, b in (("O", "A1"), ("O", "A2"), ("E", "F"), ("G", "H"), ("A1", "D"), ("A2", "P"))}
        self._n_ang_t = tuple(ang[k] for k in (("O", "A1"), ("O", "A2"), ("E", "F"), ("G", "H"), ("A1", "D"),
                                               ("A2", "P")))
        # the hinge springs' generalised force B^T K B q as sparse rows
        smat = HINGE_MATRIX.T @ np.diag(self.hinge_stiffness) @ HINGE_MATRIX
        self._s_rows = tuple(tuple((j, float(v)) for j, v in enumerate(row) if v != 0.0) for row in smat)
        # the hinge matrix B (9 x 8) and stiffnesses K as sparse rows: delta_h = sum_j B_hj q_j
        pts0 = self._points_body({k: np.broadcast_to(v, (4, 2)) for k, v in self.layout.points.items()})
        flat = pts0.ravel().tolist()                                                 # (9, 4, 3) flattened
        self._xh = [flat, flat]                                                      # t_{k-1}, t_k
        self._jac_l = None

    def _prescribe_legs(self, p_start: np.ndarray, p_end: np.ndarray, ts: float) -> None:
        """Reduced model, once per tick: the feet's path over the tick (D and the sole angle, linear
        in time between the exact closed-chain poses at p_start and p_end) and the legs' reaction
        on the body, -sum m_k a_k and -sum X_k x m_k a_k of the lumped leg points (LEG_POINTS).

        Plain Python floats (the arrays are (4, 2) to (9, 4, 3): numpy's per-call cost dominated);
        the same operations in the same order as LegKinematics.joint_positions and the previous
        numpy code, so the result is bit-identical (arctan2 and arccos stay numpy calls: numpy's
        SIMD versions differ from libm's in the last bit). Also stores, per leg, the analytic
        Jacobians the actuator forces need (`_actuator_forces_prescribed`).
        """
        l1, l4, l2, lleg, lm, ln = self._kc
        th0, beta, u, e0 = self._kth0, self._kbeta, self._ku, self._ke0
        pl = p_end.tolist()
        exl, eyl, cl = [], [], []
        lm2, ln2 = lm ** 2, ln ** 2
        for m in range(8):
            i = m & 1
            p = pl[m]
            ex = e0[i][0] + p * u[i][0]
            ey = e0[i][1] + p * u[i][1]
            d2 = ex * ex + ey * ey
            c = (lm2 + d2 - ln2) / (2.0 * lm * math.sqrt(d2))
            if not abs(c) <= 1.0:  # raises the kinematics' own error naming the actuator
                self.config.kinematics.crank_angles_from_actuators(p_end[0::2], p_end[1::2])
            exl.append(ex)
            eyl.append(ey)
            cl.append(c)
        alpha = (np.arctan2(eyl, exl) + np.array(self._kside * 4) * np.arccos(cl)).tolist()
        two_pi, pi = 2.0 * math.pi, math.pi
        th = [th0[m & 1] + ((alpha[m] - beta[m & 1] - th0[m & 1] + pi) % two_pi - pi) for m in range(8)]
        cos, sin = math.cos, math.sin
        mnt = self._mnt
        # x_next (9, 4, 3) flattened, LEG_POINTS order, body frame: (x, 0, y) + mount
        xn = [0.0] * 108
        lower_x, lower_y, jac, d1s = [], [], [], []
        for leg in range(4):
            t1, t2 = th[2 * leg], th[2 * leg + 1]
            p1, p2 = pl[2 * leg], pl[2 * leg + 1]
            c1, s1, c2, s2 = cos(t1), sin(t1), cos(t2), sin(t2)
            cf, sf = cos(t1 + beta[0]), sin(t1 + beta[0])
            ch, sh = cos(t2 + beta[1]), sin(t2 + beta[1])
            a1x, a1y = l1 * c1, l1 * s1
            dx, dy = a1x + lleg * c2, a1y + lleg * s2
            pts = ((0.0, 0.0), (a1x, a1y), (l4 * c2, l4 * s2), (a1x + l2 * c2, a1y + l2 * s2), (dx, dy),
                   (e0[0][0] + p1 * u[0][0], e0[0][1] + p1 * u[0][1]), (lm * cf, lm * sf),
                   (e0[1][0] + p2 * u[1][0], e0[1][1] + p2 * u[1][1]), (lm * ch, lm * sh))
            mx, my, mz = mnt[leg]
            for k, (x, y) in enumerate(pts):
                o = 12 * k + 3 * leg
                xn[o], xn[o + 1], xn[o + 2] = x + mx, 0.0 + my, y + mz
            lower_x.append(dx - a1x)
            lower_y.append(dy - a1y)
            # d theta_i / d P_i (LegKinematics.crank_angle_derivatives, implicit differentiation)
            d1 = []
            for i, t, ca, sa in ((0, t1, cf, sf), (1, t2, ch, sh)):
                p = pl[2 * leg + i]
                rx = lm * ca - (e0[i][0] + p * u[i][0])
                ry = lm * sa - (e0[i][1] + p * u[i][1])
                phi_t = 2.0 * (rx * -lm * sa + ry * lm * ca)
                phi_p = -2.0 * (rx * u[i][0] + ry * u[i][1])
                d1.append(-phi_p / phi_t)
            j1, j2 = d1
            d1s.append(d1)
            # dX_k/dP1, dX_k/dP2 (leg frame) of the LEG_POINTS
            ja1 = (-a1y * j1, a1x * j1)
            jl2 = (-lleg * s2 * j2, lleg * c2 * j2)
            jac.append((pts, (
                ((0.0, 0.0), (0.0, 0.0)), (ja1, (0.0, 0.0)), ((0.0, 0.0), (-l4 * s2 * j2, l4 * c2 * j2)),
                (ja1, (-l2 * s2 * j2, l2 * c2 * j2)), (ja1, jl2), (u[0], (0.0, 0.0)),
                ((-lm * sf * j1, lm * cf * j1), (0.0, 0.0)), ((0.0, 0.0), u[1]),
                ((0.0, 0.0), (-lm * sh * j2, lm * ch * j2)))))
        xp, xw = self._xh
        acc = [(xn[o] - 2.0 * xw[o] + xp[o]) / (ts * ts) for o in range(108)]
        pm = self._pm
        f0 = f1 = f2 = m0 = m1 = m2 = 0.0
        for r in range(36):
            mk = pm[r >> 2]
            o = 3 * r
            w0, w1, w2 = mk * acc[o], mk * acc[o + 1], mk * acc[o + 2]
            f0 += w0
            f1 += w1
            f2 += w2
            ax, ay, az = xw[o], xw[o + 1], xw[o + 2]
            m0 += ay * w2 - az * w1
            m1 += az * w0 - ax * w2
            m2 += ax * w1 - ay * w0
        self._legf_l = [-f0, -f1, -f2]
        self._legm_l = [-m0, -m1, -m2]
        self._acc_l = acc
        self._jac_l = jac
        self._d1_l = d1s
        self._xh = [xw, xn]
        o = 12 * LEG_POINTS.index("D")
        self._d0_l = [xw[o + 3 * leg:o + 3 * leg + 3] for leg in range(4)]
        self._dd_l = [[(xn[o + 3 * leg + c] - xw[o + 3 * leg + c]) / ts for c in range(3)] for leg in range(4)]
        phi1 = (np.arctan2(lower_y, lower_x)).tolist()
        th2_0 = float(self._theta2_0)
        phi0 = [a + b * ts for a, b in zip(self._phi0_l, self._dphi_l)]
        self._phi0_l = phi0
        self._dphi_l = [(((phi1[leg] - th2_0) + pi) % two_pi - pi - phi0[leg]) / ts for leg in range(4)]
        if not self._fast:  # the vectorised (rigid-leg) contact reads arrays
            self._set_tick_arrays()

    def _init_tick_kernels(self) -> None:
        """Constants and work arrays of the per-tick numba kernels (prescribe_legs, actuator_forces)."""
        kn = self._kernels
        l1, l4, l2, lleg, lm, ln = self._kc
        kin = np.zeros(kn.K_SIZE)
        kin[[kn.K_L1, kn.K_L4, kn.K_L2, kn.K_LLEG, kn.K_LM]] = l1, l4, l2, lleg, lm
        kin[kn.K_LM2], kin[kn.K_LN2] = lm ** 2, ln ** 2
        kin[kn.K_TH0:kn.K_TH0 + 2] = self._kth0
        kin[kn.K_BETA:kn.K_BETA + 2] = self._kbeta
        kin[kn.K_U:kn.K_U + 4] = np.ravel(self._ku)
        kin[kn.K_E0:kn.K_E0 + 4] = np.ravel(self._ke0)
        self._k_kin = kin
        self._k_side8 = np.array(self._kside * 4)
        self._k_mounts = np.array(self._mnt)
        self._k_pm = np.array(self._pm)
        self._k_nang = np.array(self._n_ang_t)
        width = max(len(row) for row in self._s_rows)
        self._k_s_idx = np.zeros((8, width), dtype=np.int64)
        self._k_s_val = np.zeros((8, width))
        self._k_s_cnt = np.array([len(row) for row in self._s_rows], dtype=np.int64)
        for r, row in enumerate(self._s_rows):
            for n, (j, v) in enumerate(row):
                self._k_s_idx[r, n], self._k_s_val[r, n] = j, v
        self._k_xh = np.array(self._xh)                 # (2, 108): LEG_POINTS at t_{k-1}, t_k
        self._xh = self._k_xh                           # _state and _feet_world read row 1
        self._k_ex, self._k_ey, self._k_c = np.zeros(8), np.zeros(8), np.zeros(8)
        self._k_acc = np.zeros(108)
        self._k_pts = np.zeros((4, 9, 2))
        self._k_jac = np.zeros((4, 6, 2))
        self._k_d1 = np.zeros((4, 2))
        self._k_lower = np.zeros((2, 4))                # D - A1: x row, y row (contiguous for numpy's atan2)
        self._k_force = np.zeros(8)
        self._k_feet[:, 0:3] = self._d0_l
        self._k_feet[:, 3:6] = self._dd_l
        self._k_feet[:, 6] = self._phi0_l
        self._k_feet[:, 7] = self._dphi_l

    def _prescribe_legs_numba(self, p_end: np.ndarray, ts: float) -> None:
        """`_prescribe_legs` through the numba kernels, bit-identical: numpy's arctan2 and arccos
        stay numpy calls between them (numpy's SIMD versions differ from libm's in the last bit)."""
        kn = self._kernels
        ex, ey, c = self._k_ex, self._k_ey, self._k_c
        if not kn.crank_cosines(p_end, self._k_kin, ex, ey, c):
            self.config.kinematics.crank_angles_from_actuators(p_end[0::2], p_end[1::2])  # raises, naming it
        alpha = np.arctan2(ey, ex) + self._k_side8 * np.arccos(c)
        kn.prescribe_legs(alpha, p_end, self._k_kin, self._k_mounts, self._k_pm, ts, self._k_xh, self._k_acc,
                          self._k_pts, self._k_jac, self._k_d1, self._k_lower, self._k_legw, self._k_feet)
        phi1 = np.arctan2(self._k_lower[1], self._k_lower[0])
        kn.advance_sole_angles(phi1, float(self._theta2_0), ts, self._k_feet)

    def _actuator_forces_numba(self) -> np.ndarray:
        """`_actuator_forces_prescribed` through the numba kernel, bit-identical."""
        out = self._k_force
        self._kernels.actuator_forces(self._rot_l, self.config.sim.gravity_m_s2, self._k_fw, self._k_acc, self._k_pm,
                                      self._k_nang, self._k_s_idx, self._k_s_val, self._k_s_cnt, self._p_cmd,
                                      self._k_pts, self._k_jac, self._k_d1, self._k_kin, out)
        return out.copy()

    def _set_tick_lists(self) -> None:
        """The per-tick constants of the prescribed feet and legs' reaction as Python floats."""
        self._d0_l = self._foot_d0.tolist()
        self._dd_l = self._foot_dd.tolist()
        self._phi0_l = self._phi0.tolist()
        self._dphi_l = self._dphi.tolist()
        self._legf_l = self._leg_force_b.tolist()
        self._legm_l = self._leg_moment_b.tolist()

    def _set_tick_arrays(self) -> None:
        """The per-tick constants as numpy arrays (the vectorised rigid-leg contact path)."""
        self._foot_d0 = np.array(self._d0_l)
        self._foot_dd = np.array(self._dd_l)
        self._phi0 = np.array(self._phi0_l)
        self._dphi = np.array(self._dphi_l)
        self._leg_force_b = np.array(self._legf_l)
        self._leg_moment_b = np.array(self._legm_l)

    def _actuator_forces_prescribed(self) -> np.ndarray:
        """Reduced model: the force each actuator exerts along the prescribed motion, by virtual work,

            tau = sum_k m_k J_k^T (a_k - g) + K(p) - J_D^T F_D - (d phi / dp) M_D        (cf. Eq. 18)

        over the lumped leg points (J_k = dX_k/dp, a_k their accelerations, g in the body frame),
        the hinge springs K(p) = B^T K B q through the chain's coordinates, and the ground's force
        F_D and moment M_D (about the hinge axis) on the foot, all in the leg plane.

        J_k, dq/dp and dphi/dp are analytic (d theta_i / d P_i of LegKinematics.crank_angle_derivatives
        through the closed-form joint positions; angle rates (v x dv) / |v|^2), Python floats. The
        earlier forward differences (h = 1e-7 m) differed from them by their truncation error,
        ~h / (2 * 1.6e-4 m) relative, i.e. up to ~1e-4 of the force (measured max 2e-6 N on ~5e-3 N).
        """
        if self._fast:
            rot, ff, fm = self._rot_l, self._ffl, self._fml
        else:
            rot = self._body_rot.ravel().tolist()
            ff, fm = self._foot_force_w.ravel().tolist(), self._foot_moment_w.ravel().tolist()
        g = self.config.sim.gravity_m_s2
        gx, gz = rot[6] * -g, rot[8] * -g                                          # R^T (0, 0, -g), x and z
        acc, pm, n_ang, s_rows = self._acc_l, self._pm, self._n_ang_t, self._s_rows
        atan2, pi, two_pi = math.atan2, math.pi, 2.0 * math.pi
        n01, n02, nef, ngh, nlo, ncp = n_ang
        pc = self._p_cmd.tolist()
        out = []
        for leg in range(4):
            pts, jk = self._jac_l[leg]
            _, (a1x, a1y), (a2x, a2y), (ppx, ppy), (dx, dy), (ex_, ey_), (fx_, fy_), (gx_, gy_), (hx, hy) = pts
            ja1, jp2, jd2, ja2, jf, jh = jk[1][0], jk[3][1], jk[4][1], jk[2][1], jk[6][0], jk[8][1]
            j1, j2 = self._d1_l[leg]
            u0, u1 = self._ku
            # the chain's coordinates q (leg_tree_coordinates order) and their rates dq/dP1, dq/dP2:
            # angle(v) turns at (v x dv) / |v|^2; OA1 at dtheta1, OA2 and A1D at dtheta2
            c1 = (atan2(a1y, a1x) - n01 + pi) % two_pi - pi
            c2 = (atan2(a2y, a2x) - n02 + pi) % two_pi - pi
            lo = (atan2(dy - a1y, dx - a1x) - nlo + pi) % two_pi - pi
            vx, vy = fx_ - ex_, fy_ - ey_
            ef = (atan2(vy, vx) - nef + pi) % two_pi - pi
            d_ef = (vx * (jf[1] - u0[1]) - vy * (jf[0] - u0[0])) / (vx * vx + vy * vy)
            vx, vy = hx - gx_, hy - gy_
            gh = (atan2(vy, vx) - ngh + pi) % two_pi - pi
            d_gh = (vx * (jh[1] - u1[1]) - vy * (jh[0] - u1[0])) / (vx * vx + vy * vy)
            vx, vy = ppx - a2x, ppy - a2y
            cp = (atan2(vy, vx) - ncp + pi) % two_pi - pi
            n2 = vx * vx + vy * vy
            d_cp1 = (vx * ja1[1] - vy * ja1[0]) / n2
            d_cp2 = (vx * (jp2[1] - ja2[1]) - vy * (jp2[0] - ja2[0])) / n2
            q = (pc[2 * leg], ef, pc[2 * leg + 1], gh, c1, lo - c1, c2, cp - c2)
            sq = [sum(v * q[j] for j, v in row) for row in s_rows]                  # B^T K B q
            spring1 = sq[0] + d_ef * sq[1] + j1 * sq[4] - j1 * sq[5] + d_cp1 * sq[7]
            spring2 = sq[2] + d_gh * sq[3] + j2 * sq[5] + j2 * sq[6] + (d_cp2 - j2) * sq[7]
            o = 3 * leg
            rel = [(acc[12 * k + o] - gx, acc[12 * k + o + 2] - gz) for k in range(9)]
            inertial1 = (pm[1] * (ja1[0] * rel[1][0] + ja1[1] * rel[1][1])
                         + pm[3] * (ja1[0] * rel[3][0] + ja1[1] * rel[3][1])
                         + pm[4] * (ja1[0] * rel[4][0] + ja1[1] * rel[4][1])
                         + pm[5] * (u0[0] * rel[5][0] + u0[1] * rel[5][1])
                         + pm[6] * (jf[0] * rel[6][0] + jf[1] * rel[6][1]))
            inertial2 = (pm[2] * (ja2[0] * rel[2][0] + ja2[1] * rel[2][1])
                         + pm[3] * (jp2[0] * rel[3][0] + jp2[1] * rel[3][1])
                         + pm[4] * (jd2[0] * rel[4][0] + jd2[1] * rel[4][1])
                         + pm[7] * (u1[0] * rel[7][0] + u1[1] * rel[7][1])
                         + pm[8] * (jh[0] * rel[8][0] + jh[1] * rel[8][1]))
            f0, f1, f2 = ff[o], ff[o + 1], ff[o + 2]
            fbx = f0 * rot[0] + f1 * rot[3] + f2 * rot[6]                              # R^T F_D
            fbz = f0 * rot[2] + f1 * rot[5] + f2 * rot[8]
            m_hinge = -(fm[o] * rot[1] + fm[o + 1] * rot[4] + fm[o + 2] * rot[7])      # about -y
            # the sole's angle phi = angle(D - A1) turns at dtheta2 (d/dP1 = 0)
            out.append(inertial1 + spring1 - (ja1[0] * fbx + ja1[1] * fbz))
            out.append(inertial2 + spring2 - (jd2[0] * fbx + jd2[1] * fbz) - j2 * m_hinge)
        return np.array(out)

    def _tree_coordinates(self, p_cmd: np.ndarray) -> np.ndarray:
        """Joint coordinates of the full model's driven tree (32) at actuator displacements (8,)."""
        return leg_tree_coordinates(self.config.kinematics, p_cmd[0::2], p_cmd[1::2],
                                    self.layout).reshape(-1)

    def _actuator_forces(self, motor: np.ndarray) -> np.ndarray:
        """Actuator forces (8,) by virtual work: F = G^T tau_servo + G_h^T B^T K B q, G = dq/dp.

        The servos do the work the actuators do in the closed chain; the hinge springs are not in
        the tree, so their generalised force is added through the full chain's coordinates q(p).
        Full model only; the reduced model has `_actuator_forces_prescribed`.
        """
        kin, lay, h = self.config.kinematics, self.layout, 1e-7
        p1, p2 = self._p[0::2], self._p[1::2]
        stack1 = np.stack([p1, p1 + h, p1])
        stack2 = np.stack([p2, p2, p2 + h])
        q = leg_tree_coordinates(kin, stack1, stack2, lay)           # (3, 4, 8): q0, q(p1 + h), q(p2 + h)
        g1, g2 = (q[1] - q[0]) / h, (q[2] - q[0]) / h                # (4, 8)
        delta = q[0] @ HINGE_MATRIX.T                                 # (4, 9) hinge angles
        spring_q = (delta * self.hinge_stiffness) @ HINGE_MATRIX      # (4, 8) B^T K delta
        tau = motor.reshape(4, 8) + spring_q
        return np.stack([np.sum(g1 * tau, axis=1), np.sum(g2 * tau, axis=1)], axis=1).reshape(-1)

    # -- state ---------------------------------------------------------------------------------

    def foot_positions_leg_m(self) -> np.ndarray:
        """(4, 2) sole centres D in each leg's frame (x forward, y up, origin O), from the bodies' poses."""
        cl = self.client
        pos, orn = cl.getBasePositionAndOrientation(self._id)
        rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
        d = self._feet_world()
        body = (d - np.array(pos)) @ rot - self.robot.mounts_m
        return body[:, [0, 2]]

    def _state(self) -> SimState:
        cl = self.client
        pos, orn = cl.getBasePositionAndOrientation(self._id)
        lin, ang = cl.getBaseVelocity(self._id)
        x, y, z, w = orn
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        if self._fast:  # the same values and operations as below, fewer calls
            o = 12 * LEG_POINTS.index("D")
            rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
            feet = np.array(self._xh[1][o:o + 12]).reshape(4, 3) @ rot.T + pos
            feet[:, 2] += self._e_foot
            fnl, ftl = self._fnl, self._ftl
            fn_foot = [fnl[k] + fnl[k + 1] + fnl[k + 2] + fnl[k + 3] for k in range(0, 16, 4)]
            ft_foot = [[ftl[k + c] + ftl[k + 2 + c] + ftl[k + 4 + c] + ftl[k + 6 + c] for c in (0, 1)]
                       for k in range(0, 32, 8)]
            return SimState(
                time_s=self.time_s, tick=self.tick, position_m=np.array(pos), orientation_xyzw=np.array(orn),
                linear_velocity_m_s=np.array(lin), angular_velocity_rad_s=np.array(ang), yaw_rad=yaw,
                actuator_position_m=self._p.copy(), actuator_velocity_m_s=self._v.copy(),
                actuator_force_n=self._force.copy(), foot_position_m=feet,
                foot_normal_force_n=np.array(fn_foot), foot_tangential_force_n=np.array(ft_foot),
                max_penetration_m=self._max_pen, clamped_rate_count=self._clamped)
        feet = self._feet_world()
        return SimState(
            time_s=self.time_s, tick=self.tick, position_m=np.array(pos), orientation_xyzw=np.array(orn),
            linear_velocity_m_s=np.array(lin), angular_velocity_rad_s=np.array(ang), yaw_rad=yaw,
            actuator_position_m=self._p.copy(), actuator_velocity_m_s=self._v.copy(),
            actuator_force_n=self._force.copy(), foot_position_m=feet,
            foot_normal_force_n=self._fn.reshape(4, 4).sum(axis=1),
            foot_tangential_force_n=self._ft.reshape(4, 4, 2).sum(axis=1),
            max_penetration_m=self._max_pen, clamped_rate_count=self._clamped)

    def _check_divergence(self, st: SimState) -> None:
        s, cp = self.config.sim, self.config.contact
        # fast path: all finite and well inside the limits (the checks below raise with the details)
        vals = st.position_m.tolist() + st.orientation_xyzw.tolist() + st.actuator_position_m.tolist()
        lx, ly, lz = st.linear_velocity_m_s.tolist()
        speed2 = lx * lx + ly * ly + lz * lz
        isfinite = math.isfinite
        if (all(isfinite(v) for v in vals) and isfinite(speed2) and speed2 < (0.999 * s.diverge_speed_m_s) ** 2
                and st.max_penetration_m <= s.diverge_penetration_factor * cp.damping_depth_m):
            return
        for name, value in (("position_m", st.position_m), ("orientation_xyzw", st.orientation_xyzw),
                            ("linear_velocity_m_s", st.linear_velocity_m_s),
                            ("actuator_position_m", st.actuator_position_m)):
            if not np.all(np.isfinite(value)):
                raise SimDivergedError(st.tick, name, value)
        limit = s.diverge_penetration_factor * cp.damping_depth_m
        if st.max_penetration_m > limit:
            raise SimDivergedError(st.tick, f"penetration_m (limit {limit:g})", st.max_penetration_m)
        speed = float(np.linalg.norm(st.linear_velocity_m_s))
        if speed > s.diverge_speed_m_s:
            raise SimDivergedError(st.tick, f"body speed_m_s (limit {s.diverge_speed_m_s:g})", speed)
