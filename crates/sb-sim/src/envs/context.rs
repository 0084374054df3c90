//! What a reward term may look at: one snapshot of an env after a policy step.

use crate::math::wrap_angle;
use crate::robot::h1::NUM_JOINTS;
use crate::state::{BaseState, JointState};
use crate::Vector;

use super::goals::Goal;

/// Per-foot and per-knee quantities, index 0 = left, 1 = right.
#[derive(Clone, Copy, Debug, Default)]
pub struct FootState {
    /// Ankle-link origin, world (env-local) frame.
    pub position: Vector,
    pub linvel: Vector,
    /// Net normal contact force on the foot, world frame.
    pub force: Vector,
    /// Vertical contact force above 5 N.
    pub contact: bool,
}

/// Open-loop gait clock of the walking skill (0.64 s cycle); shapes rewards and the critic only.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gait {
    /// sin(2π t / cycle).
    pub sin: f32,
    pub cos: f32,
    /// Which foot should be on the ground (both near the zero crossings).
    pub stance: [bool; 2],
}

impl Gait {
    pub const CYCLE_S: f32 = 0.64;

    pub fn at(t: f32) -> Self {
        let phase = std::f32::consts::TAU * t / Self::CYCLE_S;
        let (sin, cos) = phase.sin_cos();
        let double = sin.abs() < 0.1;
        Self { sin, cos, stance: [sin >= 0.0 || double, sin < 0.0 || double] }
    }
}

pub struct Ctx<'a> {
    /// Policy step, s.
    pub dt: f32,
    pub base: &'a BaseState,
    /// World-frame base lin+ang velocity before this step (for base_acc).
    pub last_base_vel: [Vector; 2],
    pub joints: &'a JointState,
    pub default_q: &'a [f32; NUM_JOINTS],
    pub last_qd: &'a [f32; NUM_JOINTS],
    /// Actions a_t, a_{t−1}, a_{t−2} (as applied, after delay and noise).
    pub actions: &'a [f32; NUM_JOINTS],
    pub last_actions: &'a [f32; NUM_JOINTS],
    pub last_last_actions: &'a [f32; NUM_JOINTS],
    pub feet: &'a [FootState; 2],
    pub knees: [Vector; 2],
    pub wrists: [Vector; 2],
    /// Contact-force magnitude on each body named in the env's penalised list.
    pub penalized_contacts: &'a [f32],
    pub gait: Gait,
    /// Reference joint angles of the gait (walking only; default pose otherwise).
    pub q_ref: &'a [f32; NUM_JOINTS],
    /// Swing-height accumulator per foot (see `feet_clearance`).
    pub feet_height: [f32; 2],
    /// Air time reward already integrated for this step (see `feet_air_time`).
    pub air_time_reward: f32,
    pub goal: &'a Goal,
    /// The task's movable object (BoxPush cube), world frame; zero without one.
    pub object: Vector,
}

impl Ctx<'_> {
    pub fn dq(&self, k: usize) -> f32 {
        self.joints.q[k] - self.default_q[k]
    }

    /// Velocity command (vx, vy, ωz) of the walking skill; zero for other skills.
    pub fn command(&self) -> [f32; 3] {
        match self.goal {
            Goal::Velocity { cmd, .. } => *cmd,
            _ => [0.0; 3],
        }
    }

    pub fn yaw(&self) -> f32 {
        wrap_angle(self.base.rpy[2])
    }
}
