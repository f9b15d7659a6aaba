"""One leg lifted, as an independent pybullet closed-chain model: a check of the Lagrangian leg.

The body is held (fixed base), the foot off the ground, gravity along the leg frame's -y; Bullet's
world is the leg frame (x forward, y up, hinge axes along z). The leg's eight links
(model.body.LEG_LINKS) are a Featherstone tree whose three loops (F, H, P) are closed by
JOINT_POINT2POINT constraints; every link carries the mass, centre of mass and in-plane inertia
of its plates (config/leg.yaml `leg_dynamics`), each slider the piezo's effective tip mass. Each
step, from the joint angles, the nine Table 3 hinge springs act as joint torques -B^T K B q
(model.body.HINGE_MATRIX B); in mode 'piezo' the series spring k_piezo pulls each slider toward
its command, in mode 'free' nothing does. `measure(leg, mode, run)` finds the foot's static
stiffness (+-probe forces) and the natural frequencies (free vibration spectra), to be held
against pliobot_sim.model.leg_dynamics, whose Lagrangian this model does not use
(test/sim/test_lifted_leg.py; `python -m pliobot_sim.validation.lifted_leg_compare [--figure
PATH] [--sweep]` prints the comparison). docs/model.md gives the model's history and numerics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.params import (
    config_files,
    declared_in,
    from_params,
    load_params,
    param,
    require_range,
)
from pliobot_sim.bullet import connect, pb
from pliobot_sim.model import hinge as hinge_model
from pliobot_sim.model import piezo as piezo_model
from pliobot_sim.model.body import (
    COUPLER,
    CRANK1,
    CRANK2,
    HINGE_MATRIX,
    LINK_EF,
    LINK_GH,
    LINKS_PER_LEG,
    LOWER_LEG,
    SLIDER1,
    SLIDER2,
    hinge_stiffness_vector,
    leg_layout,
    leg_tree_coordinates,
)
from pliobot_sim.model.kinematics import LegKinematics
from pliobot_sim.model.leg_dynamics import LegDynamicsParams
from pliobot_sim.validation.spectra import merge_peaks_hz, spectral_peaks_hz

MODES = ("piezo", "free")
PARENTS = {
    SLIDER1: None,
    LINK_EF: SLIDER1,
    SLIDER2: None,
    LINK_GH: SLIDER2,
    CRANK1: None,
    LOWER_LEG: CRANK1,
    CRANK2: None,
    COUPLER: CRANK2,
}
LOOP_CLOSURES = ((LINK_EF, "F", CRANK1), (LINK_GH, "H", CRANK2), (COUPLER, "P", LOWER_LEG))
"""(link, point, other link): the point both links carry, which Bullet must keep together."""
SLIDERS = (SLIDER1, SLIDER2)


@dataclass(frozen=True)
@declared_in("lifted_leg", "lifted_leg.solver")
class SolverParams:
    """Bullet solver settings (config/lifted_leg.yaml, section `lifted_leg.solver`)."""

    solver_iterations: int = param(
        "Bullet's solver iterations per step, which close the three loops.", 1, 100000
    )
    constraint_erp: float = param(
        "The error reduction per step of each loop-closure constraint.", 0.0, 1.0, low_open=True
    )
    constraint_max_force_n: float = param(
        "The cap of each loop-closure constraint's force.", 0.0, low_open=True
    )
    min_inertia_kg_m2: float = param(
        "The inertia floor of every link (the sliders are point masses).", 0.0, low_open=True
    )


def _run_params(mode: str) -> type:
    """The declared step and measurement settings of actuator mode `mode` (one class per mode:
    each section of config/lifted_leg.yaml has its own values; the declarations are these)."""

    @dataclass(frozen=True)
    @declared_in("lifted_leg", f"lifted_leg.{mode}")
    class RunParams:
        physics_dt_s: float = param("The physics step.", 0.0, 1e-2, low_open=True)
        probe_force_n: float = param(
            "The +- foot force whose deflections give the static stiffness.",
            0.0,
            1.0,
            low_open=True,
        )
        settle_damping_n_s_per_m: float = param(
            "The viscous damper on each slider while settling (off while recording).", 0.0
        )
        settle_time_s: float = param(
            "The time each settle runs, at least one step.", 0.0, low_open=True
        )
        record_time_s: float = param(
            "The time each free vibration is recorded, at least 16 steps.", 0.0, low_open=True
        )

        def __post_init__(self):
            require_range(f"lifted_leg.{mode}.settle_time_s", self.settle_time_s, self.physics_dt_s)
            require_range(
                f"lifted_leg.{mode}.record_time_s", self.record_time_s, 16 * self.physics_dt_s
            )

    RunParams.__name__ = RunParams.__qualname__ = f"{mode.capitalize()}RunParams"
    return RunParams


RUN_PARAMS = {mode: _run_params(mode) for mode in MODES}
"""The run settings' class of each actuator mode (config/lifted_leg.yaml, `lifted_leg.<mode>`)."""


