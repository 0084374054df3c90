//! Reward terms as named functions, legged_gym style. Each skill lists the terms it uses with their
//! scales side by side (see `skills/`). Formulas follow reference spec §2; deviations are marked.

use super::context::Ctx;
use super::goals::Goal;

pub type RewardFn = fn(&Ctx) -> f32;

/// One weighted term. Scales are per second: the env multiplies them by the policy dt.
#[derive(Clone, Copy)]
pub struct RewardTerm {
    pub name: &'static str,
    pub scale: f32,
    pub f: RewardFn,
}

fn sq_norm(v: impl Iterator<Item = f32>) -> f32 {
    v.map(|x| x * x).sum()
}

fn norm(v: impl Iterator<Item = f32>) -> f32 {
    sq_norm(v).sqrt()
}

// ------------------------------------------------------------------ velocity tracking (walking)

pub fn tracking_lin_vel(c: &Ctx) -> f32 {
    let cmd = c.command();
    let v = c.base.linvel_body;
    (-5.0 * ((cmd[0] - v.x).powi(2) + (cmd[1] - v.y).powi(2))).exp()
}

pub fn tracking_ang_vel(c: &Ctx) -> f32 {
    (-5.0 * (c.command()[2] - c.base.angvel_body.z).powi(2)).exp()
}

pub fn vel_mismatch_exp(c: &Ctx) -> f32 {
    let v = c.base.linvel_body;
    let w = c.base.angvel_body;
    0.5 * ((-10.0 * v.z * v.z).exp() + (-5.0 * (w.x * w.x + w.y * w.y).sqrt()).exp())
}

pub fn low_speed(c: &Ctx) -> f32 {
    let cmd = c.command()[0];
    let v = c.base.linvel_body.x;
    if cmd.abs() <= 0.1 {
        return 0.0;
    }
    if v.signum() != cmd.signum() {
        -2.0
    } else if v.abs() < 0.5 * cmd.abs() {
        -1.0
    } else if v.abs() > 1.2 * cmd.abs() {
        0.0
    } else {
        1.2
    }
}

pub fn track_vel_hard(c: &Ctx) -> f32 {
    let cmd = c.command();
    let v = c.base.linvel_body;
    let lin = ((cmd[0] - v.x).powi(2) + (cmd[1] - v.y).powi(2)).sqrt();
    let ang = (cmd[2] - c.base.angvel_body.z).abs();
    0.5 * ((-10.0 * lin).exp() + (-10.0 * ang).exp()) - 0.2 * (lin + ang)
}

// ------------------------------------------------------------------ gait shaping (walking)

/// Tracks the gait reference. **Deviation (quirk 3):** the reference is the default pose plus
/// physically consistent, mirrored swing offsets, not absolute zeros.
pub fn joint_pos(c: &Ctx) -> f32 {
    let e = norm((0..c.q_ref.len()).map(|k| c.joints.q[k] - c.q_ref[k]));
    (-2.0 * e).exp() - 0.2 * e.clamp(0.0, 0.5)
}

pub fn feet_clearance(c: &Ctx) -> f32 {
    (0..2)
        .filter(|&i| !c.gait.stance[i] && (c.feet_height[i] - 0.06).abs() < 0.01)
        .count() as f32
}

pub fn feet_contact_number(c: &Ctx) -> f32 {
    (0..2).map(|i| if c.feet[i].contact == c.gait.stance[i] { 1.0 } else { -0.3 }).sum::<f32>() / 2.0
}

pub fn feet_air_time(c: &Ctx) -> f32 {
    c.air_time_reward
}

/// **Deviation (quirk 4):** uses the foot's linear velocity (the official code reads its angular one).
pub fn foot_slip(c: &Ctx) -> f32 {
    c.feet
        .iter()
        .filter(|f| f.contact)
        .map(|f| (f.linvel.x * f.linvel.x + f.linvel.y * f.linvel.y).sqrt().sqrt())
        .sum()
}

fn distance_band(d: f32, min: f32, max: f32) -> f32 {
    let below = (d - min).clamp(-0.5, 0.0);
    let above = (d - max).clamp(0.0, 0.5);
    0.5 * ((-100.0 * below.abs()).exp() + (-100.0 * above.abs()).exp())
}

pub fn feet_distance(c: &Ctx) -> f32 {
    let d = (c.feet[0].position - c.feet[1].position).truncate().length();
    distance_band(d, 0.2, 0.5)
}

/// Kept as official (quirk 5): the 0.25 m upper bound is below H1's 0.41 m knee spacing.
pub fn knee_distance(c: &Ctx) -> f32 {
    let d = (c.knees[0] - c.knees[1]).truncate().length();
    distance_band(d, 0.2, 0.25)
}

