#!/usr/bin/env python3
"""Where on BoxPush's table a standing robot's hand can go, and what that leaves of the task.

    python bench/reach_table_map.py [--policy checkpoints/candidates/h1_reaching] [--plot map.png]

1. **Map**: the reaching skill holds the left wrist on a grid of points at the cube's height
   (z 1.07 m, 2 cm above the cube centre; x 0.30–0.75 m ahead of the pelvis, y −0.5…+0.8 m) for
   1.5 s from a standing reset, the right hand holding its start; per point the mean planar
   distance |wrist − target| in x, y (the right hand's map is this one mirrored, y → −y).
2. **BoxPush**: over the task's own spawns (cube and goal drawn by the `box_push` env), a push
   needs the pushing hand (on the cube's far side from the goal, 6 cm from the cube centre: the
   scripted blender's contact point) at the start and at the goal point. A push is *reachable*
   if the map reaches both within `--tol`; the *ceiling* is the task metric had every push gone
   perfectly as far as the hand reaches along its line (nearest reachable grid point) and the cube
   stayed elsewhere where it was: the best a script that keeps the robot standing could score.
No observation noise, pushes or friction randomisation.
"""
import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy

QUIET = dict(obs_noise=False, push_interval_s=0, friction_randomization=False, init_walking_prob=0)
XS = np.round(np.arange(0.30, 0.751, 0.05), 2)
YS = np.round(np.arange(-0.50, 0.801, 0.10), 2)
HEIGHT = 1.07
CONTACT = 0.06  # the scripted blender's PUSH_CONTACT


def reach_map(policy, repeats, seed):
    """Planar error (len(XS) × len(YS)) of the left wrist held at each grid point, and the falls."""
    points = [(x, y) for x in XS for y in YS]
    n = len(points) * repeats
    env = sb.make("h1_reaching", n, seed=seed, threads=1, episode_s=5, **QUIET)
    env.reset()
    s = env.state()
    base, yaw = s["base_pos"], s["rpy"][:, 2]
    right = s["link_pos"][:, list(s["link_names"]).index("right_wrist_link")]
    xy = np.repeat(np.array(points, np.float32), repeats, axis=0)
    c, sn = np.cos(yaw), np.sin(yaw)
    goals = np.zeros((n, 6), np.float32)
    goals[:, 0] = base[:, 0] + c * xy[:, 0] - sn * xy[:, 1]
    goals[:, 1] = base[:, 1] + sn * xy[:, 0] + c * xy[:, 1]
    goals[:, 2] = HEIGHT
    goals[:, 3:] = right
    env.set_goals(goals)
    obs, fell = env.obs.copy(), np.zeros(n, bool)
    for _ in range(int(1.5 / env.dt)):
        obs, _, _, done, info = env.step(policy(obs))
        obs = obs.copy()
        fell |= done.astype(bool) & ~info["time_outs"].astype(bool)
    err = np.linalg.norm(obs[:, 0:2], axis=1)  # wrist − target, heading frame
    err[fell] = np.inf
    return err.reshape(len(XS), len(YS), repeats).mean(2), int(fell.sum())


def boxpush_spawns(n, seed):
    """Cube and goal positions, relative to the pelvis, as the box_push env draws them."""
    env = sb.make("box_push", n, seed=seed, threads=1, **QUIET)
    env.reset()
    s = env.state()
    base = s["base_pos"][:, None, :2]
    return s["object_pos"][:, 1, :2] - base[:, 0], s["object_pos"][:, 2, :2] - base[:, 0]


def reachable(err_map, tol):
    """A function telling for points (x, y) of the left hand whether the map reaches them."""
    ok = err_map <= tol

    def f(p):
        i = np.clip(np.round((p[:, 0] - XS[0]) / 0.05).astype(int), 0, len(XS) - 1)
        j = np.clip(np.round((p[:, 1] - YS[0]) / 0.10).astype(int), 0, len(YS) - 1)
        inside = (p[:, 0] >= XS[0] - 0.025) & (p[:, 0] <= XS[-1] + 0.025) & (p[:, 1] >= YS[0] - 0.05) & (
            p[:, 1] <= YS[-1] + 0.05)
        return inside & ok[i, j]
    return f