def load_lifted_leg_params(paths=None) -> tuple[SolverParams, dict]:
    """(solver settings, {mode: run settings}) from config/lifted_leg.yaml (or the given files)."""
    params = load_params(paths or config_files("lifted_leg"))
    runs = {
        mode: from_params(cls, params, f"lifted_leg.{mode}") for mode, cls in RUN_PARAMS.items()
    }
    return from_params(SolverParams, params, "lifted_leg.solver"), runs


@dataclass
class LiftedLegMeasurement:
    """What `measure` found (SI, leg frame)."""

    mode: str
    physics_dt_s: float
    actuator_cmd_m: np.ndarray  # (2,) commanded P1, P2
    equilibrium_actuator_m: np.ndarray  # (2,) slider positions at rest under gravity
    equilibrium_foot_m: np.ndarray  # (2,) foot D at rest under gravity
    foot_stiffness_n_per_m: np.ndarray  # (2, 2) dF_D = K dD, from +-probe forces along x and y
    natural_frequencies_hz: np.ndarray  # ascending, spectral peaks of the two free vibrations
    time_s: np.ndarray  # (N,) of the free vibrations
    release_foot_m: np.ndarray  # (2, N, 2) foot D - equilibrium, released from an x / y deflection
    max_loop_error_m: (
        float  # largest loop-closure gap: every recorded step and the end of every settle
    )


