"""The blender policy (docs/reference.md §4): an rsl-rl actor model whose MLP outputs a subgoal for
every frozen skill and per-joint weight logits, and whose action mean is a = Σᵢ Wᵢ ⊙ πᵢ(obsᵢ).

`BlendedModel` plugs into rsl-rl-lib's PPO as the actor (`class_name`
"skillblender.hierarchical:BlendedModel"); the critic stays a plain `MLPModel`. The frozen skills
are kept outside the module tree (no parameters in the optimizer or the checkpoint, as the official
code), but gradients flow through them into the blender's outputs. Its exploration noise is on the
19 blended joint actions (docs/reference.md §4.2).

`BlenderOutputModel` is the same network with the exploration noise on the blender's outputs
instead (the subgoals and weight logits are PPO's actions): `BlendingEnv` then applies the blend
inside the env step. Same export, same inference; only training differs.
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP

from . import _native
from .blend import Skill, apply_gate, blend_torch, gate_dim, output_dim, shared_logit_basis, subgoal_slice
from .export import load_policy
from .symmetry import NUM_JOINTS

# Which joints each shared skill is for, as its training sets it up (sb-sim's EnvConfig: walking
# keeps its balance while the env moves the torso and arms; reaching moves them while its legs
# take over from walking's): the skill a weight prior favours on each joint.
_UPPER_BODY = [j for j, _, _ in _native.H1_UPPER_BODY]
SKILL_JOINTS = {
    "h1_walking": [j for j in range(NUM_JOINTS) if j not in _UPPER_BODY],
    "h1_reaching": _UPPER_BODY,
}


class FrozenSkill:
    """An exported skill policy as a differentiable torch function with frozen weights."""

    def __init__(self, policy_dir: Path):
        # The files as loaded: an export writes these bytes, not whatever the folder holds later
        # (a skill retrained during a blender run must not slip into the blender's export).
        # A declared skill carries its declaration (task.json) into every blender that blends it.
        names = ("policy.json", "policy.safetensors", "task.json")
        self.files = {n: f.read_bytes() for n in names if (f := Path(policy_dir) / n).is_file() or n != "task.json"}
        p = load_policy(policy_dir)
        self.dir, self.name, self.meta = Path(policy_dir), p.meta["env"], p.meta
        self.mean, self.std = torch.from_numpy(p.mean), torch.from_numpy(p.std)
        self.eps = p.eps
        self.layers = [(torch.from_numpy(w), torch.from_numpy(b)) for w, b in zip(p.weights, p.biases)]
        goal = p.meta["obs_layout"]["goal"]
        self.goal_dim, self.obs_dim = goal[1] - goal[0], p.obs_dim

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        x = (obs - self.mean) / (self.std + self.eps)
        for i, (w, b) in enumerate(self.layers):
            x = nn.functional.linear(x, w, b)
            if i < len(self.layers) - 1:
                x = nn.functional.elu(x)
        return x

    def as_blend_skill(self) -> Skill:
        low, high = _native.env_spec(self.name)["subgoal_clamp"]  # the skill's Rust spec
        return Skill(self, self.goal_dim, low, high, self.obs_dim)


def frozen_skills(skills: list[str]) -> list[FrozenSkill]:
    frozen = [FrozenSkill(Path(d)) for d in skills]
    if not frozen:
        raise ValueError("a blender needs at least one skill")
    return frozen


def _carry_skills(
    model, skills, num_joints: int, task_goal_dim: int, per_joint: bool, gate: dict | None = None
) -> None:
    """Gives a blender actor its frozen skills, as a plain attribute and not a submodule (frozen
    weights stay out of state_dict and optimizer), their blend specs and the blend's shape, and
    its gate (`skillblender.blend.apply_gate`), if any."""
    frozen = frozen_skills(skills)
    object.__setattr__(model, "frozen", frozen)
    model.blend_skills = [f.as_blend_skill() for f in frozen]
    model.skill_goal_dims = [(f.name, f.goal_dim) for f in frozen]
    model.num_joints, model.task_goal_dim, model.per_joint = num_joints, task_goal_dim, per_joint
    model.gate = dict(gate) if gate else None
    model.gate_dim = gate_dim(model.skill_goal_dims, model.gate)


def blender_output(actor, net_out):
    """(blender output, gate logits or None) of a blender actor's raw network output."""
    return apply_gate(net_out, actor.skill_goal_dims, actor.gate)


