//! Goals of the four skills: how they are sampled and how they enter the observation.

use crate::math::wrap_angle;
use crate::{Rotation, Vector};

use super::rng::Rng;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Goal {
    /// Body-frame velocity command (vx, vy, ωz); in heading mode, the heading that steers ωz.
    Velocity { cmd: [f32; 3], heading: Option<f32> },
    /// Both wrist targets, world (env-local) frame.
    Wrists { target: [Vector; 2] },
    /// Pelvis height target, m.
    Height { z: f32 },
    /// Foot (ankle-link) xy targets.
    Feet { target: [[f32; 2]; 2] },
    /// BoxPush: where the cube starts this episode and where it should go.
    Box { spawn: Vector, target: Vector },
    /// One wrist (0 = left, 1 = right) to a point, world frame (ButtonPress).
    Wrist { hand: usize, target: Vector },
}

/// What the goal observation is measured against.
#[derive(Clone, Copy, Debug, Default)]
pub struct GoalView {
    pub base_z: f32,
    /// Base yaw: wrist targets are observed in the heading frame.
    pub yaw: f32,
    pub wrists: [Vector; 2],
    pub feet: [Vector; 2],
    /// The task's movable object (BoxPush cube): position and linear velocity.
    pub object: [Vector; 2],
}

/// How skill goals are drawn: the walking command's ranges and shares, and reaching's share of
/// table-height targets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandRanges {
    pub vx: (f32, f32),
    pub vy: (f32, f32),
    /// ωz, rad/s, sampled directly (yaw-rate mode).
    pub yaw_rate: (f32, f32),
    /// Heading mode (the official one): ωz steers towards a heading drawn from this range instead.
    pub heading: Option<(f32, f32)>,
    /// Share of commands that are exactly zero (stand still), on top of the official zeroing of
    /// ‖(vx, vy)‖ < 0.2.
    pub stand_prob: f32,
    /// Share of the other commands whose every component is one of {its range's low end, 0, its
    /// high end}: the corners and edges of the command box, where a uniform draw rarely goes
    /// (|ωz| > 0.9 rad/s in one command of ten) and where the walking falls were.
    pub edge_prob: f32,
    /// Reaching: share of each hand's targets drawn from `REACH_TABLE_X` × `REACH_TABLE_Z`
    /// (BoxPush's cube band) instead of the whole target space.
    pub reach_table_prob: f32,
    /// Reaching: the cube band's forward end (m past the rest wrist; `REACH_TABLE_X.1` by default)
    /// and how far the shoulder may lean for its targets (`REACH_LEAN` by default). Opt-in, so
    /// that the committed runs resume on the band they trained on. And how far across its rest
    /// place (towards the midline, m) a band target may lie (−`REACH_Y_OUTWARD.0` by default):
    /// BoxPush's long pushes end the pushing hand up to 0.4 m across, where the default band
    /// never goes past 0.09 m beyond the midline.
    pub reach_table_x_max: f32,
    pub reach_table_lean: f32,
    pub reach_table_y_across: f32,
}

/// Where the robot's wrists and feet are when it stands in the default pose; goals are offsets.
#[derive(Clone, Copy, Debug)]
pub struct Anchors {
    pub wrists: [Vector; 2],
    pub shoulders: [Vector; 2],
    pub feet: [[f32; 2]; 2],
}

pub fn sample_velocity(rng: &mut Rng, r: &CommandRanges) -> Goal {
    if r.stand_prob > 0.0 && rng.unit() < r.stand_prob {
        return Goal::Velocity { cmd: [0.0; 3], heading: None };
    }
    let edges = r.edge_prob > 0.0 && rng.unit() < r.edge_prob;
    // One of {lo, 0, hi} (0 only inside the range), or uniform.
    let draw = |rng: &mut Rng, (lo, hi): (f32, f32)| {
        if !edges {
            return rng.uniform(lo, hi);
        }
        let k = (rng.unit() * 3.0) as usize;
        [lo, if lo < 0.0 && hi > 0.0 { 0.0 } else { lo }, hi][k.min(2)]
    };
    let mut cmd = [draw(rng, r.vx), draw(rng, r.vy), 0.0];
    // The official zeroing: small planar commands become "stand" (turning in place stays).
    if (cmd[0] * cmd[0] + cmd[1] * cmd[1]).sqrt() < 0.2 {
        cmd[0] = 0.0;
        cmd[1] = 0.0;
    }
    match r.heading {
        Some((lo, hi)) => Goal::Velocity { cmd, heading: Some(rng.uniform(lo, hi)) },
        None => {
            cmd[2] = draw(rng, r.yaw_rate);
            Goal::Velocity { cmd, heading: None }
        }
    }
}