def boxpush_ceiling(err_map, tol, cube, goal):
    """Fraction of reachable pushes, and the metric had each push gone as far as the hand reaches."""
    left_ok = reachable(err_map, tol)

    def hand_ok(p, right_hand):
        q = p.copy()
        q[right_hand, 1] *= -1  # the right hand's map is the left one's mirror
        return left_ok(q)

    d = goal - cube
    u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-6)
    right_hand = u[:, 1] >= 0  # pushing left takes the right hand, as the script does
    full = hand_ok(cube - CONTACT * u, right_hand) & hand_ok(goal - CONTACT * u, right_hand)
    # Along each push line, the furthest fraction the hand reaches (start point reachable).
    end = cube.copy()
    started = hand_ok(cube - CONTACT * u, right_hand)
    for f in np.linspace(0, 1, 41):
        p = cube + f * d
        ok = started & hand_ok(p - CONTACT * u, right_hand)
        started &= ok
        end[ok] = p[ok]
    # The task metric: mean over x, y, z of |cube − goal| (z error 0 on the table).
    return full.mean(), (np.abs(end - goal).sum(1) / 3).mean(), (np.abs(cube - goal).sum(1) / 3).mean()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="checkpoints/candidates/h1_reaching", help="exported reaching policy")
    p.add_argument("--repeats", type=int, default=3, help="robots per grid point")
    p.add_argument("--tol", type=float, default=0.03, help="planar error (m) that counts as reached")
    p.add_argument("--spawns", type=int, default=2000, help="BoxPush episodes drawn for the ceiling")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--plot", help="write the map as a PNG heat map with the cube and goal ranges")
    a = p.parse_args()
    err, falls = reach_map(load_policy(a.policy), a.repeats, a.seed)
    print(f"reaching policy: {a.policy}; left wrist held at z {HEIGHT} m for 1.5 s, {a.repeats} robots per point, "
          f"{falls} falls\n\nplanar |wrist − target| (m), rows x ahead of the pelvis, columns y (left +)\n")
    print("| x \\ y | " + " | ".join(f"{y:+.1f}" for y in YS) + " |\n|---|" + "---|" * len(YS))
    for i, x in enumerate(XS):
        print(f"| {x:.2f} | " + " | ".join("fall" if not np.isfinite(e) else f"{e:.2f}" for e in err[i]) + " |")
    cube, goal = boxpush_spawns(a.spawns, a.seed)
    full, ceiling, untouched = boxpush_ceiling(err, a.tol, cube, goal)
    print(f"\nBoxPush over {a.spawns} spawns: pushes whose start and goal points the hand reaches within "
          f"{a.tol} m: {100 * full:.0f} %; standing ceiling (each push perfect as far as the hand reaches) "
          f"{ceiling:.4f} m; the cube left alone {untouched:.4f} m")
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(8, 4.5))
        im = ax.imshow(np.where(np.isfinite(err), err, np.nan), origin="lower", cmap="viridis_r", vmin=0, vmax=0.15,
                       extent=(YS[0] - 0.05, YS[-1] + 0.05, XS[0] - 0.025, XS[-1] + 0.025), aspect="auto")
        fig.colorbar(im, label="planar |wrist − target| after 1.5 s (m)")
        ax.add_patch(plt.Rectangle((-0.3, 0.55), 0.6, 0.1, fill=False, ec="w", lw=2, label="cube centre spawn"))
        ax.scatter(goal[:300, 1], goal[:300, 0], s=3, c="r", label="cube goals")
        ax.axhline(0.55, color="w", ls=":", lw=1)
        ax.set_xlabel("y (m, left +)")
        ax.set_ylabel("x ahead of the pelvis (m)")
        ax.invert_xaxis()
        ax.set_title(f"Left wrist at table height, {a.policy.rstrip('/').split('/')[-1]}")
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=110)
        print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