class BlendedModel(MLPModel):
    """rsl-rl actor: blender MLP → (subgoals, weight logits) → blended action mean → Gaussian."""

    def __init__(
        self,
        obs,
        obs_groups,
        obs_set,
        output_dim_: int,
        hidden_dims=(512, 256, 128),
        activation="elu",
        obs_normalization=True,
        distribution_cfg=None,
        skills: list[str] = (),
        task_goal_dim: int = 0,
        per_joint: bool = True,
        gate: dict | None = None,
        task_obs_dim: int | None = None,
        hold: int = 1,
        shared_logits: bool = False,
        offset_std: float | None = None,
        posture: dict | None = None,
        weight_prior: float = 0.0,
    ):
        if posture:
            raise ValueError("posture (an ExBody-style upper body) is composed in the env: BlenderOutputModel")
        if hold != 1:
            raise ValueError(f"BlendedModel decides every control step (its noise is on the joints), not every {hold}")
        if shared_logits or offset_std is not None:
            raise ValueError("shared_logits and offset_std shape the noise on a blender's outputs (BlenderOutputModel)")
        super().__init__(
            obs, obs_groups, obs_set, output_dim_, hidden_dims, activation, obs_normalization, distribution_cfg
        )
        _carry_skills(self, skills, output_dim_, task_goal_dim, per_joint, gate)
        # The observation's first task_obs_dim values are the task's, whose tails the skills read;
        # any episode memory follows them (None: all of it is the task's).
        self.task_obs_dim = task_obs_dim
        self.mlp = MLP(
            self._get_latent_dim(),
            output_dim(self.blend_skills, output_dim_, per_joint) + self.gate_dim,
            hidden_dims,
            activation,
        )
        if weight_prior:
            init_weight_prior(self, weight_prior, per_joint)
        self.last_weights = self.last_subgoals = None

    def forward(self, obs, masks=None, hidden_state=None, stochastic_output=False):
        raw = torch.cat([obs[g] for g in self.obs_groups], dim=-1)
        out, _ = blender_output(self, self.mlp(self.obs_normalizer(raw)))
        mean, w, g = blend_torch(
            out, raw[:, : self.task_obs_dim], self.task_goal_dim, self.blend_skills, self.num_joints, self.per_joint
        )
        self.last_weights, self.last_subgoals = w.detach(), g.detach()
        if self.distribution is not None and stochastic_output:
            self.distribution.update(mean)
            return self.distribution.sample()
        return mean


class BlenderOutputModel(MLPModel):
    """rsl-rl actor whose actions are the blender's outputs (subgoals, weight logits): the Gaussian
    exploration noise is on them, and `BlendingEnv` turns them into joint actions. The MLP is the
    blender network itself, exported exactly as `BlendedModel`'s."""

    def __init__(
        self,
        obs,
        obs_groups,
        obs_set,
        output_dim_: int,
        hidden_dims=(512, 256, 128),
        activation="elu",
        obs_normalization=True,
        distribution_cfg=None,
        skills: list[str] = (),
        task_goal_dim: int = 0,
        per_joint: bool = True,
        num_joints: int = 19,
        hold: int = 1,
        shared_logits: bool = False,
        offset_std: float | None = None,
        posture: dict | None = None,
        weight_prior: float = 0.0,
    ):
        super().__init__(
            obs, obs_groups, obs_set, output_dim_, hidden_dims, activation, obs_normalization, distribution_cfg
        )
        _carry_skills(self, skills, num_joints, task_goal_dim, per_joint)
        self.hold = hold  # control steps per decision (rsl.BlendingEnv), exported as blend.hold
        # Joints whose targets the network sets, after the blend (exported as blend.posture).
        self.posture = dict(posture) if posture else None
        if self.posture and shared_logits:
            raise ValueError("shared_logits shapes the blend weights; an ExBody-style posture has its own outputs")
        if shared_logits and not per_joint:
            raise ValueError("shared_logits refines per-joint weights; scalar weights have no offsets")
        k, n_goal = len(self.blend_skills), sum(s.goal_dim for s in self.blend_skills)
        expected = output_dim(self.blend_skills, num_joints, per_joint) + (k if shared_logits else 0)
        expected += len(self.posture["joints"]) if self.posture else 0
        if output_dim_ != expected:
            raise ValueError(f"the env takes {output_dim_} blender outputs, the skills need {expected}")
        # [subgoals | shared logits | per-joint offsets] → [subgoals | per-joint logits]; None: identity.
        self.output_basis = torch.from_numpy(shared_logit_basis(n_goal, k, num_joints)) if shared_logits else None
        if offset_std is not None:  # the offsets' own exploration noise (the rest keeps init_std)
            if not shared_logits:
                raise ValueError("offset_std is the noise of shared_logits' per-joint offsets")
            with torch.no_grad():
                self.distribution.std_param[n_goal + k :] = offset_std
        if weight_prior:
            init_weight_prior(self, weight_prior, per_joint and not shared_logits)