class LiftedLeg:
    """One leg on a fixed body in a pybullet world of its own (a BulletClient, DIRECT)."""

    def __init__(
        self,
        kinematics: LegKinematics,
        leg_dynamics: LegDynamicsParams,
        hinge_stiffness_nm_per_rad: dict[str, float],
        piezo_mass_kg: float,
        piezo_series_stiffness_n_per_m: float,
        solver: SolverParams,
    ):
        self._pb = pb
        self.client = connect(pb.DIRECT)
        self.kinematics = kinematics
        self.solver = solver
        self.gravity_m_per_s2 = float(leg_dynamics.gravity_m_per_s2)
        self.k_piezo_n_per_m = float(piezo_series_stiffness_n_per_m)
        self.layout = layout = leg_layout(kinematics, leg_dynamics, piezo_mass_kg)
        # leg_layout's links are thin rods (m l^2 / 12); the leg's links are plates of the link
        # width w in the leg plane, m (l^2 + w^2) / 12 per segment, as leg_dynamics has them.
        # Every segment of a link adds its m w^2 / 12, i.e. the link's rod mass times w^2 / 12.
        rod_mass = layout.link_mass_kg.copy()
        rod_mass[LOWER_LEG] -= leg_dynamics.foot_mass_kg
        rod_mass[list(SLIDERS)] = 0.0
        self.link_inertia_kg_m2 = np.maximum(
            layout.link_inertia + rod_mass * leg_dynamics.link_width_m**2 / 12.0,
            solver.min_inertia_kg_m2,
        )
        self.spring_matrix = (
            HINGE_MATRIX.T
            @ np.diag(hinge_stiffness_vector(hinge_stiffness_nm_per_rad))
            @ HINGE_MATRIX
        )
        # Points as offsets from their link's centre of mass: getLinkState's centre-of-mass pose is
        # double precision, its link-frame position is not (errors ~2e-11 m, float32 rounding).
        self._foot_local = self.local_point(LOWER_LEG, "D")
        self._closure_local = [
            (a, self.local_point(a, p), b, self.local_point(b, p)) for a, p, b in LOOP_CLOSURES
        ]
        self.combined_inertia_call = False
        """True reproduces the inertia lost in one combined changeDynamics call (docs/model.md): for
        `_sweep` only."""
        self.body_id = None
        self.mode = None
        self.physics_dt_s = None
        self.actuator_cmd_m = np.zeros(2)

    @classmethod
    def from_config(cls, solver: SolverParams | None = None) -> LiftedLeg:
        """From config/leg.yaml, hinges.yaml, piezo.yaml (physics) and lifted_leg.yaml (solver)."""
        params = load_params(config_files("leg"))
        piezo_params = piezo_model.load_piezo_params()
        if solver is None:
            solver = load_lifted_leg_params()[0]
        return cls(
            LegKinematics.from_config(params),
            LegDynamicsParams.from_params(params),
            hinge_model.hinge_stiffnesses_nm_per_rad(hinge_model.load_hinge_params()),
            piezo_model.mass_kg(piezo_params),
            piezo_model.series_stiffness_n_per_m(piezo_params),
            solver,
        )

    # -- the world -----------------------------------------------------------------------------

    def reset(self, mode: str, physics_dt_s: float, actuator_cmd_m=(0.0, 0.0)) -> None:
        """Build the leg at the exact closed-chain pose of `actuator_cmd_m`, at rest, motors off."""
        if mode not in MODES:
            raise ValueError(f"argument 'mode' must be one of {MODES}, got {mode!r}")
        pb, cl, lay, s = self._pb, self.client, self.layout, self.solver
        cl.resetSimulation()
        cl.setGravity(0.0, -self.gravity_m_per_s2, 0.0)
        # solverResidualThreshold 0: never stop early (the default 1e-7 is large next to uN loads).
        cl.setPhysicsEngineParameter(
            fixedTimeStep=physics_dt_s,
            numSubSteps=0,
            numSolverIterations=s.solver_iterations,
            erp=s.constraint_erp,
            globalCFM=0.0,
            solverResidualThreshold=0.0,
            deterministicOverlappingPairs=1,
        )
        n = LINKS_PER_LEG
        positions, parents, types, axes = [], [], [], []
        for k in range(n):
            parent = PARENTS[k]
            origin = lay.link_origin_leg[k] - (
                0.0 if parent is None else lay.link_origin_leg[parent]
            )
            positions.append([*origin, 0.0])
            parents.append(
                0 if parent is None else parent + 1
            )  # pybullet: 0 = base, link i -> i + 1
            if k in SLIDERS:
                types.append(pb.JOINT_PRISMATIC)
                axes.append([*lay.actuator_axes[SLIDERS.index(k)], 0.0])
            else:
                types.append(pb.JOINT_REVOLUTE)
                axes.append([0.0, 0.0, 1.0])
        self.body_id = body = cl.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=-1,
            basePosition=[0.0, 0.0, 0.0],
            linkMasses=[float(m) for m in lay.link_mass_kg],
            linkCollisionShapeIndices=[-1] * n,
            linkVisualShapeIndices=[-1] * n,
            linkPositions=positions,
            linkOrientations=[[0, 0, 0, 1]] * n,
            linkInertialFramePositions=[
                [*(lay.link_com_leg[k] - lay.link_origin_leg[k]), 0.0] for k in range(n)
            ],
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=parents,
            linkJointTypes=types,
            linkJointAxis=axes,
            useMaximalCoordinates=0,
        )
        for k in range(n):
            inertia = [float(self.link_inertia_kg_m2[k])] * 3
            if self.combined_inertia_call:
                cl.changeDynamics(
                    body, k, localInertiaDiagonal=inertia, linearDamping=0.0, angularDamping=0.0
                )
                continue
            cl.changeDynamics(
                body,
                k,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                maxJointVelocity=1e4,
            )
            # A call of its own: in the call above pybullet 3.2.7 would ignore it (docs/model.md).
            cl.changeDynamics(body, k, localInertiaDiagonal=inertia)
        if not self.combined_inertia_call:
            self.check_inertia()
        cl.setJointMotorControlArray(body, list(range(n)), pb.VELOCITY_CONTROL, forces=[0.0] * n)
        for a, la, b, lb in self._closure_local:
            # createConstraint frames are relative to each link's centre of mass.
            cid = cl.createConstraint(
                body, a, body, b, pb.JOINT_POINT2POINT, [0, 0, 0], la.tolist(), lb.tolist()
            )
            cl.changeConstraint(cid, maxForce=s.constraint_max_force_n, erp=s.constraint_erp)
        self.actuator_cmd_m = np.asarray(actuator_cmd_m, float).copy()
        q0 = leg_tree_coordinates(
            self.kinematics, self.actuator_cmd_m[0], self.actuator_cmd_m[1], lay
        )
        for k in range(n):
            cl.resetJointState(body, k, float(q0[k]), 0.0)
        self.mode, self.physics_dt_s = mode, float(physics_dt_s)

    def check_inertia(self) -> None:
        """Raise RuntimeError unless Bullet holds every link's inertia as given."""
        for k in range(LINKS_PER_LEG):
            held = self.client.getDynamicsInfo(self.body_id, k)[2]
            if not np.allclose(held, self.link_inertia_kg_m2[k], rtol=1e-9, atol=0.0):
                raise RuntimeError(
                    f"link {k}: pybullet holds inertia {held}, not {self.link_inertia_kg_m2[k]!r}"
                )

    # -- state ---------------------------------------------------------------------------------

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Tree coordinates q (8,) and rates, model.body.LEG_LINKS order (sliders in m, the rest in
        rad)."""
        states = self.client.getJointStates(self.body_id, range(LINKS_PER_LEG))
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def actuator_position_m(self) -> np.ndarray:
        q, _ = self.joint_state()
        return q[list(SLIDERS)]

    def local_point(self, link: int, point: str) -> np.ndarray:
        """Point `point` (a layout.points name) relative to the centre of mass of `link`, (3,)."""
        return np.array([*(self.layout.points[point] - self.layout.link_com_leg[link]), 0.0])

    def world_point(self, link: int, local: np.ndarray) -> np.ndarray:
        """Bullet's world position (3,) of a point given relative to the centre of mass of
        `link`."""
        return self._frame_point(
            self.client.getLinkState(self.body_id, link, computeForwardKinematics=True), local
        )

    def _frame_point(self, link_state, local: np.ndarray) -> np.ndarray:
        rot = np.array(self.client.getMatrixFromQuaternion(link_state[1])).reshape(3, 3)
        return np.asarray(link_state[0]) + rot @ local

    def foot_position_m(self) -> np.ndarray:
        """Foot D (leg frame x, y) from Bullet's pose of the lower leg."""
        return self.world_point(LOWER_LEG, self._foot_local)[:2]

    def loop_error_m(self) -> float:
        """Largest distance between the two links' copies of a loop-closure point."""
        return self._foot_and_loop_error()[1]

    def _foot_and_loop_error(self) -> tuple[np.ndarray, float]:
        states = self.client.getLinkStates(
            self.body_id, list(range(LINKS_PER_LEG)), computeForwardKinematics=True
        )
        gap = max(
            float(
                np.linalg.norm(self._frame_point(states[a], la) - self._frame_point(states[b], lb))
            )
            for a, la, b, lb in self._closure_local
        )
        return self._frame_point(states[LOWER_LEG], self._foot_local)[:2], gap

    # -- stepping ------------------------------------------------------------------------------

    def step(self, foot_force_n=(0.0, 0.0), slider_damping_n_s_per_m: float = 0.0) -> None:
        """One physics step: hinge springs, piezo springs ('piezo'), damper, foot force, then
        Bullet."""
        pb, cl = self._pb, self.client
        q, qd = self.joint_state()
        tau = -self.spring_matrix @ q
        for i, k in enumerate(SLIDERS):
            if self.mode == "piezo":
                tau[k] -= self.k_piezo_n_per_m * (q[k] - self.actuator_cmd_m[i])
            tau[k] -= slider_damping_n_s_per_m * qd[k]
        cl.setJointMotorControlArray(
            self.body_id, list(range(LINKS_PER_LEG)), pb.TORQUE_CONTROL, forces=tau.tolist()
        )
        if foot_force_n[0] or foot_force_n[1]:
            d = self.foot_position_m()
            cl.applyExternalForce(
                self.body_id,
                LOWER_LEG,
                [float(foot_force_n[0]), float(foot_force_n[1]), 0.0],
                [float(d[0]), float(d[1]), 0.0],
                pb.WORLD_FRAME,
            )
        cl.stepSimulation()

    def run(
        self, duration_s: float, foot_force_n=(0.0, 0.0), slider_damping_n_s_per_m: float = 0.0
    ) -> None:
        """Step for `duration_s` under a constant foot force and slider damper."""
        for _ in range(int(round(duration_s / self.physics_dt_s))):
            self.step(foot_force_n, slider_damping_n_s_per_m)

    def record(self, duration_s: float) -> tuple[np.ndarray, float]:
        """Step for `duration_s`, unforced and undamped: the foot position after every step (N, 2)
        and the largest loop-closure gap seen at any of them."""
        trace = np.empty((int(round(duration_s / self.physics_dt_s)), 2))
        worst = 0.0
        for i in range(len(trace)):
            self.step()
            trace[i], gap = self._foot_and_loop_error()
            worst = max(worst, gap)
        return trace, worst

    def reduced_mass_matrix(self, actuator_m=(0.0, 0.0), h_m: float = 1e-7) -> np.ndarray:
        """Bullet's mass matrix of the built tree, reduced to (P1, P2) by the closed chain:
        G^T M_tree G with G = dq/dp (central differences of model.body.leg_tree_coordinates)."""
        p = np.asarray(actuator_m, float)
        cols = []
        for e in np.eye(2) * h_m:
            cols.append(
                (
                    leg_tree_coordinates(self.kinematics, *(p + e), self.layout)
                    - leg_tree_coordinates(self.kinematics, *(p - e), self.layout)
                )
                / (2 * h_m)
            )
        g = np.column_stack(cols)
        q = leg_tree_coordinates(self.kinematics, p[0], p[1], self.layout)
        m_tree = np.array(self.client.calculateMassMatrix(self.body_id, [float(v) for v in q]))
        return g.T @ m_tree @ g

    def close(self) -> None:
        self.client.disconnect()