pub fn feet_contact_forces(c: &Ctx) -> f32 {
    c.feet.iter().map(|f| (f.force.length() - 700.0).clamp(0.0, 400.0)).sum()
}

// ------------------------------------------------------------------ posture

pub fn default_joint_pos(c: &Ctx) -> f32 {
    let yaw_roll = norm([c.dq(0), c.dq(1)].into_iter()) + norm([c.dq(5), c.dq(6)].into_iter());
    let all = norm((0..c.default_q.len()).map(|k| c.dq(k)));
    (-100.0 * (yaw_roll - 0.1).clamp(0.0, 50.0)).exp() - 0.01 * all
}

/// Torso and both arms near their defaults.
pub fn upper_body_pos(c: &Ctx) -> f32 {
    let mean = (10..19).map(|k| c.dq(k).abs()).sum::<f32>() / 9.0;
    (-4.0 * mean).exp()
}

/// Torso only (the reaching skill's variant: its arms must move).
pub fn torso_pos(c: &Ctx) -> f32 {
    (-4.0 * c.dq(10).abs()).exp()
}

pub fn orientation(c: &Ctx) -> f32 {
    let tilt = c.base.rpy[0].abs() + c.base.rpy[1].abs();
    let g = c.base.projected_gravity;
    0.5 * ((-10.0 * tilt).exp() + (-20.0 * (g.x * g.x + g.y * g.y).sqrt()).exp())
}

pub fn base_height(c: &Ctx) -> f32 {
    let (mut sum, mut n) = (0.0, 0.0);
    for i in 0..2 {
        if c.gait.stance[i] {
            sum += c.feet[i].position.z;
            n += 1.0;
        }
    }
    let ground = if n > 0.0 { sum / n - 0.05 } else { 0.0 };
    (-100.0 * ((c.base.position.z - ground) - 0.89).abs()).exp()
}

pub fn base_acc(c: &Ctx) -> f32 {
    let dv = c.last_base_vel[0] - c.base.linvel_world;
    let dw = c.last_base_vel[1] - c.base.angvel_world;
    (-3.0 * (dv.length_squared() + dw.length_squared()).sqrt()).exp()
}

// ------------------------------------------------------------------ regularisation

pub fn action_smoothness(c: &Ctx) -> f32 {
    let n = c.actions.len();
    let first = sq_norm((0..n).map(|k| c.last_actions[k] - c.actions[k]));
    let second = sq_norm((0..n).map(|k| c.actions[k] + c.last_last_actions[k] - 2.0 * c.last_actions[k]));
    let magnitude = 0.05 * c.actions.iter().map(|a| a.abs()).sum::<f32>();
    first + second + magnitude
}

pub fn torques(c: &Ctx) -> f32 {
    sq_norm(c.joints.tau.iter().copied())
}

pub fn dof_vel(c: &Ctx) -> f32 {
    sq_norm(c.joints.qd.iter().copied())
}

pub fn dof_acc(c: &Ctx) -> f32 {
    sq_norm((0..c.joints.qd.len()).map(|k| (c.last_qd[k] - c.joints.qd[k]) / c.dt))
}

/// Count of penalised bodies (hips, knees) touching anything with more than 0.1 N.
pub fn collision(c: &Ctx) -> f32 {
    c.penalized_contacts.iter().filter(|&&f| f > 0.1).count() as f32
}

// ------------------------------------------------------------------ goal tracking

fn mean_abs(d: impl Iterator<Item = f32>) -> f32 {
    let (mut s, mut n) = (0.0, 0.0);
    for x in d {
        s += x.abs();
        n += 1.0;
    }
    s / n
}

pub fn wrist_pos(c: &Ctx) -> f32 {
    let Goal::Wrists { target } = c.goal else { return 0.0 };
    let e = mean_abs((0..2).flat_map(|h| (0..3).map(move |a| (h, a))).map(|(h, a)| c.wrists[h][a] - target[h][a]));
    (-4.0 * e).exp()
}

pub fn squatting(c: &Ctx) -> f32 {
    let Goal::Height { z } = c.goal else { return 0.0 };
    (-4.0 * (c.base.position.z - z).abs()).exp()
}

pub fn feet_pos(c: &Ctx) -> f32 {
    let Goal::Feet { target } = c.goal else { return 0.0 };
    let e = mean_abs((0..2).flat_map(|f| (0..2).map(move |a| (f, a))).map(|(f, a)| c.feet[f].position[a] - target[f][a]));
    (-4.0 * e).exp()
}
