"""SkillBlender: hierarchical RL for the Unitree H1 on a CPU.

    import skillblender as sb
    env = sb.make("h1_reaching", num_envs=64, seed=0)
    obs, priv, rew, done, info = env.step(actions)

See `skillblender.env.VecEnv` for the buffer aliasing rule.
"""

from .env import VecEnv, env_spec, list_envs, make
from .evaluation import evaluate
from .tasks import declare_skill, declare_task

__all__ = ["VecEnv", "declare_skill", "declare_task", "env_spec", "evaluate", "list_envs", "make"]
