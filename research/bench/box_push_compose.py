"""Can BoxPush step? Hand-written blends of walking and reaching, scored like `sb-eval`.

    python bench/box_push_compose.py [--skills-dir checkpoints/candidates] [--mode walkup] [--seed 0]

BoxPush's goals lie up to 0.8 m to the side, where a standing hand does not reach
(docs/scripted-blenders.md), so the robot has to step. Every mode pushes like the Rust script
(`crates/sb-blend/src/scripted/box_push.rs`, `push_reach`): the hand on the far side of the cube from its
goal goes behind the cube (over it if needed), then drives it to the goal, aiming `--x-bias`
beyond the push line, while the other hand keeps `--keep-away` from the cube. The knobs, each
measured against the script (docs/scripted-blenders.md, "box_push"): `--approach-x-bias` (the
approach aims further forward), `--boost-rate` (a stalled push aims further and further beyond
the goal), `--approach-gain` (the approach point moves forward while the wrist falls short of it
in x), `--left-step-delay` (a side-step to the left waits for the gait clock to let the left foot
lead); the mirror (pushes to the left run as the mirror image of pushes to the right, as in the
Rust script; `--no-mirror` turns it off), `--edge-margin` / `--edge-shift` (a cube near the
table's edge is pushed towards a goal further forward, more so while it is near the edge:
`--edge-gain`), `--x-bias-scale` / `--x-bias-low` (the x bias fades as the cube reaches its goal's
x, and turns the other way past it) and `--aligned`; `--behind-band` / `--band-centre` (the push's
targets blended across its tests' thresholds instead of switched, as a smooth network fitted to
the script does); `--hysteresis`, `--hold-within`, `--settle-steps`, `--step-shift`, `--stand-x`,
`--lane`, `--push-step`, `--hold-other`, `--turn-gain`, `--restep`, `--other-pull`, `--cube-x`,
`--lift-arms` and `--handover` (none better than the script);
the defaults are the Rust script's.
The summary splits the score by pushing hand and push length (a reaching skill that pushes worse
with one hand shows there), and says where the pushes end: stalled short of the goal, knocked
forward past it, or off the table, by the push's length.

- `walkup`: the Rust script (`box_push`), re-written here so its knobs can be varied: every joint
  on walking for a side-step that puts the pelvis in line with the push's midpoint (skipped for
  pushes within `--min-step` of it; it ends `--stop-tol` short), a 0.3-s standstill, then the push
  on reaching (`--reach-while-stepping`: the pushing arm on reaching meanwhile). The pelvis's place
  comes from the observation alone, as in Rust: the wrists' midpoint.
- `stand`: the push alone, every joint on reaching (the Rust script before the side-step).
- `memoryless`: `walkup` with no per-rollout state, as a network without memory would have to
  act: side-step while the pelvis (the simulator's) is more than `--min-step` from
  the midpoint between the cube *now* and its goal, then walking stands until the legs are still
  (`--settle-speed`), then the push; `--step-until` bars side-steps after that time.
- `compose`: per-joint weights as a learned blender would use them: the legs on walking, the
  pushing arm on reaching (`--torso-on-reaching`: torso and both arms), walking commanded so that
  the hand's target stays at `--hand-y` beside and `--hand-x` ahead of the pelvis.

Rollouts as `sb-eval --task box_push`: 2.5 s (`--episode-s`), no observation noise, pushes or
friction randomisation; the score is the mean per-axis |cube − goal| after the last step before the
episode ended; a fall is an episode that ended early. Also reported: how many rollouts ever got a
hand behind the cube and their score, the error per axis (|z| counts cubes knocked off the table,
1 m each) and overshoots; `--dump` lists every rollout.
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
SETTLE_STEPS, STEP_MAX = 15, 60
X_BIAS, KEEP_AWAY = 0.04, 0.30
SATURATED = 30.0
REST_WRIST_X, TABLE_EDGE_X, EDGE_MARGIN, EDGE_SHIFT, EDGE_GAIN, X_BIAS_FADE = 0.297, 0.55, 0.05, 0.05, 2.0, 0.05


def rot_z(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def push(o: np.ndarray, yaw: float, x_bias: float, keep_away: float, approach_x_bias: float = 0.0,
         boost: float = 0.0, shift: float = 0.0, goal_shift: float = 0.0, aligned: float = ALIGNED,
         band: float = 0.0, band_centre: float = 0.5, was_behind: bool = False, hysteresis: float = 0.0,
         lane: float = 0.0, lane_x: float = 0.08, push_step: float = MAX_STEP, swap: bool = False):
    """The script's push: (pushing hand 0 left / 1 right or None, reaching subgoal (6), behind?,
    the approach's forward shortfall (m, > 0: the wrist is behind its approach point in x))."""
    box_to_goal = -o[0:3] + np.array([goal_shift, 0.0, 0.0])
    planar = np.array([box_to_goal[0], box_to_goal[1], 0.0])
    reach = np.zeros(6)
    if np.linalg.norm(planar) <= 1e-3:
        return None, reach, False, 0.0
    u = planar / np.linalg.norm(planar)
    hand = 1 if u[1] >= 0 else 0
    if swap:  # `--handover`: the other hand takes the push over, pushing outwards
        hand = 1 - hand
    rel = o[3 + 3 * hand:6 + 3 * hand]  # wrist − cube, world frame
    along = rel[0] * u[0] + rel[1] * u[1]
    across = np.linalg.norm(np.array([rel[0], rel[1], 0.0]) - u * along)
    # `hysteresis`: a hand that was behind the cube last step stays so until it is this much further
    # outside each test (the switched tests chatter, and every approach step pulls the
    # pushing hand back off the cube).
    slack = hysteresis if was_behind else 0.0
    behind = along < -BEHIND + slack and across < aligned + slack and abs(rel[2]) < ALIGNED + slack
    shortfall = 0.0
    if band > 0.0:
        # The script's three targets blended by how far the hand is inside each test (smoothstep
        # over ±band/2 around its threshold) instead of switched: what a network that cannot
        # draw the tests' edges sharply does (docs/scripted-blenders.md, "Imitating the BoxPush script").
        def inside(margin: float) -> float:
            return smoothstep(margin / band + band_centre)

        s_behind = inside(-along - BEHIND) * inside(aligned - across) * inside(ALIGNED - abs(rel[2]))
        s_over = inside(along + BEHIND) * inside(APPROACH - across)
        pushing = box_to_goal - u * (CONTACT - boost) + np.array([x_bias, 0.0, 0.0])
        over = -u * APPROACH + np.array([0.0, 0.0, LIFT])
        plain = -u * APPROACH + np.array([approach_x_bias, 0.0, 0.0])  # the switched script's approach
        approach = s_over * over + (1.0 - s_over) * (plain + np.array([shift, 0.0, 0.0]))
        target = s_behind * pushing + (1.0 - s_behind) * approach
        # the shortfall in the share of the plain approach, the one place the script reports it
        shortfall = (1.0 - s_behind) * (1.0 - s_over) * float(plain[0] - rel[0])
        behind = s_behind > 0.5
    elif behind:
        target = box_to_goal - u * (CONTACT - boost) + np.array([x_bias, 0.0, 0.0])
    elif along > -BEHIND and across < APPROACH:
        target = -u * APPROACH + np.array([0.0, 0.0, LIFT])
    else:
        target = -u * APPROACH + np.array([approach_x_bias, 0.0, 0.0])
        shortfall = float(target[0] - rel[0])
        target = target + np.array([shift, 0.0, 0.0])
        # `lane`: a hand still short of the cube in x (by more than `lane_x`) and not yet `lane`
        # out on its side moves sideways first, at its own x (a hand that comes
        # straight at its approach point from the robot clips the cube's near corner and knocks
        # the cube forward, out of reach).
        if lane > 0.0 and rel[0] < -lane_x and -along < lane:
            target = -u * lane
            target[0] = rel[0]
    step = rel - target
    max_step = push_step if behind else MAX_STEP
    if np.linalg.norm(step) > max_step:
        step = step / np.linalg.norm(step) * max_step
    reach[3 * hand:3 * hand + 3] = rot_z(step, -yaw)
    other = o[6 - 3 * hand:9 - 3 * hand]  # the other wrist − cube
    d = np.array([other[0], other[1], 0.0])
    if np.linalg.norm(d) < keep_away:
        away = d / max(np.linalg.norm(d), 1e-9) * (keep_away - np.linalg.norm(d))
        reach[3 - 3 * hand:6 - 3 * hand] = rot_z(-away, -yaw)
    return hand, reach, behind, shortfall


