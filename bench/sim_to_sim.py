#!/usr/bin/env python3
"""Sim-to-sim: the shipped skill policies in MuJoCo, side by side with our simulator.

The same URDF (assets/h1/h1.urdf, through MuJoCo's importer as in bench/mujoco_h1.py), the same
observation, PD gains, torque limits and action pipeline, with MuJoCo at its own fine step (1 ms
by default, 20 physics steps per 50-Hz policy step). A policy that only works in our simulator is
a warning about our physics. Both sims run clean (no observation noise, action delay, action
noise, pushes or randomisation), so the difference is the physics alone.

    python bench/sim_to_sim.py                       # walking and reaching, table on stdout
    python bench/sim_to_sim.py --json sim_to_sim.json --mujoco-dt 0.005

Walking is commanded forward at 0, 0.5 and 1.0 m/s (the shipped policy's trained range) and the
mean body-frame velocity is read after 2 s; reaching follows a sequence of targets, a new one
every second, drawn by our env's own sampler, and the wrist error is read at each switch; the
FarReach blender walks to the first target pair of each of our FarReach episodes 0…N−1 and the
wrist error is read after 5 s.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mujoco  # noqa: E402
import mujoco_h1  # noqa: E402
import skillblender as sb  # noqa: E402
from skillblender.export import load_policy  # noqa: E402
from skillblender.paths import policies_dir  # noqa: E402

POLICY_DT = 0.02
ACTION_SCALE = 0.25
CLIP = 18.0
DOF_VEL_SCALE = 0.05
GAIT_CYCLE_S = 0.64  # sb_sim Gait::CYCLE_S
CLEAN = dict(
    obs_noise=False,
    action_delay=False,
    action_noise=0,
    push_interval_s=0,
    friction_randomization=0,
    mass_randomization=0,
    init_q_noise=0,
    init_yaw_max=0,
)
WRIST_OFFSET = np.array([0.28, 0.0, -0.02])  # wrist frame in the elbow link (URDF)
FALLEN_Z = 0.6


def rpy_from_wxyz(q):
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


class MujocoH1:
    """The H1 in MuJoCo, stepped at the policy rate with our observation and action pipeline."""

    def __init__(self, dt, default_q, base_z, armature, damping, integrator="implicitfast"):
        args = argparse.Namespace(
            urdf=os.path.join(mujoco_h1.REPO, "assets/h1/h1.urdf"),
            integrator=integrator,
            armature=armature,
            damping=damping,
            dt=[dt],
        )
        self.model = mujoco_h1.build_model(args, stiff=False)
        self.substeps = round(POLICY_DT / dt)
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in mujoco_h1.JOINTS])
        self.vadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in mujoco_h1.JOINTS])
        self.elbows = [m.body(f"{s}_elbow_link").id for s in ("left", "right")]
        self.default_q = default_q
        self.base_z = base_z

    def reset(self):
        self.data = mujoco.MjData(self.model)
        self.data.qpos[0:7] = [0, 0, self.base_z, 1, 0, 0, 0]
        self.data.qpos[self.qadr] = self.default_q
        self.data.ctrl[:] = self.default_q
        mujoco.mj_forward(self.model, self.data)
        self.actions = np.zeros(19, np.float32)
        self.steps = 0

    def step(self, action):
        self.actions = np.clip(action, -CLIP, CLIP).astype(np.float32)
        self.data.ctrl[:] = self.default_q + ACTION_SCALE * self.actions
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)
        self.steps += 1

    # --- state, in our conventions
    def base_rotation(self):
        return self.data.xmat[self.model.body("pelvis").id].reshape(3, 3)

    def linvel_body(self):
        return self.base_rotation().T @ self.data.qvel[0:3]  # free joint: world-frame linear velocity

    def angvel_body(self):
        return self.data.qvel[3:6].copy()  # free joint: body-frame angular velocity

    def rpy(self):
        return rpy_from_wxyz(self.data.qpos[3:7])

    def wrists(self):
        return np.array([self.data.xpos[b] + self.data.xmat[b].reshape(3, 3) @ WRIST_OFFSET for b in self.elbows])

    def torques(self):
        return self.data.actuator_force.copy()

    def fallen(self):
        return self.data.qpos[2] < FALLEN_Z

    def obs(self, goal_block, clock):
        q = self.data.qpos[self.qadr] - self.default_q
        qd = DOF_VEL_SCALE * self.data.qvel[self.vadr]
        parts = [goal_block]
        if clock:
            phase = 2 * math.pi * self.steps * POLICY_DT / GAIT_CYCLE_S
            parts.append([math.sin(phase), math.cos(phase)])
        parts += [q, qd, self.actions, self.angvel_body(), self.rpy()]
        return np.clip(np.concatenate(parts).astype(np.float32), -CLIP, CLIP)


def our_defaults():
    """Default joint angles and spawn height of our env (so both sims start alike)."""
    env = sb.make("h1_walking", num_envs=1, seed=0, threads=1, **CLEAN)
    s = env.state()
    return s["q"][0].astype(np.float64), float(s["base_pos"][0, 2])


def walk_ours(policy, cmd, seconds, seed):
    env = sb.make("h1_walking", num_envs=1, seed=seed, threads=1, episode_s=seconds + 1, **CLEAN)
    env.set_goals(np.array([[cmd, 0.0, 0.0]], np.float32))
    obs, _ = env.reset()
    v, tau, fell = [], [], False
    for t in range(round(seconds / POLICY_DT)):
        obs, _, _, done, _ = env.step(policy(obs))
        if done[0] and not env.time_outs[0]:
            fell = True
            break
        s = env.state()
        if t * POLICY_DT >= 2.0:
            v.append(s["base_lin_vel_body"][0, :2].copy())
        tau.append(np.abs(s["tau"][0]).mean())
    return np.array(v), float(np.mean(tau)), fell


def walk_mujoco(sim, policy, cmd, seconds):
    sim.reset()
    goal = np.array([2 * cmd, 0.0, 0.0], np.float32)
    v, tau, fell = [], [], False
    for t in range(round(seconds / POLICY_DT)):
        sim.step(policy(sim.obs(goal, clock=True)[None])[0])
        if sim.fallen():
            fell = True
            break
        if t * POLICY_DT >= 2.0:
            v.append(sim.linvel_body()[:2])
        tau.append(np.abs(sim.torques()).mean())
    return np.array(v), float(np.mean(tau)), fell


def reach_targets(n, seed):
    """n successive wrist-target pairs from our reaching env's sampler (robot at the origin, yaw 0)."""
    env = sb.make("h1_reaching", num_envs=n, seed=seed, threads=1, **CLEAN)
    return env.goals().reshape(n, 2, 3)


