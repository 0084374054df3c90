import numpy as np
import pytest
import skillblender as sb


@pytest.fixture
def reaching():
    return sb.make("h1_reaching", num_envs=4, seed=3, threads=1)


def zeros(env):
    return np.zeros((env.num_envs, env.num_actions), np.float32)