def init_weight_prior(actor, margin: float, per_joint_logits: bool) -> None:
    """Starts a per-joint blender with each joint leaning on the skill that is for it
    (`SKILL_JOINTS`): the last layer's bias gives that skill's logit `margin` more than the others'
    (a margin of 3 over two skills: weight 0.95). Joints no blended skill is for keep equal logits.

    Why: with equal logits every joint starts half walking, half reaching, and PPO must find the
    split the skills were trained for (walking's legs keep the balance while the torso and arms
    move; reaching's arms take over from walking's legs) in 38 noisy logits. The split is a fact
    of the shared skills, the same for every task; training may move away from it."""
    if not per_joint_logits:
        raise ValueError("weight_prior favours a skill per joint: it needs per-joint logits (not scalar or shared)")
    n_goal, j = sum(s.goal_dim for s in actor.blend_skills), actor.num_joints
    last = [m for m in actor.mlp if isinstance(m, nn.Linear)][-1]
    with torch.no_grad():
        for i, f in enumerate(actor.frozen):
            for joint in SKILL_JOINTS.get(f.name, ()):
                last.bias[n_goal + i * j + joint] += margin


def init_goal_passthrough(actor, skill: str, goal: tuple[int, int], shift: float = 10.0) -> None:
    """Sets a blender MLP's last k units in every hidden layer (k = goal[1] − goal[0]) to carry the
    task observation's values goal[0]:goal[1] into `skill`'s subgoal, so that the subgoal starts as
    those values plus what the other units add (initially small).

    Why: a script's reaching subgoal is often the task goal itself (FarReach: wrist − target) or
    that plus an offset; a network that must rebuild the identity through three ELU layers strays
    1.2–1.6 cm per axis from it (docs/scripted-blenders.md). The units read the normalised input,
    shifted by `shift` into ELU's linear range (exact for inputs above −`shift` standard
    deviations), and the output layer undoes the shift and the normalisation. They are ordinary
    weights: training may change them, and the export is a plain MLP. Call after the observation
    normaliser holds its statistics."""
    k = goal[1] - goal[0]
    linears = [m for m in actor.mlp if isinstance(m, nn.Linear)]
    at = subgoal_slice([(f.name, f.goal_dim) for f in actor.frozen], skill).start
    if not all(layer.out_features > k for layer in linears[:-1]):
        raise ValueError(f"every hidden layer needs more than {k} units for the passthrough")
    norm = actor.obs_normalizer
    scale = (norm._std.reshape(-1) + norm.eps)[goal[0] : goal[1]]
    mean = norm._mean.reshape(-1)[goal[0] : goal[1]]
    with torch.no_grad():
        for i, layer in enumerate(linears):
            if i == 0:
                layer.weight[-k:] = 0.0
                layer.weight[-k:, goal[0] : goal[1]] = torch.eye(k)
                layer.bias[-k:] = shift
            elif i < len(linears) - 1:
                layer.weight[-k:] = 0.0
                layer.weight[:, -k:] = 0.0  # the other units do not read the carried values
                layer.weight[-k:, -k:] = torch.eye(k)
                layer.bias[-k:] = 0.0
            else:
                layer.weight[:, -k:] = 0.0
                layer.weight[at : at + k, -k:] = torch.diag(scale)
                layer.bias[at : at + k] += mean - shift * scale