def reach_ours(policy, targets, seed):
    env = sb.make("h1_reaching", num_envs=1, seed=seed, threads=1, episode_s=len(targets) + 1.0, **CLEAN)
    env.set_goals(targets[0].reshape(1, 6))
    obs, _ = env.reset()
    errs, tau, fell = [], [], False
    names = list(env.state()["link_names"])
    idx = [names.index("left_wrist_link"), names.index("right_wrist_link")]
    per = round(1.0 / POLICY_DT)
    for t in range(len(targets) * per):
        k = t // per
        if t % per == 0 and k > 0:
            env.set_goals(targets[k].reshape(1, 6))
        obs, _, _, done, _ = env.step(policy(obs))
        if done[0] and not env.time_outs[0]:
            fell = True
            break
        s = env.state()
        tau.append(np.abs(s["tau"][0]).mean())
        if (t + 1) % per == 0:
            errs.append(np.abs(s["link_pos"][0, idx] - targets[k]).mean())
    return errs, float(np.mean(tau)), fell


def reach_mujoco(sim, policy, targets):
    sim.reset()
    errs, tau, fell = [], [], False
    per = round(1.0 / POLICY_DT)
    for t in range(len(targets) * per):
        k = t // per
        yaw = sim.rpy()[2]
        c, s = math.cos(-yaw), math.sin(-yaw)
        d = sim.wrists() - targets[k]
        d = np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)  # heading frame
        sim.step(policy(sim.obs(d.reshape(6).astype(np.float32), clock=False)[None])[0])
        if sim.fallen():
            fell = True
            break
        tau.append(np.abs(sim.torques()).mean())
        if (t + 1) % per == 0:
            errs.append(np.abs(sim.wrists() - targets[k]).mean())
    return errs, float(np.mean(tau)), fell


