import os

# Headless rendering (tests/test_render.py): MuJoCo picks its GL backend when first imported,
# and other tests import it too.
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import skillblender as sb  # noqa: E402


@pytest.fixture
def reaching():
    return sb.make("h1_reaching", num_envs=4, seed=3, threads=1)


def zeros(env):
    return np.zeros((env.num_envs, env.num_actions), np.float32)