def walk_speed(v: float, v_min: float = 0.3, v_max: float = 0.5) -> float:
    """A commanded speed the walking skill takes as a walk (it treats |v| < 0.2 as "stand")."""
    return float(np.sign(v) * np.clip(abs(v), v_min, v_max)) if abs(v) > 1e-6 else 0.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--skills-dir", default=str(ROOT / "checkpoints" / "candidates"))
    p.add_argument("--walking", help="walking policy folder (default: the one in --skills-dir)")
    p.add_argument("--mode", choices=["walkup", "stand", "compose", "memoryless"], default="walkup")
    p.add_argument("--settle-speed", type=float, default=0.1,
                   help="memoryless: reaching takes over once the legs' mean |joint speed| (obs units) is below this")
    p.add_argument("--step-until", type=float, default=float("inf"),
                   help="memoryless: no side-step after this time into the episode (s), as a blender seeing the time could act")
    p.add_argument("--rollouts", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episode-s", type=float, default=2.5, help="episode length (s); the task's is 2.5")
    p.add_argument("--x-bias", type=float, default=X_BIAS, help="the push aims this far beyond its line, forward (m)")
    p.add_argument("--approach-x-bias", type=float, default=0.0,
                   help="the approach beside the cube aims this far forward of it (m)")
    p.add_argument("--boost-rate", type=float, default=0.0, help="stalled pushes aim further by this (m/s)")
    p.add_argument("--boost-max", type=float, default=0.15, help="at most this much further (m)")
    p.add_argument("--stall-speed", type=float, default=0.05, help="a push stalls below this cube speed (m/s)")
    p.add_argument("--approach-gain", type=float, default=0.0,
                   help="the approach point moves forward by this × the wrist's forward shortfall per second (1/s)")
    p.add_argument("--approach-max", type=float, default=0.08, help="at most this far forward (m)")
    p.add_argument("--edge-gain", type=float, default=EDGE_GAIN,
                   help="the push also aims this × (edge margin − the cube's distance to the edge now) further forward")
    p.add_argument("--aligned", type=float, default=ALIGNED,
                   help="a hand counts as behind the cube within this distance across the push line (m)")
    p.add_argument("--x-bias-scale", type=float, default=X_BIAS_FADE,
                   help="the x bias is scaled by (goal − cube).x / this, clipped to [--x-bias-low, 1] (m; 0: off)")
    p.add_argument("--x-bias-low", type=float, default=-1.0, help="see --x-bias-scale")
    p.add_argument("--settle-steps", type=int, default=SETTLE_STEPS,
                   help="walkup: policy steps walking stands still between the side-step and the push")
    p.add_argument("--step-shift", type=float, default=0.0,
                   help="walkup: the side-step aims this much past the push's midpoint, towards the goal (m; 0: the "
                        "midpoint, the Rust script), so the pushing hand crosses less far past the pelvis's midline")
    p.add_argument("--stand-x", type=float, default=0.0,
                   help="walkup: the side-step also walks forward or back until the cube's goal lies this far "
                        "ahead of the pelvis (m; 0: sideways only, the Rust script)")
    p.add_argument("--min-step-x", type=float, default=0.05,
                   help="walkup with --stand-x: a step is taken when the goal is this much off in x (m)")
    p.add_argument("--hysteresis", type=float, default=0.0,
                   help="a hand behind the cube stays behind until it is this much further outside each of the "
                        "behind tests (m; 0: the Rust script's switched tests)")
    p.add_argument("--hold-within", type=float, default=0.0,
                   help="walkup: once the cube comes this close to its (shifted) goal, in the plane, the hands hold still "
                        "(both reaching subgoals zero) for the rest of the episode (m; 0: never)")
    p.add_argument("--behind-band", type=float, default=0.0,
                   help="blend the push's targets over this width around the script's behind / over-the-cube "
                        "tests instead of switching (m; 0: switch, as the script)")
    p.add_argument("--band-centre", type=float, default=0.5,
                   help="where the script's threshold sits within the ramp (0.5: its middle; 1: its inner end, so "
                        "the whole ramp lies outside the script's region; 0: its outer end, the ramp wholly inside)")
    p.add_argument("--turn-gain", type=float, default=0.0,
                   help="walkup: while pushing, the legs on walking turn at this × the cube's y to go (rad/s per m; 0: off)")
    p.add_argument("--turn-max", type=float, default=1.0, help="see --turn-gain: at most this fast (rad/s)")
    p.add_argument("--turn-until", type=float, default=0.03, help="see --turn-gain: stop turning this close in y (m)")
    p.add_argument("--other-pull", type=float, nargs=2, metavar=("DX", "DY"),
                   help="walkup: while pushing, the other hand is asked DX forward and DY further to its side (m)")
    p.add_argument("--restep", type=float, default=0.0,
                   help="walkup: a push whose cube is this far past the pelvis's midline side-steps again (m; 0: off)")
    p.add_argument("--restep-min", type=float, default=0.08, help="see --restep: only while this far from the goal (m)")
    p.add_argument("--restep-count", type=int, default=1, help="see --restep: at most this many times")
    p.add_argument("--cube-x", type=float, default=0.0,
                   help="walkup: also walk forward until the cube is this far ahead of the pelvis (the simulator's; m; 0: off)")
    p.add_argument("--lift-arms", type=float, default=0.0,
                   help="walkup: while stepping, both arms on reaching hold the wrists this far above the cube (m; 0: off)")
    p.add_argument("--handover", type=float, default=0.0,
                   help="walkup: once a push of at least --handover-min has covered this share of its length, the "
                        "other hand takes it over, pushing outwards on its own side (0: off)")
    p.add_argument("--handover-min", type=float, default=0.25, help="see --handover (m)")
    p.add_argument("--handover-pelvis", action="store_true",
                   help="see --handover: switch once the cube is --handover-at past the simulator's pelvis instead")
    p.add_argument("--handover-at", type=float, default=0.0, help="see --handover-pelvis (m)")
    p.add_argument("--lane", type=float, default=0.0,
                   help="a hand short of the cube in x first moves this far out on its side (m; 0: off, the script)")
    p.add_argument("--lane-x", type=float, default=0.08, help="see --lane: short by more than this in x (m)")
    p.add_argument("--push-step", type=float, default=MAX_STEP,
                   help="largest hand displacement asked for while pushing (m; the script: every mode's 0.25)")
    p.add_argument("--hold-other", action="store_true",
                   help="the other hand holds where it was when the push began (the script: a zero subgoal)")
    p.add_argument("--keep-away", type=float, default=KEEP_AWAY, help="the other hand keeps this far from the cube (m)")
    p.add_argument("--gain", type=float, default=1.5, help="walking command per metre to go (1/s)")
    p.add_argument("--min-step", type=float, default=0.2, help="walkup: shorter side-steps are skipped (m)")
    p.add_argument("--stop-tol", type=float, default=0.12, help="walkup: the side-step ends this short (m)")
    p.add_argument("--left-step-delay", type=float, default=0.0,
                   help="walkup: a side-step to the left (+y) waits this long after the reset (s): the "
                        "gait clock starts with the right foot leading, so a left step begins late")
    p.add_argument("--reach-while-stepping", action="store_true",
                   help="walkup: the pushing arm on reaching during the side-step and the standstill")
    p.add_argument("--hand-y", type=float, default=0.15, help="compose: sideways place of the pushing hand (m)")
    p.add_argument("--hand-x", type=float, default=0.55, help="compose: forward place of the hand's target (m)")
    p.add_argument("--torso-on-reaching", action="store_true", help="compose: torso and both arms on reaching")
    p.add_argument("--no-mirror", dest="mirror", action="store_false",
                   help="pushes to the left (+y, the right hand's) run as they are, not as the mirror image of a "
                        "push to the right (where the script and both skills see the mirrored observation and "
                        "the joints get the mirrored action; the Rust script's PUSH_MIRROR_LEFT)")
    p.add_argument("--edge-margin", type=float, default=EDGE_MARGIN,
                   help="a cube starting closer than this to the table's near edge (m; estimated from the "
                        "wrists at the start) is pushed towards a goal moved --edge-shift further forward")
    p.add_argument("--edge-shift", type=float, default=EDGE_SHIFT, help="see --edge-margin (m)")
    p.add_argument("--trace", type=int, default=-1, metavar="K", help="print rollout K every 0.1 s")
    p.add_argument("--dump", action="store_true", help="print every rollout, worst first")
    a = p.parse_args()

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

    phase = np.zeros(n, int)  # walkup: 0 side-step, 1 standstill, 2 push
    phase_steps = np.zeros(n, int)
    ended, fell, behind_ever = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    score = np.zeros(n)
    final = np.zeros((n, 3))  # cube − goal when the score is read
    start = env.obs[:, 0:3].copy()
    cube_start = env.state()["object_pos"][:, cube].copy()  # world; the table's near edge is at x 0.55
    boost, last_cube = np.zeros(n), env.obs[:, 0:2].copy()
    was_behind, holding = np.zeros(n, bool), np.zeros(n, bool)
    shift = np.zeros(n)  # the approach point's forward shift (`--approach-gain`)
    cube_end, pelvis_end = np.zeros((n, 2)), np.zeros((n, 2))
    restepped, restepping = np.zeros(n, int), np.zeros(n, bool)  # `--restep`
    swapped = np.zeros(n, bool)  # `--handover`
    hold_at = np.full((n, 3), np.nan)  # `--hold-other`: the other wrist − goal when the push began
    # `--mirror`: the Rust script's mirror (crates/sb-blend/src/mirror.rs), decided once per
    # rollout from the push's direction at the start.
    mirror = sb._native.EpisodeMirror("box_push", "left_pushes") if a.mirror else None
    # The cube's place from the observation at the start: the rest wrists sit REST_WRIST_X ahead of
    # the pelvis; the table's near edge is TABLE_EDGE_X ahead of it.
    cube_x_seen = REST_WRIST_X - 0.5 * (env.obs[:, 3] + env.obs[:, 6])
    goal_shift = np.where(cube_x_seen - TABLE_EDGE_X < a.edge_margin, a.edge_shift, 0.0)
    start_x = env.obs[:, 0].copy()  # cube − goal in x at the start (the mirror keeps x)
    for t in range(env.max_episode_length):
        real_obs, state = env.obs.copy(), env.state()
        obs = mirror.observe(real_obs) if mirror else real_obs.copy()
        out = np.zeros((n, 3 + 6 + 2 * 19), np.float32)
        for i in range(n):
            o, yaw = obs[i], float(obs[i, yaw_at])
            x_bias = a.x_bias
            if a.x_bias_scale > 0:  # the bias fades as the cube reaches its goal's x (or the shifted one)
                x_bias *= float(np.clip((goal_shift[i] - o[0]) / a.x_bias_scale, a.x_bias_low, 1.0))
            # The cube's place now: where it started (seen at the start) plus how far it has moved,
            # which the goal's fixed place gives: (cube − goal) now − (cube − goal) at the start.
            cube_x_now = cube_x_seen[i] + o[0] - start_x[i]
            dyn_shift = a.edge_gain * max(0.0, a.edge_margin - (cube_x_now - TABLE_EDGE_X))
            hand, reach, behind, shortfall = push(o, yaw, x_bias, a.keep_away, a.approach_x_bias, boost[i], shift[i],
                                                  goal_shift[i] + dyn_shift, a.aligned, a.behind_band,
                                                  a.band_centre, bool(was_behind[i]), a.hysteresis, a.lane, a.lane_x,
                                                  a.push_step, bool(swapped[i]))
            was_behind[i] = behind
            if a.handover > 0 and phase[i] == 2 and not swapped[i] and abs(start[i, 1]) >= a.handover_min:
                if a.handover_pelvis:  # the simulator's pelvis: the cube past its midline by handover_at
                    flip = 1.0 if np.sign(o[1]) == np.sign(real_obs[i, 1]) else -1.0
                    cube_rel = flip * float(state["object_pos"][i, cube][1] - state["base_pos"][i][1])
                    swapped[i] = cube_rel * -np.sign(o[1]) > a.handover_at
                else:  # from the observation: the cube has covered `--handover` of its push
                    swapped[i] = abs(o[1]) < (1.0 - a.handover) * abs(start[i, 1])
            to_goal = o[0:2] - np.array([goal_shift[i] + dyn_shift, 0.0])
            holding[i] |= phase[i] == 2 and bool(np.linalg.norm(to_goal) < a.hold_within)
            if holding[i]:
                reach = np.zeros(6)
            if a.other_pull is not None and hand is not None and phase[i] == 2:
                # `--other-pull DX DY`: the other hand is asked, every step, DX forward and DY
                # further out on its own side of where it is (the goal's side), so that the torso
                # turns the pushing shoulder towards the goal.
                other = 1 - hand
                side = 1.0 if hand == 0 else -1.0  # the left hand pushes towards −y
                if np.linalg.norm(o[3 + 3 * other:5 + 3 * other]) >= a.keep_away:
                    reach[3 * other:3 * other + 3] = -np.array([a.other_pull[0], -side * a.other_pull[1], 0.0])
            if a.hold_other and hand is not None and phase[i] == 2:
                # `--hold-other`: the other hand holds where it was when the push began (tracked
                # in the world through the cube's displacement, which cube − goal gives), unless
                # keeping away from the cube (with a zero subgoal it drifts in).
                other = 1 - hand
                if np.isnan(hold_at[i, 0]):
                    hold_at[i] = o[3 + 3 * other:6 + 3 * other] + o[0:3]
                rel_other = o[3 + 3 * other:6 + 3 * other]
                if np.linalg.norm(rel_other[:2]) >= a.keep_away:
                    reach[3 * other:3 * other + 3] = rot_z(rel_other - (hold_at[i] - o[0:3]), -yaw)
            # A hand that stops short of its approach point in x gets one further forward, like a
            # controller's integral term; only during the push phase (walkup's phase 2).
            if phase[i] == 2 or a.mode != "walkup":
                shift[i] = np.clip(shift[i] + a.approach_gain * shortfall * env.dt, 0.0, a.approach_max)
            # A stalled push (behind the cube, the cube not moving, still short of its goal)
            # aims further and further beyond it, like a controller's integral term.
            moved = np.linalg.norm(o[0:2] - last_cube[i])
            last_cube[i] = o[0:2]
            if behind and moved < a.stall_speed * env.dt and np.linalg.norm(o[0:2]) > 0.03:
                boost[i] = min(boost[i] + a.boost_rate * env.dt, a.boost_max)
            elif not behind:
                boost[i] = 0.0
            behind_ever[i] |= behind and not ended[i]
            command, on_reaching = np.zeros(3), np.ones(19, bool)
            pelvis = state["base_pos"][i]
            if a.mode == "walkup":
                # The pelvis's sideways place relative to the cube, from the observation alone:
                # the wrists' midpoint (the arms are on walking, near-symmetric, until the push).
                left = -0.5 * o[1] - 0.5 * (o[4] + o[7]) - a.step_shift * np.sign(o[1])
                # `--stand-x`: how far the goal lies ahead of where it should (the goal's x ahead of
                # the pelvis, seen from the wrists like the cube's place: REST_WRIST_X).
                fwd = (REST_WRIST_X - 0.5 * (o[3] + o[6]) - o[0] - a.stand_x) if a.stand_x > 0 else 0.0
                if a.cube_x > 0:  # `--cube-x`: the simulator's pelvis, an upper bound
                    fwd = float(state["object_pos"][i, cube][0] - pelvis[0] - a.cube_x)
                if a.restep > 0:
                    # `--restep`: a push whose cube has gone `--restep` past the pelvis's midline
                    # (the simulator's pelvis, an upper bound) while still more than
                    # `--restep-min` from its goal stops, side-steps to the midpoint of what is
                    # left, and pushes again: the hand stalls 0.03-0.09 m past the midline.
                    flip = 1.0 if np.sign(o[1]) == np.sign(real_obs[i, 1]) else -1.0  # the mirror flips y
                    cube_rel = flip * float(state["object_pos"][i, cube][1] - pelvis[1])  # obs frame
                    if phase[i] == 2 and restepped[i] < a.restep_count and abs(o[1]) > a.restep_min \
                            and cube_rel * -np.sign(o[1]) > a.restep:
                        phase[i], phase_steps[i], restepped[i], restepping[i] = 0, 0, restepped[i] + 1, True
                    if restepping[i]:
                        left = cube_rel - 0.5 * o[1]
                        if phase[i] == 2:
                            restepping[i] = False
                if t == 0:
                    phase[i] = 0 if abs(left) > a.min_step or abs(fwd) > a.min_step_x else 2
                if phase[i] == 0 and (np.hypot(left, fwd) < a.stop_tol or phase_steps[i] >= STEP_MAX):
                    phase[i], phase_steps[i] = 1, 0
                elif phase[i] == 1 and phase_steps[i] >= a.settle_steps:
                    phase[i] = 2
                phase_steps[i] += 1
                if phase[i] < 2:
                    on_reaching[:] = False
                    if a.reach_while_stepping and hand is not None:  # the pushing arm goes ahead
                        on_reaching[list(LEFT_ARM if hand == 0 else RIGHT_ARM)] = True
                    if a.lift_arms > 0:
                        # `--lift-arms`: both arms on reaching hold the wrists this far above the
                        # cube's centre while walking up to the table (the forearms,
                        # held forward at the cube's height, knock it off when the robot comes closer).
                        on_reaching[list(LEFT_ARM) + list(RIGHT_ARM)] = True
                        reach = np.zeros(6)
                        reach[2], reach[5] = o[5] - a.lift_arms, o[8] - a.lift_arms
                    if phase[i] == 0 and left > 0 and t * env.dt < a.left_step_delay:
                        phase_steps[i] -= 1  # standing until the gait clock lets the left foot lead
                    elif phase[i] == 0:
                        dist = np.hypot(left, fwd)
                        speed = walk_speed(a.gain * dist) / max(dist, 1e-9)
                        v = rot_z(np.array([speed * fwd, speed * left, 0.0]), -yaw)
                        command = np.array([v[0], v[1], np.clip(-1.5 * yaw, -1.0, 1.0)])
                if phase[i] == 2 and a.turn_gain > 0 and hand is not None:
                    # `--turn-gain`: the legs on walking turn the body towards the push's goal while
                    # the arms push (long pushes stall 0.1-0.15 m past the pelvis's
                    # midline, where the pushing hand no longer reaches the cube's x).
                    on_reaching[list(LEGS)] = False
                    wz = float(np.clip(-a.turn_gain * o[1], -a.turn_max, a.turn_max))
                    command = np.array([0.0, 0.0, wz if abs(o[1]) > a.turn_until else 0.0])
            elif a.mode == "memoryless":
                # No per-rollout state: the phase is a function of this step's observation (and
                # the true pelvis, an upper bound). The push's midpoint: between the cube *now*
                # and its goal.
                left = -0.5 * o[1] - (pelvis - state["object_pos"][i, cube])[1]
                if abs(left) > a.min_step and t * env.dt < a.step_until:
                    on_reaching[:] = False
                    v = rot_z(np.array([0.0, walk_speed(a.gain * left), 0.0]), -yaw)
                    command = np.array([v[0], v[1], np.clip(-1.5 * yaw, -1.0, 1.0)])
                elif np.abs(o[30:40]).mean() > a.settle_speed:
                    on_reaching[:] = False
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
                      f"wrists − cube {o[3:6].round(2)} {o[6:9].round(2)}  cube − goal {o[0:3].round(2)}  "
                      f"cube {state['object_pos'][i, cube].round(2)}  pelvis x, z {pelvis[[0, 2]].round(2)}  "
                      f"pitch {state['rpy'][i, 1]:+.2f}")
            out[i, 0:3] = [2.0 * command[0], 2.0 * command[1], command[2]]  # walking's goal_scale
            out[i, 3:9] = reach
            out[i, 28:47] = np.where(on_reaching, SATURATED, -SATURATED)  # walking logits stay 0
        with torch.no_grad():
            actions, _, _ = blend_torch(torch.from_numpy(out), torch.from_numpy(obs), goal_dim, skills, 19)
            if mirror:
                actions = torch.from_numpy(mirror.restore(actions.numpy()))
        obs = real_obs
        live_now = ~ended
        cube_end[live_now] = state["object_pos"][live_now, cube, :2]  # the last step each rollout lived
        pelvis_end[live_now] = state["base_pos"][live_now, :2]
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
    # Per pushing hand (a push to the left, +y, takes the right hand) and push length.
    right_hand, far = start[:, 1] < 0, np.abs(start[:, 1]) >= 0.2
    for name, h in (("left", ~right_hand), ("right", right_hand)):
        parts = [f"{'|dy| ≥ 0.2' if f else '|dy| < 0.2'}: {score[h & (far == f)].mean():.4f} (n {(h & (far == f)).sum()})"
                 for f in (False, True) if (h & (far == f)).any()]
        print(f"  {name} hand: {score[h].mean():.4f} m (n {h.sum()}), never behind the cube in "
              f"{(h & ~behind_ever).sum()}; " + ", ".join(parts))
    # Where the pushes end, by the push's sideways length: how far short of the goal
    # the cube stopped along y, the share stopped more than 5 cm short, the share knocked more
    # than 5 cm past the goal in x (away from the robot), and each one's share of the error.
    length = np.abs(start[:, 1])
    remaining = final[:, 1] * np.sign(start[:, 1])  # > 0: short of the goal
    on_table = final[:, 2] > -0.2
    short, knocked = (remaining > 0.05) & on_table, (final[:, 0] > 0.05) & on_table
    print(f"  stalled > 5 cm short in y: {short.sum()} / {n} ({score[short].sum() / score.sum():.0%} of the error); "
          f"knocked > 5 cm past the goal in x: {knocked.sum()} ({score[knocked].sum() / score.sum():.0%}); "
          f"off the table {(~on_table).sum()} ({score[~on_table].sum() / score.sum():.0%})")
    # How far past the pelvis's midline (sideways, in the push's direction) the cube ended.
    past = (cube_end[:, 1] - pelvis_end[:, 1]) * -np.sign(start[:, 1])
    for lo in (0.0, 0.1, 0.2, 0.3, 0.4):
        m = (length >= lo) & (length < lo + 0.1)
        if m.any():
            print(f"    push {lo:.1f}-{lo + 0.1:.1f} m: n {m.sum():3d}, {score[m].mean():.4f} m, short in y by "
                  f"{remaining[m].mean():+.3f} on average, stalled {short[m].mean():.0%}, knocked {knocked[m].mean():.0%}; "
                  f"the stalled ones ended {np.median(past[m & short]) if (m & short).any() else float('nan'):+.2f} m "
                  f"past the pelvis's midline (median)")
    off = final[:, 2] < -0.2
    print(f"  cube x seen at the start − true: {np.abs(cube_x_seen - cube_start[:, 0]).max():.3f} m at most")
    print(f"  cubes off the table: {off.sum()} / {n}; by the cube's start x (world, the table edge at 0.55): " + ", ".join(
        f"[{lo:.3f}, {lo + 0.025:.3f}) {off[(cube_start[:, 0] >= lo) & (cube_start[:, 0] < lo + 0.025)].sum()} / "
        f"{((cube_start[:, 0] >= lo) & (cube_start[:, 0] < lo + 0.025)).sum()}" for lo in (0.55, 0.575, 0.6, 0.625)))
    if a.dump:
        for i in np.argsort(-score):
            print(f"  {i:3d} cube at {cube_start[i, :2].round(3)} start {start[i].round(3)} final {final[i].round(3)} behind {behind_ever[i]} fell {fell[i]}")


if __name__ == "__main__":
    main()