# -- measurements --------------------------------------------------------------------------------


def measure(leg: LiftedLeg, mode: str, run, actuator_cmd_m=(0.0, 0.0)) -> LiftedLegMeasurement:
    """Static foot stiffness and natural frequencies of the lifted leg in `mode`.

    Statics: settle (slider damper on) under gravity, then under +-probe force along x and along y;
    column j of the compliance is (D(+F e_j) - D(-F e_j)) / 2F (central: the gravity load and the
    quadratic terms cancel), K = compliance^-1. Dynamics: from the settled -F deflection along x,
    and again along y, release (force and damper off, nothing else damps) and record the foot;
    the natural frequencies are the spectral peaks of the released coordinate in both records."""
    leg.reset(mode, run.physics_dt_s, actuator_cmd_m)
    f, c = run.probe_force_n, run.settle_damping_n_s_per_m
    leg.run(run.settle_time_s, slider_damping_n_s_per_m=c)
    p_eq, d_eq = leg.actuator_position_m(), leg.foot_position_m()
    loop_error = leg.loop_error_m()
    compliance = np.zeros((2, 2))
    traces, peaks = [], []
    for j in range(2):
        force = np.zeros(2)
        force[j] = f
        leg.run(run.settle_time_s, force, c)
        d_plus = leg.foot_position_m()
        loop_error = max(loop_error, leg.loop_error_m())
        leg.run(run.settle_time_s, -force, c)
        d_minus = leg.foot_position_m()
        loop_error = max(loop_error, leg.loop_error_m())
        compliance[:, j] = (d_plus - d_minus) / (2.0 * f)
        trace, gap = leg.record(run.record_time_s)
        trace -= d_eq
        loop_error = max(loop_error, gap)
        traces.append(trace)
        peaks.append(spectral_peaks_hz(trace[:, j], run.physics_dt_s))
    freqs = merge_peaks_hz(peaks, 2.0 / run.record_time_s)
    n = len(traces[0])
    return LiftedLegMeasurement(
        mode,
        run.physics_dt_s,
        leg.actuator_cmd_m.copy(),
        p_eq,
        d_eq,
        np.linalg.inv(compliance),
        freqs,
        np.arange(1, n + 1) * run.physics_dt_s,
        np.array(traces),
        loop_error,
    )
