"""Example: CMA-ES improves a linear step-length policy on PLioBot/YawTracking-v0.

    python -m pliobot_control.lab.gym_example --out docs/figures/gym-cmaes.png

The policy maps two features of the observation to the two step lengths (Smax units, clipped to
the action's bounds), six parameters theta:

    e_hat = yaw_error / e_b               (e_b: the env's YAW_ERROR_SCALE_DEG, the reward's scale)
    w_hat = wz T / e_b                    (the yaw turned in one stride T at the measured rate)
    left  = Smax clip(theta0 + theta1 e_hat + theta2 w_hat, -1, 1)
    right = Smax clip(theta3 + theta4 e_hat + theta5 w_hat, -1, 1)

CMA-ES (the cmaes package, the `design` extra) starts from theta = 0 (the zero policy: step
lengths 0, the robot stands) and maximises the return averaged over the training seeds; each
generation's best and mean are printed as a table and drawn as a learning curve. At the end the
zero policy, the naive walk (S0 on both sides: straight ahead, no tracking) and the best policy
found are run from test seeds the search never used. Everything is seeded (`--seed`); the run
reads no clock. docs/gym.md shows a run's table and figure.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import gymnasium
import numpy as np
from cmaes import CMA

from pliobot_control.lab import gym as gym_env

ENV_ID = "PLioBot/YawTracking-v0"
PARAMETERS = 6


def policy_steps(theta: np.ndarray, obs: np.ndarray, env: gym_env.PLioBotEnv) -> np.ndarray:
    """The linear policy's (left, right) step lengths (m) for observation `obs` (module
    docstring)."""
    fields = [f[0] for f in gym_env.observation_fields("yaw")]
    scale_rad = math.radians(gym_env.YAW_ERROR_SCALE_DEG)
    e_hat = obs[fields.index("yaw_error")] / scale_rad
    w_hat = obs[fields.index("wz")] * env.period_s / scale_rad
    features = np.array([1.0, e_hat, w_hat])
    weights = np.asarray(theta, dtype=float).reshape(2, 3)
    return env.config.max_step_m * np.clip(weights @ features, -1.0, 1.0)


def episode_return(env, steps_of, seed: int) -> float:
    """The return of one episode from `seed`, the action `steps_of(obs)` at every stride."""
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(steps_of(obs))
        total += reward
        if terminated or truncated:
            return total


def mean_return(env, steps_of, seeds) -> float:
    return float(np.mean([episode_return(env, steps_of, s) for s in seeds]))


def search(env, generations: int, population: int, sigma0: float, seed: int, train_seeds):
    """CMA-ES from theta = 0; [(generation, best, mean, best theta so far, its return)]."""
    optimizer = CMA(mean=np.zeros(PARAMETERS), sigma=sigma0, seed=seed, population_size=population)
    rows, best_theta, best_return = [], np.zeros(PARAMETERS), -math.inf
    for generation in range(1, generations + 1):
        told, returns = [], []
        for _ in range(optimizer.population_size):
            theta = optimizer.ask()
            value = mean_return(env, lambda o, t=theta: policy_steps(t, o, env), train_seeds)
            told.append((theta, -value))
            returns.append(value)
            if value > best_return:
                best_theta, best_return = theta.copy(), value
        optimizer.tell(told)
        rows.append((generation, max(returns), float(np.mean(returns)), best_return))
        print(f"| {generation} | {max(returns):.1f} | {np.mean(returns):.1f} | {best_return:.1f} |")
        sys.stdout.flush()
    return rows, best_theta


def draw(rows, zero_return: float, out: Path) -> None:
    """The learning curve: each generation's best and mean return, the zero policy's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gen = [r[0] for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(gen, [r[1] for r in rows], "o-", label="generation's best")
    ax.plot(gen, [r[2] for r in rows], "s--", label="generation's mean")
    ax.plot(gen, [r[3] for r in rows], "-", color="k", lw=0.8, label="best so far")
    ax.axhline(zero_return, color="r", ls=":", label="zero policy (start)")
    ax.set_yscale("symlog")
    best = max(r[3] for r in rows)
    if best < 0.0:  # nothing above the best return found: half of it, on the log scale
        ax.set_ylim(top=0.5 * best)
    ax.set_xlabel("generation")
    ax.set_ylabel("return (training seeds)")
    ax.set_title(f"CMA-ES on {ENV_ID}: linear step-length policy")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _seeds(text: str) -> list[int]:
    try:
        first, last = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not FIRST:LAST (integers)") from None
    if last < first:
        raise argparse.ArgumentTypeError(f"{text!r}: LAST is before FIRST")
    return list(range(first, last + 1))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pliobot_control.lab.gym_example",
        description="CMA-ES on a linear step-length policy for PLioBot/YawTracking-v0; prints "
        "generation / best / mean return and draws the learning curve. Exit 0, or 2 on bad input.",
    )
    parser.add_argument("--out", type=Path, required=True, help="the figure (PNG) to write")
    parser.add_argument("--scenario", default=None, help="a yaw scenario (default steering-trot)")
    parser.add_argument("--duration-s", type=float, default=6.0, help="episode length, s")
    parser.add_argument("--generations", type=int, default=12)
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--sigma0", type=float, default=0.3, help="CMA-ES's initial step size")
    parser.add_argument("--seed", type=int, default=0, help="CMA-ES's seed")
    parser.add_argument("--train-seeds", type=_seeds, default="0:1", help="env seeds, FIRST:LAST")
    parser.add_argument("--test-seeds", type=_seeds, default="100:104", help="unseen env seeds")
    args = parser.parse_args(argv)
    if args.generations < 1 or args.population < 2 or not args.sigma0 > 0.0:
        parser.error("--generations >= 1, --population >= 2 and --sigma0 > 0 are needed")
    if set(args.train_seeds) & set(args.test_seeds):
        parser.error("--train-seeds and --test-seeds overlap")
    try:
        env = gymnasium.make(ENV_ID, scenario=args.scenario, duration_s=args.duration_s).unwrapped
    except ValueError as error:
        parser.error(str(error))
    zero = np.zeros(PARAMETERS)
    zero_train = mean_return(env, lambda o: policy_steps(zero, o, env), args.train_seeds)
    print(f"{ENV_ID}, scenario {env.scenario.name}, {args.duration_s:g} s episodes; CMA-ES "
          f"seed {args.seed}, population {args.population}, sigma0 {args.sigma0:g}; "
          f"training seeds {args.train_seeds}; zero policy's return {zero_train:.1f}")  # fmt: skip
    print("| generation | best return | mean return | best so far |")
    print("|---|---|---|---|")
    rows, best = search(
        env, args.generations, args.population, args.sigma0, args.seed, args.train_seeds
    )
    s0 = env.config.base_step_m
    policies = {
        "zero policy (theta = 0)": lambda o: policy_steps(zero, o, env),
        "naive walk (S0 both sides)": lambda o: np.array([s0, s0]),
        "best policy found": lambda o: policy_steps(best, o, env),
    }
    print(f"\nOn test seeds {args.test_seeds} (unseen by the search):")
    print("| policy | mean return | min | max |")
    print("|---|---|---|---|")
    for name, steps_of in policies.items():
        values = [episode_return(env, steps_of, s) for s in args.test_seeds]
        print(f"| {name} | {np.mean(values):.1f} | {min(values):.1f} | {max(values):.1f} |")
    print(f"\nbest theta: {np.array2string(best, precision=4)}")
    env.close()
    draw(rows, zero_train, args.out)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