/// Heading mode: ωz steers towards the commanded heading, every step (yaw-rate mode: unchanged).
pub fn steer_heading(goal: &mut Goal, yaw: f32) {
    if let Goal::Velocity { cmd, heading: Some(heading) } = goal {
        cmd[2] = (0.5 * wrap_angle(*heading - yaw)).clamp(-1.0, 1.0);
    }
}

/// A point on the 0.25 m sphere around the rest wrist, inside the hand's reachable box
/// (left hand: y ∈ (−0.10, 0.25); right hand mirrored), as the official `sample_wp`. FarReach
/// adds its centre offset to these.
fn wrist_offset(rng: &mut Rng, side: f32) -> Vector {
    loop {
        let v = Vector::new(rng.normal(), rng.normal(), rng.normal());
        if v.length() < 1e-6 {
            continue;
        }
        let p = v.normalize() * 0.25;
        let y = p.y * side;
        if p.x > -0.10 && p.x < 0.25 && y > -0.10 && y < 0.25 && p.z.abs() < 0.25 {
            return p;
        }
    }
}

/// The reaching skill's target space, as offsets from the rest wrist (x forward, y outward for
/// either hand, z up). **Deviation** from the official 0.25-m sphere: it covers what the tasks ask
/// of a hand once the robot stands near the goal (docs/deviations.md): FarReach's height band (up to
/// +0.75 m), BoxPush's cube and table (forward past the cube centre, down to table height,
/// sideways across the midline).
pub const REACH_X: (f32, f32) = (-0.15, 0.50);
pub const REACH_Y_OUTWARD: (f32, f32) = (-0.30, 0.35);
pub const REACH_Z: (f32, f32) = (-0.25, 0.75);
/// Targets farther than this from the shoulder are out of the arm's reach (0.61 m shoulder to
/// wrist, fully stretched) and are drawn again; the shoulder may come forward by up to
/// `REACH_LEAN` (the robot leans from the hips), which is what reaches past +0.3 m forward.
pub const REACH_MAX_FROM_SHOULDER: f32 = 0.58;
pub const REACH_LEAN: f32 = 0.20;
/// BoxPush's cube band, as offsets from the rest wrist (x forward, z up): beside the cube on the
/// table, 0.55–0.65 m ahead of the pelvis at 1.0–1.1 m. The whole target space puts 1.6 % of a
/// hand's targets there (x > +0.25, −0.09 < z < +0.03), and at the cube's far end (0.65 m ahead,
/// z 1.07 m) reaching 12,899 held the wrist 6–9 cm short (docs/deviations.md). Same filters as
/// every target (the arm's reach, the chest).
pub const REACH_TABLE_X: (f32, f32) = (0.15, 0.40);
pub const REACH_TABLE_Z: (f32, f32) = (-0.10, 0.05);
/// Targets inside this box in front of the chest (robot frame: x below, |y| below) would drive
/// the hand through the torso, and are drawn again.
const CHEST: (f32, f32) = (0.15, 0.20);

fn wide_wrist_target(rng: &mut Rng, wrist: Vector, shoulder: Vector, side: f32, r: &CommandRanges) -> Vector {
    let (x, y, z, lean) = if r.reach_table_prob > 0.0 && rng.unit() < r.reach_table_prob {
        let y = (-r.reach_table_y_across, REACH_Y_OUTWARD.1);
        ((REACH_TABLE_X.0, r.reach_table_x_max), y, REACH_TABLE_Z, r.reach_table_lean)
    } else {
        (REACH_X, REACH_Y_OUTWARD, REACH_Z, REACH_LEAN)
    };
    loop {
        let d = Vector::new(rng.uniform(x.0, x.1), side * rng.uniform(y.0, y.1), rng.uniform(z.0, z.1));
        let p = wrist + d;
        let in_chest = p.x < CHEST.0 && p.y.abs() < CHEST.1;
        let leaned = shoulder + Vector::X * (p.x - shoulder.x).clamp(0.0, lean);
        if (p - leaned).length() <= REACH_MAX_FROM_SHOULDER && !in_chest {
            return p;
        }
    }
}

