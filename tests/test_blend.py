"""The Python blend (docs/reference.md §4.3): softmax weights per joint, clamped subgoals, shared proprio."""

import numpy as np
import pytest
from skillblender.blend import Skill, blend, output_dim


def constant_skill(value, goal_dim, seen):
    def policy(obs):
        seen.append(obs.copy())
        return np.full((len(obs), 3), value, np.float32)

    return Skill(policy, goal_dim, -1.0, 1.0)


def test_composition():
    seen_a, seen_b = [], []
    skills = [constant_skill(1.0, 2, seen_a), constant_skill(-1.0, 1, seen_b)]
    task_obs = np.arange(2 * 6, dtype=np.float32).reshape(2, 6)  # task goal 2 + proprio 4
    out = np.zeros((2, output_dim(skills, 3)), np.float32)
    out[:, 0] = 5.0  # beyond the clamp
    out[0, 3 + 0] = 10.0  # joint 0 of env 0: skill a dominates
    a, w, g = blend(out, task_obs, 2, skills, 3)
    assert w.shape == (2, 2, 3) and np.allclose(w.sum(axis=1), 1.0)
    assert a[0, 0] == pytest.approx(1.0, abs=1e-4) and a[0, 1] == pytest.approx(0.0)
    assert g[0, 0] == 1.0  # clamped
    np.testing.assert_array_equal(seen_a[0][:, 2:], task_obs[:, 2:])  # proprio block reused as is
    assert seen_a[0].shape == (2, 6) and seen_b[0].shape == (2, 5)


def test_scalar_weights_broadcast():
    skills = [constant_skill(1.0, 1, []), constant_skill(0.0, 1, [])]
    out = np.array([[0.0, 0.0, np.log(3.0), 0.0]], np.float32)
    a, w, _ = blend(out, np.zeros((1, 5), np.float32), 1, skills, 3, per_joint=False)
    np.testing.assert_allclose(w[0, 0], 0.75, rtol=1e-6)
    np.testing.assert_allclose(a[0], 0.75, rtol=1e-6)


def test_wrong_output_width():
    with pytest.raises(ValueError, match="expected"):
        blend(np.zeros((1, 5), np.float32), np.zeros((1, 5), np.float32), 1, [constant_skill(1.0, 1, [])], 3)
