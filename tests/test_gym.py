"""gymnasium interfaces: spaces, reset(seed=) determinism, terminated vs truncated, same-step
autoreset with final observations, env_checker, and Stable-Baselines3 training through them."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
import skillblender.gym as sbg  # noqa: E402

QUIET = dict(obs_noise=False, push_interval_s=0)


def test_single_env_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    env = sbg.Env("h1_reaching", **QUIET)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs.shape == (69,) and obs.dtype == np.float32 and info["privileged_obs"].ndim == 1


def test_vector_env_spaces_and_seeded_resets():
    envs = sbg.VectorEnv("h1_walking", num_envs=4, threads=1)
    assert envs.single_observation_space.shape == (68,) and envs.single_action_space.shape == (19,)
    assert envs.observation_space.shape == (4, 68) and envs.action_space.shape == (4, 19)
    a, _ = envs.reset(seed=7)
    a1 = envs.step(np.zeros((4, 19), np.float32))[0]
    b, _ = envs.reset(seed=7)
    b1 = envs.step(np.zeros((4, 19), np.float32))[0]
    c, _ = envs.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a1, b1)
    assert not np.array_equal(a, c)
    assert envs.observation_space.contains(a)


def test_truncation_terminations_and_final_observations():
    # 0.2-s episodes: every env is truncated at step 10 unless it fell before.
    envs = sbg.VectorEnv("h1_walking", num_envs=6, threads=1, episode_s=0.2, **QUIET)
    obs, _ = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    last = None
    for t in range(10):
        prev = obs
        obs, rew, term, trunc, info = envs.step(np.zeros((6, 19), np.float32))
        assert rew.dtype == np.float32 and term.dtype == bool and trunc.dtype == bool
        if t < 9:
            assert not trunc.any() and "final_obs" not in info
        last = prev
    assert trunc.all() and not term.any()
    assert info["_final_obs"].all() and info["final_obs"].shape == (6, 68)
    # The returned observation starts the next episode; the final one continues the last.
    q = envs.native.obs_layout["dof_pos"]
    assert np.abs(info["final_obs"][:, q] - last[:, q]).max() < 0.2
    assert not np.allclose(info["final_obs"], obs)
    # Large random actions: some envs fall (terminated, not truncated) long before the limit.
    envs = sbg.VectorEnv("h1_walking", num_envs=8, threads=1, episode_s=5.0, **QUIET)
    envs.reset(seed=1)
    fell = np.zeros(8, bool)
    for _ in range(100):
        _, _, term, trunc, info = envs.step((8 * rng.normal(size=(8, 19))).astype(np.float32))
        assert not trunc.any()
        if term.any():
            assert info["_final_obs"][term].all()
        fell |= term
    assert fell.any()


def test_stable_baselines3_ppo_trains_through_it():
    sb3 = pytest.importorskip("stable_baselines3")
    env = sbg.Env("h1_reaching", **QUIET)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=256)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (19,) and np.isfinite(action).all()


def test_next_step_autoreset_shows_the_terminal_then_the_first_observation():
    # Zero actions make the robot fall within ~2 s: every env ends an episode here.
    envs = sbg.VectorEnv("h1_reaching", 4, seed=3, threads=1, autoreset_mode="next_step")
    assert envs.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.NEXT_STEP
    envs.reset()
    zeros = np.zeros((4, envs.single_action_space.shape[0]), np.float32)
    for _ in range(300):
        obs, rew, term, trunc, info = envs.step(zeros)
        done = term | trunc
        if done.any():
            break
    assert done.any() and "final_obs" not in info
    np.testing.assert_array_equal(obs[done], envs.native.final_obs()[done])  # the terminal observation
    first = envs.native.obs[done].copy()  # the next episode's first, not yet shown
    obs, rew, term, trunc, _ = envs.step(zeros + 5.0)
    np.testing.assert_array_equal(obs[done], first)  # that env was not stepped: its action is ignored
    assert (rew[done] == 0).all() and not term[done].any() and not trunc[done].any()
    terms = envs.step(zeros)[4]["reward_terms"]  # one value per env, not a batch mean
    assert terms and all(v.shape == (4,) for v in terms.values())


def test_gymnasiums_vector_wrappers_and_make_accept_it():
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    envs = RecordEpisodeStatistics(
        NormalizeObservation(sbg.VectorEnv("h1_reaching", 3, threads=1, autoreset_mode="next_step"))
    )
    envs.reset(seed=[5, 6, 7])
    envs.step(envs.action_space.sample() * 0)
    with pytest.raises(ValueError, match="one seed"):
        envs.reset(seed=[5, 9, 1])
    env = gymnasium.make("skillblender/h1_reaching-v0")
    assert env.reset(seed=1)[0].shape == env.observation_space.shape
    vec = gymnasium.make_vec("skillblender/far_reach-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.reset(seed=0)[0].shape == (2, vec.single_observation_space.shape[0])


def test_sb3_trains_on_one_rust_batch():
    sb3 = pytest.importorskip("stable_baselines3")
    from skillblender.sb3 import VecEnv
    from stable_baselines3.common.env_checker import check_env  # noqa: F401  (SB3 is importable)
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize(VecEnv("h1_reaching", 8, seed=2, threads=1))
    model = sb3.PPO("MlpPolicy", venv, n_steps=16, batch_size=64, n_epochs=1, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    obs = venv.reset()
    assert obs.shape == (8, venv.observation_space.shape[0])