/// A pair of targets whose left one is less than this far left of the right one (m, spawn frame)
/// is drawn again: the forearms (6 cm wide) would cross or touch. Elbow against elbow ended 14 of
/// the 26 early terminations of the reaching evaluation at iterations 12,399 / 12,649 / 12,899 /
/// 13,499 (seeds 1 and 2, 100 rollouts each; 21 of the 26 were self-contacts). No task asks for
/// it: FarReach gives both hands one centre offset, BoxPush moves one hand. Without the rule, 8 %
/// of the pairs were closer and 3 % crossed.
pub const HANDS_APART: f32 = 0.10;

pub fn sample_wrists(rng: &mut Rng, a: &Anchors, r: &CommandRanges) -> Goal {
    loop {
        let left = wide_wrist_target(rng, a.wrists[0], a.shoulders[0], 1.0, r);
        let right = wide_wrist_target(rng, a.wrists[1], a.shoulders[1], -1.0, r);
        if left.y - right.y >= HANDS_APART {
            return Goal::Wrists { target: [left, right] };
        }
    }
}

/// FarReach (docs/reference.md §3.1): the reaching offsets plus a centre offset shared by both hands,
/// c = (U[0, 2], U[0, 2], min(U[0, 2], 0.5)): up to ~2.25 m forward and to the left.
pub fn sample_far_wrists(rng: &mut Rng, a: &Anchors) -> Goal {
    let c = Vector::new(rng.uniform(0.0, 2.0), rng.uniform(0.0, 2.0), rng.uniform(0.0, 2.0).min(0.5));
    Goal::Wrists { target: [a.wrists[0] + c + wrist_offset(rng, 1.0), a.wrists[1] + c + wrist_offset(rng, -1.0)] }
}

/// Pelvis height ~ N(0.89, 0.2²) clamped to [0.2, 1.1] m.
pub fn sample_height(rng: &mut Rng) -> Goal {
    Goal::Height { z: (0.89 + 0.2 * rng.normal()).clamp(0.2, 1.1) }
}

/// One foot (chosen at random) moves 0.25 m in a random direction; the other stays.
pub fn sample_feet(rng: &mut Rng, a: &Anchors) -> Goal {
    let mut target = a.feet;
    let moving = (rng.unit() < 0.5) as usize;
    let angle = rng.uniform(0.0, std::f32::consts::TAU);
    target[moving][0] += 0.25 * angle.cos();
    target[moving][1] += 0.25 * angle.sin();
    Goal::Feet { target }
}

/// How a goal is written into the goal block of the observation, for callers that command a
/// skill without reading this code (exported as policy.json's `goal`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalEncoding {
    /// What the block holds, in words, with units and frame.
    pub meaning: &'static str,
    /// Block = scale ⊙ (the quantity `meaning` names), per component.
    pub scale: &'static [f32],
}

/// Walking's goal block is (2·vx, 2·vy, ωz): the official `obs_scales.lin_vel` = 2 on the command.
pub const VELOCITY_GOAL_SCALE: [f32; 3] = [2.0, 2.0, 1.0];

impl Goal {
    pub fn encoding(&self) -> GoalEncoding {
        let (meaning, scale): (&'static str, &'static [f32]) = match self {
            Goal::Velocity { .. } => (
                "velocity command (vx, vy in m/s, wz in rad/s), body frame; goal() holds the command, the block goal_scale * command",
                &VELOCITY_GOAL_SCALE,
            ),
            Goal::Wrists { .. } => (
                "wrist - target for the left then the right wrist (m), in the heading frame (the world frame turned by the base yaw); goal() holds both targets in the world frame",
                &[1.0; 6],
            ),
            Goal::Height { .. } => ("pelvis height - target (m); goal() holds the target height", &[1.0]),
            Goal::Feet { .. } => (
                "foot - target (x, y) for the left then the right foot (m), world frame; goal() holds both foot targets",
                &[1.0; 4],
            ),
            Goal::Box { .. } => ("[box - goal | left wrist - box | right wrist - box] (m), world frame", &[1.0; 9]),
            Goal::Wrist { .. } => ("wrist - target (m) of the task's hand, world frame; goal() holds the target", &[1.0; 3]),
        };
        GoalEncoding { meaning, scale }
    }

