"""Can BoxPush step? Three hand-written blends of walking and reaching, scored like `sb-eval`.

    python bench/box_push_compose.py [--skills-dir checkpoints/candidates] [--mode walkup] [--seed 0]

BoxPush's goals lie up to 0.8 m to the side, where a standing hand does not reach
(docs/scripted-blenders.md), so the robot has to step. Every mode pushes like the Rust script
(`crates/sb-blend/src/scripted.rs`, `box_push`): the hand on the far side of the cube from its goal
goes behind the cube (over it if needed), then drives it to the goal.

- `stand`: every joint on reaching (the Rust script, re-written here as the baseline).
- `compose`: per-joint weights as a learned blender would use them: the legs on walking, the
  pushing arm on reaching (`--torso-on-reaching`: torso and both arms), walking commanded so that
  the hand's target stays at `--hand-y` beside and `--hand-x` ahead of the pelvis.
- `walkup`: every joint on walking for a side-step that puts the push's midpoint `--hand-y` beside
  the pelvis (skipped for pushes shorter than `--min-step`), a 0.3-s standstill, then `stand`
  (`--reach-while-stepping`: the pushing arm on reaching meanwhile).

Rollouts as `sb-eval --task box_push`: 2.5 s, no observation noise, pushes or friction
randomisation; the score is the mean per-axis |cube − goal| after the last step before the
episode ended; a fall is an episode that ended early. Also reported: how many rollouts ever got a
hand behind the cube, and their score.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import skillblender as sb
import torch
from skillblender.blend import blend_torch
from skillblender.hierarchical import frozen_skills

ROOT = Path(__file__).resolve().parent.parent
LEGS, TORSO, LEFT_ARM, RIGHT_ARM = range(0, 10), [10], range(11, 15), range(15, 19)
# The Rust script's constants (m).
CONTACT, APPROACH, LIFT, BEHIND, ALIGNED, MAX_STEP = 0.06, 0.10, 0.10, 0.03, 0.05, 0.25
SETTLE_STEPS = 15
SATURATED = 30.0


def rot_z(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


X_BIAS = 0.0
KEEP_AWAY = 0.0
REACH_GAIN = 1.0
PUSH_STEP_CAP = MAX_STEP
ALIGNED_K = ALIGNED


def push(o: np.ndarray, yaw: float, hand_latched: int | None = None, done_band: float = 1e-3):
    """The script's push: (pushing hand 0 left / 1 right or None, reaching subgoal (6), behind?)."""
    box_to_goal = -o[0:3]
    planar = np.array([box_to_goal[0], box_to_goal[1], 0.0])
    reach = np.zeros(6)
    if np.linalg.norm(planar) < done_band:
        return None, reach, False
    u = planar / np.linalg.norm(planar)
    hand = (1 if u[1] >= 0 else 0) if hand_latched is None else hand_latched
    rel = o[3 + 3 * hand:6 + 3 * hand]  # wrist − cube, world frame
    along = rel[0] * u[0] + rel[1] * u[1]
    across = np.linalg.norm(np.array([rel[0], rel[1], 0.0]) - u * along)
    behind = along < -BEHIND and across < ALIGNED_K and abs(rel[2]) < ALIGNED_K
    if behind:
        target = box_to_goal - u * CONTACT + np.array([X_BIAS, 0.0, 0.0])
    elif along > -BEHIND and across < APPROACH:
        target = -u * APPROACH + np.array([0.0, 0.0, LIFT])
    else:
        target = -u * APPROACH
    step = (rel - target) * REACH_GAIN
    cap = PUSH_STEP_CAP if behind else MAX_STEP
    if np.linalg.norm(step) > cap:
        step = step / np.linalg.norm(step) * cap
    reach[3 * hand:3 * hand + 3] = rot_z(step, -yaw)
    other = o[6 - 3 * hand:9 - 3 * hand]  # the other wrist − cube
    d = np.array([other[0], other[1], 0.0])
    if KEEP_AWAY > 0 and np.linalg.norm(d) < KEEP_AWAY:
        away = d / max(np.linalg.norm(d), 1e-6) * (KEEP_AWAY - np.linalg.norm(d))
        reach[3 - 3 * hand:6 - 3 * hand] = rot_z(-away, -yaw)
    return hand, reach, behind


