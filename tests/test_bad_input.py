"""Bad input gets a clear Python error and changes nothing."""

import numpy as np
import pytest
import skillblender as sb
from conftest import zeros


def test_unknown_env():
    with pytest.raises(KeyError, match="unknown env 'h1_flying'"):
        sb.make("h1_flying", num_envs=2)


def test_bad_counts():
    with pytest.raises(ValueError, match="num_envs"):
        sb.make("h1_reaching", num_envs=0)
    with pytest.raises(ValueError, match="threads"):
        sb.make("h1_reaching", num_envs=1, threads=0)


def test_unknown_override():
    with pytest.raises(ValueError, match="unknown override `gravity`"):
        sb.make("h1_reaching", num_envs=1, gravity=3.0)
    with pytest.raises(TypeError, match="must be a number"):
        sb.make("h1_reaching", num_envs=1, episode_s="long")
    with pytest.raises(ValueError, match="h1_reaching has no reward term `speed`"):
        sb.make("h1_reaching", num_envs=1, **{"reward_scale.speed": 1.0})


def test_reward_scale_override_scales_its_term():
    a = np.zeros((2, 19), np.float32)
    terms = []
    for scale in (1.0, 3.0):  # orientation's own scale is 1.0
        env = sb.make("h1_reaching", num_envs=2, seed=4, threads=1, **{"reward_scale.orientation": scale})
        env.reset()
        env.step(a)
        terms.append(env.reward_terms.copy())
    k = env.reward_names.index("orientation")
    np.testing.assert_allclose(terms[1][:, k], 3.0 * terms[0][:, k], rtol=1e-5)
    others = [i for i in range(len(env.reward_names)) if i != k]
    np.testing.assert_array_equal(terms[1][:, others], terms[0][:, others])


def test_missing_or_corrupted_urdf(tmp_path):
    with pytest.raises(OSError, match="cannot read robot file"):
        sb.make("h1_reaching", num_envs=1, urdf=tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='h1'><link name='pelvis'>")
    with pytest.raises(ValueError, match="malformed URDF"):
        sb.make("h1_reaching", num_envs=1, urdf=bad)


def test_wrong_shape(reaching):
    with pytest.raises(ValueError, match=r"shape \(4, 19\)"):
        reaching.step(np.zeros((3, 19), np.float32))
    with pytest.raises(ValueError, match="shape"):
        reaching.step(np.zeros(4 * 19, np.float32))


def test_dtypes(reaching):
    reaching.reset()
    with pytest.raises(TypeError, match="dtype"):
        reaching.step(np.full((4, 19), "a"))
    with pytest.raises(TypeError, match="dtype"):
        reaching.step(np.zeros((4, 19), complex))
    # float64 and Fortran-ordered arrays are converted, not refused.
    reaching.step(np.zeros((4, 19), np.float64))
    reaching.step(np.asfortranarray(np.zeros((4, 19), np.float32)))
    reaching.step([[0.0] * 19] * 4)


def test_nan_actions_step_nothing(reaching):
    reaching.reset()
    reaching.step(zeros(reaching))
    before = reaching.state()
    obs_before = reaching.obs.copy()
    a = zeros(reaching)
    a[2, 5] = np.nan
    with pytest.raises(ValueError, match="env 2"):
        reaching.step(a)
    a[2, 5] = np.inf
    with pytest.raises(ValueError, match="env 2"):
        reaching.step(a)
    after = reaching.state()
    assert np.array_equal(before["time"], after["time"])
    assert np.array_equal(before["base_pos"], after["base_pos"])
    assert np.array_equal(obs_before, reaching.obs)


def test_bad_evaluation_arguments_are_value_errors():
    from skillblender.evaluation import evaluate

    # They were OverflowErrors from the binding, unlike make()'s ValueError for the same seed.
    for kwargs, what in (
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"rollouts": 0}, "rollouts"),
        ({"threads": 0}, "threads"),
        ({"rollouts": 1.5}, "rollouts"),
    ):
        with pytest.raises(ValueError, match=what):
            evaluate("h1_reaching", **{"rollouts": 1, **kwargs})


def test_gym_wrappers_refuse_what_the_env_refuses():
    gym = pytest.importorskip("gymnasium")
    import skillblender.gym  # noqa: F401 - registers the ids

    env = gym.make("skillblender/h1_reaching-v0")
    env.reset(seed=0)
    vec = gym.make_vec("skillblender/h1_reaching-v0", num_envs=2)
    vec.reset(seed=0)
    for dtype in (bool, complex):  # both used to be cast to float32 and stepped
        with pytest.raises(TypeError, match="dtype"):
            env.step(np.zeros(19, dtype))
        with pytest.raises(TypeError, match="dtype"):
            vec.step(np.zeros((2, 19), dtype))
    env.step(np.zeros(19))  # float64 is converted, as VecEnv does
    vec.step([[0.0] * 19] * 2)
