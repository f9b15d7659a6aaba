"""The Gymnasium environments (pliobot_control.lab.gym) against the checker, the core loop and
closed forms: spaces and API (gymnasium's env_checker), reproducibility from a seed, the
step-length env walking as the core loop's open-loop run, termination on tipping, the vector
env, and the task values of the observation."""

from __future__ import annotations

import dataclasses
import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pliobot_control.lab.gym as gym_env
from pliobot_control.lab.core_loop import run_core
from pliobot_control.mission import MissionSpec

SHORT_S = 0.1  # a few strides (4 at 40 Hz): enough for every check below, seconds of wall time


def _make(env_id, **kwargs):
    return gymnasium.make(env_id, duration_s=kwargs.pop("duration_s", SHORT_S), **kwargs)


def _index(task, name):
    return [f[0] for f in gym_env.observation_fields(task)].index(name)


@pytest.mark.parametrize("env_id", list(gym_env.ENV_IDS))
def test_the_checker_passes_every_id(env_id):
    env = _make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's notes on unbounded (infinite) fields
        check_env(env.unwrapped, skip_render_check=True)
    inner = env.unwrapped
    if inner.action == "steps":  # the allocation's clamp, Eq. 48
        assert np.all(env.action_space.high == inner.config.max_step_m)
        assert np.all(env.action_space.low == -inner.config.max_step_m)
    else:
        assert env.action_space.shape == (8,)
        assert np.all(env.action_space.high == inner.config.rate_limit_m_per_s)
    env.close()


@pytest.mark.parametrize("env_id", ["PLioBot/YawTracking-v0", "PLioBot/PathFollowing-Rates-v0"])
def test_the_same_seed_and_actions_give_the_same_observations_bit_for_bit(env_id):
    def episode(seed):
        env = _make(env_id, duration_s=0.05)
        env.action_space.seed(123)
        obs, _ = env.reset(seed=seed)
        out, rewards = [obs], []
        for _ in range(4 if env.unwrapped.action == "steps" else 12):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            out.append(obs)
            rewards.append(reward)
            if terminated or truncated:
                break
        env.close()
        return np.array(out), np.array(rewards)

    a, ra = episode(5)
    b, rb = episode(5)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    c, _ = episode(6)
    assert not np.array_equal(a[0], c[0])  # the seed moves the start yaw
    yaw = _index(gym_env.ENV_IDS[env_id]["task"], "yaw")
    assert 0.0 < abs(a[0, yaw]) <= gym_env.START_YAW_RANGE_RAD


def test_an_unseeded_env_starts_at_the_scenario_start():
    env = _make("PLioBot/YawTracking-v0")
    obs, info = env.reset()
    assert info["start_yaw_offset_rad"] == 0.0 and obs[_index("yaw", "yaw")] == 0.0
    env.close()


def test_constant_s0_walks_as_the_core_loop_open_loop_run():
    """The step-length env at S0 on both sides for n strides, against run_core of the same
    scenario in open loop at S0 for n T: the same ticks through the same cores, so the same
    floats (exact equality)."""
    strides = 8
    env = gym_env.PLioBotEnv("yaw", "steps")
    env.reset()
    s0 = env.config.base_step_m
    for _ in range(strides):
        env.step([s0, s0])
    scenario = dataclasses.replace(
        env.scenario,
        duration_s=strides * env.period_s,
        mission=MissionSpec(mode="open_loop", left_step_m=s0, right_step_m=s0),
    )
    core = run_core(scenario)
    state = env._state
    assert core.completed and len(core.time_s) - 1 == env._tick
    assert np.array_equal(core.position_m[-1], state.position_m)
    assert np.array_equal(core.orientation_xyzw[-1], state.orientation_xyzw)
    assert np.array_equal(core.actuator_position_m[-1], state.actuator_position_m)
    assert state.position_m[0] > 0.25 * env.config.base_step_m * strides  # it walked forward
    env.close()


def test_tipping_over_terminates_with_the_penalty():
    """Pace on rigid legs tips over in its first strides (the report's rigid pace runs)."""
    env = gym_env.PLioBotEnv(
        "yaw", "steps", scenario="steering", duration_s=1.0,
        sim_overrides={"sim.leg_compliance": "rigid"},
    )  # fmt: skip
    env.reset()
    s0 = env.config.base_step_m
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step([s0, s0])
        if terminated or truncated:
            break
    assert terminated and not truncated and info["reason"] == "tipped over"
    qx, qy = env._state.orientation_xyzw[:2]
    # body z's world z component 1 - 2 (qx^2 + qy^2) below cos 60 deg: tilted past 60 deg
    assert 1.0 - 2.0 * (qx * qx + qy * qy) < math.cos(math.radians(60.0))
    left_s = (env.ticks - env._tick) * env.control_period_s
    assert reward <= -env.worst_cost_per_s * left_s < 0.0
    env.close()


def test_the_vector_env_matches_the_single_envs():
    env_id, seeds = "PLioBot/YawTracking-v0", [3, 4]
    vector = gymnasium.vector.AsyncVectorEnv([lambda: _make(env_id)] * 2)
    actions = np.array([[0.001, 0.0015], [0.0012, 0.0008]])
    obs, _ = vector.reset(seed=seeds)
    vec = [obs]
    for _ in range(3):
        obs, *_ = vector.step(actions)
        vec.append(obs)
    vector.close()
    for i, seed in enumerate(seeds):
        env = _make(env_id)
        single = [env.reset(seed=seed)[0]]
        for _ in range(3):
            single.append(env.step(actions[i])[0])
        env.close()
        assert np.array_equal(np.array(vec)[:, i], np.array(single))


def test_path_observation_and_yaw_reward_against_closed_forms():
    """On path-straight (0, 0) -> (0.8, 0) the cross-track error is y and the path remaining
    the distance to (0.8, 0); a yaw tick's reward is -(e / 1.5 deg)^2 Ts."""
    env = _make("PLioBot/PathFollowing-v0", scenario="path-straight")
    env.reset(seed=1)
    obs, *_ = env.step([0.001, 0.0012])
    x, y = obs[_index("path", "x")], obs[_index("path", "y")]
    assert obs[_index("path", "cross_track_error")] == pytest.approx(y, abs=1e-15)
    assert obs[_index("path", "remaining_path")] == pytest.approx(math.hypot(0.8 - x, y))
    env.close()
    env = _make("PLioBot/YawTracking-Rates-v0")
    env.reset(seed=2)
    obs, reward, *_ = env.step(np.full(8, 0.01))
    error_deg = math.degrees(obs[_index("yaw", "yaw_error")])
    ts = env.unwrapped.control_period_s
    assert reward == pytest.approx(-((error_deg / 1.5) ** 2) * ts, rel=1e-12)
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"task": "walk"}, "task"),
        ({"action": "torques"}, "action"),
        ({"task": "yaw", "scenario": "path-square"}, "mission mode"),
        ({"task": "path", "scenario": "steering-trot"}, "mission mode"),
        ({"duration_s": -1.0}, "duration_s"),
    ],
)
def test_bad_input_is_refused_in_one_line(kwargs, names):
    with pytest.raises(ValueError) as error:
        gym_env.PLioBotEnv(**kwargs)
    assert names in str(error.value) and "\n" not in str(error.value)