def walk_speed(v: float, v_min: float = 0.3, v_max: float = 0.5) -> float:
    """A commanded speed the walking skill takes as a walk (it treats |v| < 0.2 as "stand")."""
    return float(np.sign(v) * np.clip(abs(v), v_min, v_max)) if abs(v) > 1e-6 else 0.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--skills-dir", default=str(ROOT / "checkpoints" / "candidates"))
    p.add_argument("--walking", help="walking policy folder (default: the one in --skills-dir)")
    p.add_argument("--mode", choices=["stand", "compose", "walkup", "pushwalk"], default="walkup")
    p.add_argument("--rollouts", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hand-y", type=float, default=0.15, help="sideways place of the pushing hand from the pelvis (m)")
    p.add_argument("--hand-x", type=float, default=0.55, help="compose: forward place of the hand's target (m)")
    p.add_argument("--gain", type=float, default=1.5, help="walking command per metre to go (1/s)")
    p.add_argument("--min-step", type=float, default=0.3, help="walkup: shorter side-steps are skipped (m)")
    p.add_argument("--torso-on-reaching", action="store_true", help="compose: torso and both arms on reaching")
    p.add_argument("--trace", type=int, default=-1, metavar="K", help="print rollout K every 0.1 s")
    p.add_argument("--reach-while-stepping", action="store_true",
                   help="walkup: the pushing arm on reaching during the side-step and the standstill")
    p.add_argument("--dump", action="store_true", help="print every rollout, worst first")
    p.add_argument("--latch", action="store_true", help="the pushing hand is chosen once per episode")
    p.add_argument("--done-band", type=float, default=1e-3, help="no push within this planar distance of the goal (m)")
    p.add_argument("--push-speed", type=float, default=0.4, help="pushwalk: walking speed along the push (m/s)")
    p.add_argument("--stop-at", type=float, default=0.12, help="pushwalk: stop walking this far from the goal (m)")
    p.add_argument("--lead", type=float, default=0.25, help="pushwalk: farthest hand target while walking (m)")
    p.add_argument("--x-bias", type=float, default=0.0, help="push target moved forward by this (m)")
    p.add_argument("--keep-away", type=float, default=0.0, help="the other hand keeps this far from the cube (m)")
    p.add_argument("--stop-tol", type=float, default=0.05, help="walkup: the side-step ends this close (m)")
    p.add_argument("--settle", type=int, default=SETTLE_STEPS, help="walkup: standstill steps")
    p.add_argument("--proxy", action="store_true", help="walkup: the pelvis from the wrists' midpoint")
    p.add_argument("--reach-gain", type=float, default=1.0, help="the pushing hand's subgoal times this")
    p.add_argument("--episode-s", type=float, default=2.5, help="episode length (s); the task's is 2.5")
    p.add_argument("--aligned", type=float, default=ALIGNED, help="behind the cube within this across (m)")
    p.add_argument("--wrist-x", type=float, default=0.0, help="walkup: walk forward until the wrists are this far behind the cube (m; 0: no)")
    p.add_argument("--min-x", type=float, default=0.05, help="walkup: walk forward only when this far short (m)")
    p.add_argument("--stop-tol-x", type=float, default=0.03, help="walkup: the forward walk ends this close (m)")
    p.add_argument("--push-cap", type=float, default=MAX_STEP, help="largest subgoal while pushing (m)")
    a = p.parse_args()
    global X_BIAS, KEEP_AWAY, REACH_GAIN, ALIGNED_K, PUSH_STEP_CAP
    X_BIAS, KEEP_AWAY, REACH_GAIN, ALIGNED_K, PUSH_STEP_CAP = a.x_bias, a.keep_away, a.reach_gain, a.aligned, a.push_cap

    skills_dir = Path(a.skills_dir)
    walking = Path(a.walking) if a.walking else skills_dir / "h1_walking"
    skills = [f.as_blend_skill() for f in frozen_skills([walking, skills_dir / "h1_reaching"])]
    n = a.rollouts
    env = sb.make("box_push", n, seed=a.seed, threads=1, episode_s=a.episode_s, obs_noise=False, push_interval_s=0,
                  friction_randomization=False)
    env.reset()
    yaw_at = env.obs_layout["base_euler"].stop - 1
    cube = [o["name"] for o in env.state()["objects"]].index("box")
    goal_dim = env.obs_layout["goal"].stop

    latched = np.full(n, -1)
    phase = np.zeros(n, int)  # walkup: 0 side-step, 1 standstill, 2 push
    phase_steps = np.zeros(n, int)
    ended, fell, behind_ever = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    score = np.zeros(n)
    final = np.zeros((n, 3))  # cube − goal when the score is read
    start = env.obs[:, 0:3].copy()
    for t in range(env.max_episode_length):
        obs, state = env.obs.copy(), env.state()
        out = np.zeros((n, 3 + 6 + 2 * 19), np.float32)
        for i in range(n):
            o, yaw = obs[i], float(obs[i, yaw_at])
            if t == 0 or not a.latch:
                latched[i] = 1 if -o[1] >= 0 else 0
            hand, reach, behind = push(o, yaw, int(latched[i]) if a.latch else None, a.done_band)
            behind_ever[i] |= behind and not ended[i]
            command, on_reaching = np.zeros(3), np.ones(19, bool)
            pelvis = state["base_pos"][i]
            if a.mode == "walkup":
                # The pelvis relative to the cube, from the observation alone: the wrists'
                # midpoint (the arms are on walking, near-symmetric, until the push).
                pelvis_y = 0.5 * (o[4] + o[7]) if a.proxy else pelvis[1] - state["object_pos"][i, cube][1]
                side = -1.0 if o[1] < 0 else 1.0  # pushing left (goal left of the cube) takes the right hand
                left = -0.5 * o[1] - (pelvis_y + side * a.hand_y)
                ahead = (0.5 * (o[3] + o[6]) + a.wrist_x) if a.wrist_x > 0 else 0.0  # > 0: walk forward
                if t == 0:
                    phase[i] = 0 if abs(left) > a.min_step or ahead < -a.min_x else 2
                if phase[i] == 0 and ((abs(left) < a.stop_tol and ahead > -a.stop_tol_x) or phase_steps[i] >= 60):
                    phase[i], phase_steps[i] = 1, 0
                elif phase[i] == 1 and phase_steps[i] >= a.settle:
                    phase[i] = 2
                phase_steps[i] += 1
                if phase[i] < 2:
                    on_reaching[:] = False
                    if a.reach_while_stepping and hand is not None:  # the pushing arm goes ahead
                        on_reaching[list(LEFT_ARM if hand == 0 else RIGHT_ARM)] = True
                    vy = walk_speed(a.gain * left) if phase[i] == 0 and abs(left) > a.stop_tol else 0.0
                    vx = walk_speed(-a.gain * ahead) if phase[i] == 0 and ahead < -a.stop_tol_x else 0.0
                    command = np.array([vx, vy, np.clip(-1.5 * yaw, -1.0, 1.0) if phase[i] == 0 else 0.0])
            elif a.mode == "pushwalk":
                on_reaching[:] = False
                on_reaching[TORSO + list(LEFT_ARM) + list(RIGHT_ARM)] = True
                box = state["object_pos"][i, cube]
                planar = -o[0:2]
                dist = float(np.linalg.norm(planar))
                if hand is not None and dist > 1e-3:
                    u = planar / dist
                    side = 1.0 if hand == 0 else -1.0
                    behind_pt = box[:2] - u * APPROACH
                    des = behind_pt - np.array([a.hand_x, side * a.hand_y])
                    if behind and dist > a.stop_at:
                        phase[i] = 1
                        des = des + u * 0.3  # lead the cube: the body carries the hand along
                        step = reach[3 * hand:3 * hand + 3]
                        if np.linalg.norm(step) > a.lead:
                            reach[3 * hand:3 * hand + 3] = step / np.linalg.norm(step) * a.lead
                    elif dist <= a.stop_at:
                        phase[i] = 2
                    err = rot_z(np.array([*(des - pelvis[:2]), 0.0]), -yaw)[:2]
                    v = a.gain * err
                    if phase[i] == 1:
                        v = v / max(np.linalg.norm(v), 1e-6) * a.push_speed
                    elif phase[i] == 2 or np.linalg.norm(err) < 0.05:
                        v = np.zeros(2)
                    elif np.linalg.norm(v) < 0.3:
                        v = v / np.linalg.norm(v) * 0.3
                    command = np.array([np.clip(v[0], -0.5, 0.5), np.clip(v[1], -0.5, 0.5),
                                        np.clip(-1.5 * yaw, -1.0, 1.0)])
            elif a.mode == "compose" and hand is not None:
                step = rot_z(reach[3 * hand:3 * hand + 3], yaw)  # wrist − target, world frame
                target = o[3 + 3 * hand:6 + 3 * hand] + state["object_pos"][i, cube] - step
                rel = rot_z(target - pelvis, -yaw)
                side = 1.0 if hand == 0 else -1.0
                vx, vy = a.gain * (rel[0] - a.hand_x), a.gain * (rel[1] - side * a.hand_y)
                if np.hypot(vx, vy) < 0.2:
                    vx = vy = 0.0
                command = np.array([np.clip(vx, -0.5, 0.5), np.clip(vy, -0.5, 0.5), np.clip(-1.5 * yaw, -1.0, 1.0)])
                on_reaching[:] = False
                on_reaching[list(LEFT_ARM if hand == 0 else RIGHT_ARM)] = True
                if a.torso_on_reaching:
                    on_reaching[TORSO + list(LEFT_ARM) + list(RIGHT_ARM)] = True
            if i == a.trace and t % 5 == 0:
                print(f"t {t * env.dt:4.2f} s  phase {phase[i]}  pelvis y {pelvis[1]:+.3f}  command {command.round(2)}  "
                      f"wrists − cube {o[3:6].round(2)} {o[6:9].round(2)}  cube − goal {o[0:3].round(2)}")
            out[i, 0:3] = [2.0 * command[0], 2.0 * command[1], command[2]]  # walking's goal_scale
            out[i, 3:9] = reach
            out[i, 28:47] = np.where(on_reaching, SATURATED, -SATURATED)  # walking logits stay 0
        with torch.no_grad():
            actions, _, _ = blend_torch(torch.from_numpy(out), torch.from_numpy(obs), goal_dim, skills, 19)
        error_before = np.abs(obs[:, 0:3]).mean(axis=1)
        _, _, _, dones, info = env.step(actions.numpy())
        dones = dones.astype(bool)
        live = ~ended
        # The score is read after the last step before the end (a reset has replaced the obs).
        final[live & ~dones] = env.obs[live & ~dones, 0:3]
        final[live & dones] = obs[live & dones, 0:3]
        score[live & ~dones] = np.abs(env.obs[live & ~dones, 0:3]).mean(axis=1)
        score[live & dones] = error_before[live & dones]
        fell |= live & dones & ~info["time_outs"].astype(bool)
        ended |= dones
    extra = f" --walking {a.walking}" if a.walking else ""
    print(f"box_push {a.mode}{extra}, seed {a.seed}, {n} rollouts: {score.mean():.4f} ± {score.std():.4f} m, "
          f"falls {fell.sum()} / {n}; a hand behind the cube in {behind_ever.sum()} "
          f"({score[behind_ever].mean() if behind_ever.any() else float('nan'):.4f} m there, "
          f"{score[~behind_ever].mean() if (~behind_ever).any() else float('nan'):.4f} elsewhere)")
    along = -(final[:, :2] * start[:, :2]).sum(axis=1) / np.maximum(np.linalg.norm(start[:, :2], axis=1), 1e-6)
    print(f"  per axis |x| {np.abs(final[:, 0]).mean():.4f}  |y| {np.abs(final[:, 1]).mean():.4f}  "
          f"|z| {np.abs(final[:, 2]).mean():.4f} m; overshoot past the goal in {(along > 0.01).sum()} "
          f"(by {along[along > 0.01].mean() if (along > 0.01).any() else 0.0:.3f} m on average)")
    if a.dump:
        for i in np.argsort(-score):
            print(f"  {i:3d} start {start[i].round(3)} final {final[i].round(3)} behind {behind_ever[i]} fell {fell[i]}")


if __name__ == "__main__":
    main()