def far_reach_ours(blender_dir, seconds, seed):
    """The task blender (Rust inference, with its hold) walking, then reaching, to the first target
    pair of a FarReach episode (robot at the origin, yaw 0): (that target, its error after
    `seconds`, mean |τ|, fell)."""
    blender = sb._native.BlendedPolicy(str(blender_dir))
    env = sb.make("far_reach", num_envs=1, seed=seed, threads=1, episode_s=seconds + 1, **CLEAN)
    env.reset()
    target = env.goals().reshape(2, 3).copy()
    obs = env.obs.copy()
    names = list(env.state()["link_names"])
    idx = [names.index("left_wrist_link"), names.index("right_wrist_link")]
    tau = []
    for _ in range(round(seconds / POLICY_DT)):
        obs, _, _, done, _ = env.step(blender.act(obs, "world")[0])
        obs = obs.copy()
        if done[0] and not env.time_outs[0]:
            return target, float("nan"), float(np.mean(tau)), True
        tau.append(np.abs(env.state()["tau"][0]).mean())
    return target, float(np.abs(env.state()["link_pos"][0, idx] - target).mean()), float(np.mean(tau)), False


def far_reach_mujoco(sim, blender_dir, target, seconds):
    blender = sb._native.BlendedPolicy(str(blender_dir))  # fresh per rollout: its hold restarts
    sim.reset()
    tau = []
    for _ in range(round(seconds / POLICY_DT)):
        yaw = sim.rpy()[2]
        c, s = math.cos(-yaw), math.sin(-yaw)
        d = sim.wrists() - target
        d = np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)  # heading frame
        obs = sim.obs(d.reshape(6).astype(np.float32), clock=True)[None]
        sim.step(blender.act(obs, "world")[0][0])
        if sim.fallen():
            return float("nan"), float(np.mean(tau)), True
        tau.append(np.abs(sim.torques()).mean())
    return float(np.abs(sim.wrists() - target).mean()), float(np.mean(tau)), False


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mujoco-dt", type=float, default=0.001, help="MuJoCo physics step (s), dividing 0.02")
    p.add_argument("--integrator", default="implicitfast", choices=["euler", "implicit", "implicitfast", "rk4"])
    p.add_argument("--walking", default=str(policies_dir() / "h1_walking"), help="walking policy directory")
    p.add_argument("--reaching", default=str(policies_dir() / "h1_reaching"), help="reaching policy directory")
    p.add_argument("--far-reach", default=str(policies_dir() / "far_reach"), help="FarReach blender directory")
    p.add_argument("--far-reach-targets", type=int, default=5, help="FarReach episodes (target pairs), 5 s each")
    p.add_argument("--seconds", type=float, default=10.0, help="walking rollout length (s)")
    p.add_argument("--targets", type=int, default=20, help="reaching targets, one per second")
    p.add_argument("--seeds", type=int, default=3, help="rollouts per case (ours: seeds; MuJoCo is deterministic)")
    p.add_argument(
        "--joints",
        nargs="+",
        default=["0,0", "0.1,1"],
        metavar="ARMATURE,DAMPING",
        help="MuJoCo joint armature (kg·m²) and damping (N·m·s/rad) to try: 0.1,1 is what our "
        "simulator adds to every joint (like for like); 0,0 the bare URDF, as the official "
        "IsaacGym asset",
    )
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    args = p.parse_args()
    if abs(round(POLICY_DT / args.mujoco_dt) * args.mujoco_dt - POLICY_DT) > 1e-9:
        p.error(f"--mujoco-dt {args.mujoco_dt} does not divide the policy step {POLICY_DT}")

    t0 = time.perf_counter()
    q0, z0 = our_defaults()
    walk, reach = load_policy(args.walking), load_policy(args.reaching)
    sims = [("ours", None)]
    for pair in args.joints:
        arm, damp = (float(x) for x in pair.split(","))
        sims.append((f"mujoco a={arm:g} d={damp:g}", MujocoH1(args.mujoco_dt, q0, z0, arm, damp, args.integrator)))
    rows = []
    print(
        f"mujoco {mujoco.__version__}, dt {args.mujoco_dt} s ({round(POLICY_DT / args.mujoco_dt)} steps per "
        f"policy step), {args.integrator}, joint armature a and damping d; ours: rapier, dt 0.02 s, 2 TGS substeps"
    )
    print(
        "\n| skill, case | sim | mean vx (error) / wrist error | mean \\|vy\\| / error std | mean \\|τ\\| (N·m) | falls |"
    )
    print("|---|---|---|---|---|---|")
    for cmd in (0.0, 0.5, 1.0):
        for name, sim in sims:
            vs, taus, falls = [], [], 0
            runs = range(args.seeds) if sim is None else range(1)  # MuJoCo is deterministic
            for seed in runs:
                v, tau, fell = (
                    walk_ours(walk, cmd, args.seconds, seed)
                    if sim is None
                    else walk_mujoco(sim, walk, cmd, args.seconds)
                )
                falls += fell
                taus.append(tau)
                if len(v):
                    vs.append(v)
            v = np.concatenate(vs) if vs else np.full((1, 2), np.nan)
            row = dict(
                skill="h1_walking",
                case=f"vx = {cmd}",
                sim=name,
                mean_vx=float(v[:, 0].mean()),
                vx_error=float(np.abs(v[:, 0] - cmd).mean()),
                mean_abs_vy=float(np.abs(v[:, 1]).mean()),
                torque=float(np.mean(taus)),
                falls=falls,
                rollouts=len(runs),
            )
            rows.append(row)
            print(
                f"| walking vx = {cmd} | {name} | {row['mean_vx']:.3f} ({row['vx_error']:.3f}) | "
                f"{row['mean_abs_vy']:.3f} | {row['torque']:.2f} | {falls}/{len(runs)} |",
                flush=True,
            )
    targets = reach_targets(args.targets, seed=11)
    for name, sim in sims:
        errs, taus, falls = [], [], 0
        runs = range(args.seeds) if sim is None else range(1)
        for seed in runs:
            e, tau, fell = reach_ours(reach, targets, seed) if sim is None else reach_mujoco(sim, reach, targets)
            errs += e
            taus.append(tau)
            falls += fell
        row = dict(
            skill="h1_reaching",
            case=f"{args.targets} targets, 1 s each",
            sim=name,
            error=float(np.mean(errs)) if errs else float("nan"),
            error_std=float(np.std(errs)) if errs else float("nan"),
            switches=len(errs),
            torque=float(np.mean(taus)),
            falls=falls,
            rollouts=len(runs),
        )
        rows.append(row)
        print(
            f"| reaching, wrist error at switches | {name} | {row['error']:.4f} m | {row['error_std']:.4f} "
            f"(n = {len(errs)}) | {row['torque']:.2f} | {falls}/{len(runs)} |",
            flush=True,
        )
    # The task blender: walk to a target pair up to 2.25 m away, then reach; the error after 5 s
    # (FarReach's evaluation reads it at its 5-s target switches).
    for name, sim in sims:
        errs, taus, falls = [], [], 0
        for k in range(args.far_reach_targets):
            target, e, tau, fell = far_reach_ours(args.far_reach, 5.0, k)  # our episode k's first target
            if sim is not None:
                e, tau, fell = far_reach_mujoco(sim, args.far_reach, target, 5.0)
            errs += [] if fell else [e]
            taus.append(tau)
            falls += fell
        n = args.far_reach_targets
        row = dict(
            skill="far_reach",
            case=f"{n} target pairs, 5 s each",
            sim=name,
            error=float(np.mean(errs)) if errs else float("nan"),
            error_std=float(np.std(errs)) if errs else float("nan"),
            switches=len(errs),
            torque=float(np.mean(taus)),
            falls=falls,
            rollouts=n,
        )
        rows.append(row)
        print(
            f"| far_reach blender, wrist error at 5 s | {name} | {row['error']:.4f} m | {row['error_std']:.4f} "
            f"(n = {len(errs)}) | {row['torque']:.2f} | {falls}/{n} |",
            flush=True,
        )
    print(f"\n{time.perf_counter() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                dict(
                    mujoco=mujoco.__version__,
                    mujoco_dt=args.mujoco_dt,
                    integrator=args.integrator,
                    walking=args.walking,
                    reaching=args.reaching,
                    far_reach=args.far_reach,
                    rows=rows,
                ),
                f,
                indent=2,
            )
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
