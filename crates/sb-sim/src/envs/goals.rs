//! Goals of the four skills: how they are sampled and how they enter the observation.

use crate::math::wrap_angle;
use crate::Vector;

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
}

/// What the goal observation is measured against.
#[derive(Clone, Copy, Debug, Default)]
pub struct GoalView {
    pub base_z: f32,
    pub wrists: [Vector; 2],
    pub feet: [Vector; 2],
    /// The task's movable object (BoxPush cube): position and linear velocity.
    pub object: [Vector; 2],
}

/// Sampling ranges of the walking command.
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
}

/// Where the robot's wrists and feet are when it stands in the default pose; goals are offsets.
#[derive(Clone, Copy, Debug)]
pub struct Anchors {
    pub wrists: [Vector; 2],
    pub feet: [[f32; 2]; 2],
}

pub fn sample_velocity(rng: &mut Rng, r: &CommandRanges) -> Goal {
    if r.stand_prob > 0.0 && rng.unit() < r.stand_prob {
        return Goal::Velocity { cmd: [0.0; 3], heading: None };
    }
    let mut cmd = [rng.uniform(r.vx.0, r.vx.1), rng.uniform(r.vy.0, r.vy.1), 0.0];
    // The official zeroing: small planar commands become "stand" (turning in place stays).
    if (cmd[0] * cmd[0] + cmd[1] * cmd[1]).sqrt() < 0.2 {
        cmd[0] = 0.0;
        cmd[1] = 0.0;
    }
    match r.heading {
        Some((lo, hi)) => Goal::Velocity { cmd, heading: Some(rng.uniform(lo, hi)) },
        None => {
            cmd[2] = rng.uniform(r.yaw_rate.0, r.yaw_rate.1);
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
/// (left hand: y ∈ (−0.10, 0.25); right hand mirrored), as the official `sample_wp`.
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

pub fn sample_wrists(rng: &mut Rng, a: &Anchors) -> Goal {
    Goal::Wrists { target: [a.wrists[0] + wrist_offset(rng, 1.0), a.wrists[1] + wrist_offset(rng, -1.0)] }
}

/// FarReach (spec §3.1): the reaching offsets plus a centre offset shared by both hands,
/// c = (U[0, 2], U[0, 2], min(U[0, 2], 0.5)): up to ~2.25 m forward and to the left.
pub fn sample_far_wrists(rng: &mut Rng, a: &Anchors) -> Goal {
    let c = Vector::new(rng.uniform(0.0, 2.0), rng.uniform(0.0, 2.0), rng.uniform(0.0, 2.0).min(0.5));
    Goal::Wrists {
        target: [a.wrists[0] + c + wrist_offset(rng, 1.0), a.wrists[1] + c + wrist_offset(rng, -1.0)],
    }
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

impl Goal {
    /// Width of the goal block at the front of the actor observation.
    pub fn obs_dim(&self) -> usize {
        match self {
            Goal::Velocity { .. } => 3,
            Goal::Wrists { .. } => 6,
            Goal::Height { .. } => 1,
            Goal::Feet { .. } => 4,
            Goal::Box { .. } => 9,
        }
    }

    /// The goal as the policy sees it: a command, or "current − target" differences.
    pub fn write_obs(&self, v: &GoalView, out: &mut [f32]) {
        let (wrists, feet) = (&v.wrists, &v.feet);
        match self {
            Goal::Velocity { cmd, .. } => out.copy_from_slice(&[2.0 * cmd[0], 2.0 * cmd[1], cmd[2]]),
            Goal::Wrists { target } => {
                for h in 0..2 {
                    for a in 0..3 {
                        out[3 * h + a] = wrists[h][a] - target[h][a];
                    }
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
        }
    }
}