    /// The goal of a robot spawned at heading `yaw` at the env origin, from the one sampled at
    /// heading 0 (velocity commands are body-frame and stay as they are; scene goals stay put).
    pub fn rotated_z(self, yaw: f32) -> Goal {
        if yaw == 0.0 {
            return self;
        }
        let r = Rotation::from_rotation_z(yaw);
        match self {
            Goal::Wrists { target } => Goal::Wrists { target: target.map(|p| r * p) },
            Goal::Feet { target } => Goal::Feet {
                target: target.map(|[x, y]| {
                    let p = r * Vector::new(x, y, 0.0);
                    [p.x, p.y]
                }),
            },
            // Scene goals (the table, the wall) do not turn with the robot.
            g @ (Goal::Velocity { .. } | Goal::Height { .. } | Goal::Box { .. } | Goal::Wrist { .. }) => g,
        }
    }

    /// Width of the goal block at the front of the actor observation.
    pub fn obs_dim(&self) -> usize {
        match self {
            Goal::Velocity { .. } => 3,
            Goal::Wrists { .. } => 6,
            Goal::Height { .. } => 1,
            Goal::Feet { .. } => 4,
            Goal::Box { .. } => 9,
            Goal::Wrist { .. } => 3,
        }
    }

    /// Where the scene's goal markers go, in the scene's marker order (viewers only).
    pub fn marker_points(&self) -> &[Vector] {
        match self {
            Goal::Wrists { target } => target,
            Goal::Box { target, .. } | Goal::Wrist { target, .. } => std::slice::from_ref(target),
            Goal::Velocity { .. } | Goal::Height { .. } | Goal::Feet { .. } => &[],
        }
    }

    /// The goal as the policy sees it: a command, or "current − target" differences.
    pub fn write_obs(&self, v: &GoalView, out: &mut [f32]) {
        let (wrists, feet) = (&v.wrists, &v.feet);
        match self {
            Goal::Velocity { cmd, .. } => {
                for a in 0..3 {
                    out[a] = VELOCITY_GOAL_SCALE[a] * cmd[a];
                }
            }
            // **Deviation:** in the heading frame (the world frame turned by the base yaw), so a
            // reaching policy works at any heading; identical to the official world-frame
            // difference at yaw 0.
            Goal::Wrists { target } => {
                let to_heading = Rotation::from_rotation_z(-v.yaw);
                for h in 0..2 {
                    out[3 * h..3 * h + 3].copy_from_slice(&(to_heading * (wrists[h] - target[h])).to_array());
                }
            }
            Goal::Height { z } => out[0] = v.base_z - z,
            Goal::Feet { target } => {
                for f in 0..2 {
                    for a in 0..2 {
                        out[2 * f + a] = feet[f][a] - target[f][a];
                    }
                }
            }
            // [box − goal | left wrist − box | right wrist − box], world-frame differences.
            Goal::Box { target, .. } => {
                let b = v.object[0];
                out[..3].copy_from_slice(&(b - *target).to_array());
                out[3..6].copy_from_slice(&(wrists[0] - b).to_array());
                out[6..].copy_from_slice(&(wrists[1] - b).to_array());
            }
            Goal::Wrist { hand, target } => out.copy_from_slice(&(wrists[*hand] - *target).to_array()),
        }
    }

    /// The goal itself (targets, not differences), for the critic; BoxPush adds the cube's
    /// position and velocity.
    pub fn write_raw(&self, v: &GoalView, out: &mut [f32]) {
        match self {
            Goal::Velocity { cmd, .. } => out.copy_from_slice(cmd),
            Goal::Wrists { target } => {
                out[..3].copy_from_slice(&target[0].to_array());
                out[3..].copy_from_slice(&target[1].to_array());
            }
            Goal::Height { z } => out[0] = *z,
            Goal::Feet { target } => out.copy_from_slice(&[target[0][0], target[0][1], target[1][0], target[1][1]]),
            Goal::Box { target, .. } => {
                out[..3].copy_from_slice(&target.to_array());
                out[3..6].copy_from_slice(&v.object[0].to_array());
                out[6..].copy_from_slice(&v.object[1].to_array());
            }
            Goal::Wrist { target, .. } => out.copy_from_slice(&target.to_array()),
        }
    }
}
