"""The lifted leg in pybullet against the Lagrangian leg model, printed (and drawn).

    python -m pliobot_sim.validation.lifted_leg_compare [--figure PATH] [--sweep]

Measures pliobot_sim.validation.lifted_leg in both actuator modes (and off the neutral pose) and
prints its reduced mass matrix, foot stiffness and natural frequencies beside
pliobot_sim.model.leg_dynamics'; `--figure` draws the free vibrations against the linearised
Lagrangian from the same deflection, `--sweep` how the piezo-mode results depend on the physics
step, the solver iterations, ERP and how the inertia is given to Bullet (docs/model.md).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from pliobot_sim.model.body import LINKS_PER_LEG
from pliobot_sim.model.leg_dynamics import LegDynamics
from pliobot_sim.validation.lifted_leg import (
    MODES,
    LiftedLeg,
    LiftedLegMeasurement,
    load_lifted_leg_params,
    measure,
)


def _compare(measured: LiftedLegMeasurement, model) -> str:
    mode = measured.mode
    k_model = model.foot_stiffness(mode, measured.actuator_cmd_m)
    f_model = model.natural_frequencies_hz(mode, measured.actuator_cmd_m)
    k = measured.foot_stiffness_n_per_m
    lines = [
        f"mode {mode}, dt {measured.physics_dt_s:g} s, P_cmd {measured.actuator_cmd_m * 1e6} um, "
        f"loops held to {measured.max_loop_error_m:.2e} m",
        f"  rest under gravity: P = {measured.equilibrium_actuator_m * 1e6} um "
        f"(Lagrangian {model.static_equilibrium(mode, measured.actuator_cmd_m) * 1e6})",
        f"  foot stiffness N/m, pybullet {np.array2string(k, precision=5)}",
        f"                    Lagrangian {np.array2string(k_model, precision=5)}",
        f"    diagonal error {100 * (np.diag(k) / np.diag(k_model) - 1)} %, "
        "|K - K_model| / |K_model| = "
        f"{100 * np.linalg.norm(k - k_model) / np.linalg.norm(k_model):.4f} %",
        f"  natural frequencies Hz, pybullet {measured.natural_frequencies_hz}, "
        f"Lagrangian {f_model}",
        f"    error {100 * (measured.natural_frequencies_hz[:2] / f_model - 1)} %",
    ]
    return "\n".join(lines)


def _model_release(model, measured: LiftedLegMeasurement, release: int) -> np.ndarray:
    """Linearised Lagrangian response (N, 2) of the foot from the measured initial deflection."""
    p = model.static_equilibrium(measured.mode, measured.actuator_cmd_m)
    jac = model.foot_jacobian(p)
    omega2, vec = np.linalg.eig(
        np.linalg.solve(model.mass_matrix(p), model.actuator_stiffness(p, measured.mode))
    )
    modal = np.linalg.solve(vec, np.linalg.solve(jac, measured.release_foot_m[release, 0]))
    t = measured.time_s - measured.time_s[0]
    return (jac @ vec @ (modal[:, None] * np.cos(np.sqrt(omega2.real)[:, None] * t))).T


def plot(results, model, path) -> None:
    """Free vibrations (pybullet) against the linearised Lagrangian from the same deflection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(8, 3.2 * len(results)))
    for ax, m in zip(np.atleast_1d(axes), results):
        release, axis = (1, 1) if m.mode == "piezo" else (0, 0)  # the first mode's direction
        pred = _model_release(model, m, release)
        t_ms = m.time_s * 1e3
        show = t_ms <= (t_ms[-1] if m.mode == "free" else 8.0)
        label = "vertical y" if axis else "fore-aft x"
        f_model = model.natural_frequencies_hz(m.mode, m.actuator_cmd_m)
        ax.plot(
            t_ms[show],
            1e6 * m.release_foot_m[release, show, axis],
            lw=1.6,
            label=f"pybullet, foot {label}",
        )
        ax.plot(
            t_ms[show],
            1e6 * pred[show, axis],
            "--",
            lw=1.0,
            color="k",
            label=f"Lagrangian (linearised), f = {', '.join(f'{f:.1f}' for f in f_model)} Hz",
        )
        ax.set_title(
            f"lifted leg, actuators '{m.mode}': pybullet peaks "
            f"{', '.join(f'{f:.1f}' for f in m.natural_frequencies_hz)} Hz "
            f"(dt {m.physics_dt_s:g} s)"
        )
        ax.set_xlabel("time after release (ms)")
        ax.set_ylabel("foot displacement (um)")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _sweep(model, runs) -> None:
    """How the piezo-mode results depend on the step, the iterations, ERP and the inertia call."""
    print(
        "sweep (piezo, neutral): dt s, iterations, erp -> K_xx, K_yy error %, f1, f2 error %, "
        "loop gap m, wall s"
    )
    k_model, f_model = model.foot_stiffness("piezo"), model.natural_frequencies_hz("piezo")
    for dt, iters, erp in (
        (1e-5, 100, 0.2),
        (1e-5, 300, 0.2),
        (1e-5, 50, 0.2),
        (1e-5, 30, 0.2),
        (1e-5, 10, 0.2),
        (1e-5, 3, 0.2),
        (1e-5, 100, 0.8),
        (2.5e-6, 100, 0.2),
        (2.5e-5, 100, 0.2),
        (1e-4, 100, 0.2),
        (2.5e-4, 100, 0.2),
    ):
        leg = LiftedLeg.from_config(
            replace(load_lifted_leg_params()[0], solver_iterations=iters, constraint_erp=erp)
        )
        run = replace(
            runs["piezo"],
            physics_dt_s=dt,
            settle_time_s=max(runs["piezo"].settle_time_s, 400 * dt),
            record_time_s=max(runs["piezo"].record_time_s, 400 * dt),
        )
        start = time.perf_counter()
        try:
            m = measure(leg, "piezo", run)
            k, f = m.foot_stiffness_n_per_m, m.natural_frequencies_hz[:2]
            print(
                f"  {dt:8.1e} {iters:4d} {erp:4.2f} -> {100 * (k[0, 0] / k_model[0, 0] - 1):+9.4f} "
                f"{100 * (k[1, 1] / k_model[1, 1] - 1):+9.4f}  "
                f"{100 * (f[0] / f_model[0] - 1):+8.3f} "
                f"{100 * (f[-1] / f_model[1] - 1):+8.3f}  {m.max_loop_error_m:8.1e}  "
                f"{time.perf_counter() - start:5.2f}"
            )
        except (ValueError, np.linalg.LinAlgError, IndexError) as error:
            print(
                f"  {dt:8.1e} {iters:4d} {erp:4.2f} -> diverged ({type(error).__name__}: {error})"
            )
        leg.close()
    # Inertia given in the same changeDynamics call as the damping (docs/model.md).
    leg = LiftedLeg.from_config()
    leg.combined_inertia_call = True
    m = measure(leg, "piezo", runs["piezo"])
    held = [leg.client.getDynamicsInfo(leg.body_id, k)[2][2] for k in range(LINKS_PER_LEG)]
    m_red, m_model = np.diag(leg.reduced_mass_matrix()), np.diag(model.mass_matrix(np.zeros(2)))
    f = m.natural_frequencies_hz[:2]
    print(
        f"inertia in the damping's changeDynamics call: Bullet holds I_zz = {held}; "
        f"reduced M diagonal {m_red} kg "
        f"({100 * (m_red / m_model - 1)} %); frequencies {f} Hz ({100 * (f / f_model - 1)} %)"
    )
    leg.close()


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure", help="write the free-vibration figure (PNG) here")
    parser.add_argument("--sweep", action="store_true", help="also print the solver / step sweep")
    args = parser.parse_args(argv)
    model = LegDynamics.from_config()
    _, runs = load_lifted_leg_params()
    leg = LiftedLeg.from_config()
    results = [measure(leg, mode, runs[mode]) for mode in MODES]
    print(
        "reduced mass matrix, pybullet bodies:",
        leg.reduced_mass_matrix().ravel(),
        "Lagrangian:",
        model.mass_matrix(np.zeros(2)).ravel(),
    )
    for m in results:
        print(_compare(m, model))
    off = measure(leg, "piezo", runs["piezo"], (1.0e-4, 1.0e-4))
    print(_compare(off, model))
    if args.figure:
        plot(results, model, args.figure)
        print(f"wrote {args.figure}")
    leg.close()
    if args.sweep:
        _sweep(model, runs)


if __name__ == "__main__":
    main()
