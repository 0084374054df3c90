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

/// The mean of a signal over the last gait cycle ([`Gait::CYCLE_S`] of policy steps, fewer
/// right after [`clear`](Self::clear)): the base velocity without the sway of stepping. Within a
/// step the pelvis swings sideways whatever the command; over a cycle the swings cancel.
#[derive(Clone, Debug)]
pub struct CycleMean {
    samples: std::collections::VecDeque<[f32; 3]>,
    steps: usize,
}

impl CycleMean {
    pub fn new(policy_dt: f32) -> Self {
        let steps = ((Gait::CYCLE_S / policy_dt).round() as usize).max(1);
        Self { samples: std::collections::VecDeque::with_capacity(steps), steps }
    }

    pub fn clear(&mut self) {
        self.samples.clear();
    }

    pub fn push(&mut self, sample: [f32; 3]) {
        if self.samples.len() == self.steps {
            self.samples.pop_front();
        }
        self.samples.push_back(sample);
    }

    /// Whether a whole cycle has been pushed since the last clear.
    pub fn is_full(&self) -> bool {
        self.samples.len() == self.steps
    }

    /// The mean of the samples held (zero when none are).
    pub fn mean(&self) -> [f32; 3] {
        let n = self.samples.len().max(1) as f32;
        let mut m = [0.0; 3];
        for s in &self.samples {
            for a in 0..3 {
                m[a] += s[a] / n;
            }
        }
        m
    }
}

pub struct Ctx<'a> {
    /// Policy step, s.
    pub dt: f32,
    pub base: &'a BaseState,
    /// World-frame base lin+ang velocity before this step (for base_acc).
    pub last_base_vel: [Vector; 2],
    /// Body-frame (vx, vy, ωz) of the base averaged over the last gait cycle ([`CycleMean`]).
    pub base_vel_cycle_mean: [f32; 3],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycle_mean_cancels_the_sway_of_one_cycle() {
        let dt = 0.02;
        let mut m = CycleMean::new(dt);
        let steps = (Gait::CYCLE_S / dt).round() as usize;
        // A sideways swing of ±0.2 m/s at the gait frequency around a 0.3 m/s side-step.
        let sway = |k: usize| 0.3 + 0.2 * (std::f32::consts::TAU * k as f32 / steps as f32).sin();
        for k in 0..steps - 1 {
            m.push([1.0, sway(k), 0.0]);
        }
        assert!(!m.is_full());
        for k in steps - 1..3 * steps + 7 {
            m.push([1.0, sway(k), 0.0]);
            assert!(m.is_full());
            let [vx, vy, wz] = m.mean();
            assert!((vx - 1.0).abs() < 1e-5 && (vy - 0.3).abs() < 1e-4 && wz == 0.0, "{vy}");
        }
        m.clear();
        assert_eq!(m.mean(), [0.0; 3]);
        m.push([0.0, 2.0, 0.0]);
        assert_eq!(m.mean(), [0.0, 2.0, 0.0]);
    }
}
