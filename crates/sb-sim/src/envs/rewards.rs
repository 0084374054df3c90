//! Reward terms as named functions, legged_gym style. Each skill lists the terms it uses with their
//! scales side by side (see `skills/`). Formulas follow docs/reference.md §2; deviations are marked.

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

/// **Addition (not in the official set), walking only:** the planar base velocity averaged over
/// the last gait cycle against the command. The instantaneous terms barely see a steady
/// shortfall under the stride's sway (a 0.12-m/s one costs `tracking_lin_vel` 7 %); this one
/// (exp(−10·‖e‖): 70 %) does not see the sway at all (docs/deviations.md).
pub fn tracking_lin_vel_cycle(c: &Ctx) -> f32 {
    let cmd = c.command();
    let m = c.base_vel_cycle_mean;
    (-10.0 * ((cmd[0] - m[0]).powi(2) + (cmd[1] - m[1]).powi(2)).sqrt()).exp()
}

/// **Addition (not in the official set), walking only, weight 0 by default:** the sideways base
/// velocity's departure from its gait-cycle mean, the stride's sway. The mean trails the velocity
/// by half a cycle, so this also prices every change of sideways speed, the ones a new command
/// asks for included; the forward speed is left out for that reason (docs/deviations.md).
pub fn base_sway(c: &Ctx) -> f32 {
    (-10.0 * (c.base.linvel_body.y - c.base_vel_cycle_mean[1]).abs()).exp()
}

/// **Addition (not in the official set), walking only:** the instantaneous sideways velocity
/// against the command, priced sharply. The official terms are flat there (`tracking_lin_vel`
/// loses 5 % at 0.1 m/s), so the stride's ≈ 0.1-m/s sideways sway, most of the grid's remaining
/// |vy − cmd|, costs little; this loses 63 % (docs/deviations.md).
pub fn tracking_vy_sharp(c: &Ctx) -> f32 {
    (-10.0 * (c.command()[1] - c.base.linvel_body.y).abs()).exp()
}

pub fn tracking_ang_vel(c: &Ctx) -> f32 {
    (-5.0 * (c.command()[2] - c.base.angvel_body.z).powi(2)).exp()
}

pub fn vel_mismatch_exp(c: &Ctx) -> f32 {
    let v = c.base.linvel_body;
    let w = c.base.angvel_body;
    0.5 * ((-10.0 * v.z * v.z).exp() + (-5.0 * (w.x * w.x + w.y * w.y).sqrt()).exp())
}

/// torch's `sign`: 0 for 0 (Rust's `signum` gives ±1), so standing still against a forward command
/// counts as a sign mismatch, as in the official term.
fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

pub fn low_speed(c: &Ctx) -> f32 {
    let cmd = c.command()[0];
    let v = c.base.linvel_body.x;
    if cmd.abs() <= 0.1 {
        return 0.0;
    }
    if sign(v) != sign(cmd) {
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
/// physically consistent, mirrored swing offsets, and hip yaws that swing with the commanded ωz,
/// not absolute zeros (docs/deviations.md).
pub fn joint_pos(c: &Ctx) -> f32 {
    let e = norm((0..c.q_ref.len()).map(|k| c.joints.q[k] - c.q_ref[k]));
    (-2.0 * e).exp() - 0.2 * e.clamp(0.0, 0.5)
}

pub fn feet_clearance(c: &Ctx) -> f32 {
    (0..2).filter(|&i| !c.gait.stance[i] && (c.feet_height[i] - 0.06).abs() < 0.01).count() as f32
}

pub fn feet_contact_number(c: &Ctx) -> f32 {
    (0..2).map(|i| if c.feet[i].contact == c.gait.stance[i] { 1.0 } else { -0.3 }).sum::<f32>() / 2.0
}

pub fn feet_air_time(c: &Ctx) -> f32 {
    c.air_time_reward
}

/// **Deviation (quirk 4):** uses the foot's linear velocity (the official code reads its angular one).
pub fn foot_slip(c: &Ctx) -> f32 {
    c.feet.iter().filter(|f| f.contact).map(|f| (f.linvel.x * f.linvel.x + f.linvel.y * f.linvel.y).sqrt().sqrt()).sum()
}

fn distance_band(d: f32, min: f32, max: f32) -> f32 {
    let below = (d - min).clamp(-0.5, 0.0);
    let above = (d - max).clamp(0.0, 0.5);
    0.5 * ((-100.0 * below.abs()).exp() + (-100.0 * above.abs()).exp())
}

fn feet_apart(c: &Ctx) -> f32 {
    (c.feet[0].position - c.feet[1].position).truncate().length()
}

pub fn feet_distance(c: &Ctx) -> f32 {
    distance_band(feet_apart(c), 0.2, 0.5)
}

/// Walking's feet may be this far apart (m) before `feet_distance_walking` penalises them.
/// **Deviation** from the official 0.5 m: a side-step moves the pelvis by the feet's spread change
/// once per 0.64-s gait cycle, so 0.5 m/s needs them 0.32 m wider than at the narrowest (≈ 0.38 m
/// standing): the official band capped the lateral speed (walking 21,550 side-stepped at
/// 0.35 m/s for 0.5 commanded, its feet ≤ 0.5 m apart 99 % of the time; docs/deviations.md).
pub const WALKING_FEET_MAX: f32 = 0.7;

pub fn feet_distance_walking(c: &Ctx) -> f32 {
    distance_band(feet_apart(c), 0.2, WALKING_FEET_MAX)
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

/// **Deviation:** the hip yaw/roll dead band is centred on the gait reference, which carries the
/// turning hip yaw (`q_ref`, the default pose for skills without a gait), not on the default pose:
/// the official centring penalises every turn the reference asks for (docs/deviations.md).
pub fn default_joint_pos(c: &Ctx) -> f32 {
    let off_ref = |k: usize| c.joints.q[k] - c.q_ref[k];
    let yaw_roll = norm([off_ref(0), off_ref(1)].into_iter()) + norm([off_ref(5), off_ref(6)].into_iter());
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

pub(crate) fn mean_abs(d: impl Iterator<Item = f32>) -> f32 {
    let (mut s, mut n) = (0.0, 0.0);
    for x in d {
        s += x.abs();
        n += 1.0;
    }
    s / n
}

/// Mean per-axis |wrist − target| over both hands (m); `None` outside reaching.
fn wrist_error(c: &Ctx) -> Option<f32> {
    let Goal::Wrists { target } = c.goal else { return None };
    Some(mean_abs((0..2).flat_map(|h| (0..3).map(move |a| (h, a))).map(|(h, a)| c.wrists[h][a] - target[h][a])))
}

pub fn wrist_pos(c: &Ctx) -> f32 {
    wrist_error(c).map_or(0.0, |e| (-4.0 * e).exp())
}

/// **Deviation:** a sharp companion of `wrist_pos`, exp(−20·e): the official exp(−4·e) is nearly flat
/// below 5 cm (0.80 at 5.6 cm, 0.89 at 3 cm), so it barely rewards the last few centimetres.
pub fn wrist_pos_fine(c: &Ctx) -> f32 {
    wrist_error(c).map_or(0.0, |e| (-20.0 * e).exp())
}

/// **Addition (not in the official set), tasks:** 1 per second alive. Why: a task reward that is
/// small far from the target (exp(−4·1 m) ≈ 0.02) makes a fall cost almost nothing, and the
/// blender learns to lunge at the target and fall; the official blender outgrows that with
/// 3.7·10⁹ samples, ours must see the cost (docs/deviations.md).
pub fn alive(_: &Ctx) -> f32 {
    1.0
}

/// The length scales (m) of the task rewards' multi-scale terms: the approach (25 cm), the
/// reach (5 cm) and the metric's own range (1 cm).
pub const MULTISCALE_M: [f32; 3] = [0.25, 0.05, 0.01];

/// **Addition (not in the official set):** the mean of exp(−e/σ) over `MULTISCALE_M`, for an error
/// `e` in metres. Why: exp(−4·e) changes ≈ 4 % per cm, so a policy within 5 cm of a target sees
/// almost nothing of the last centimetres the metric counts; this term keeps a slope at every
/// distance from 1 m down to millimetres (docs/deviations.md).
pub fn multiscale(e: f32) -> f32 {
    MULTISCALE_M.iter().map(|s| (-e / s).exp()).sum::<f32>() / MULTISCALE_M.len() as f32
}

/// FarReach: `multiscale` of the mean per-axis error of both wrists.
pub fn wrist_pos_multiscale(c: &Ctx) -> f32 {
    wrist_error(c).map_or(0.0, multiscale)
}

// ------------------------------------------------------------------ tasks

/// The task's hand against its target (`Goal::Wrist`): mean per-axis error, m.
fn hand_error(c: &Ctx) -> Option<f32> {
    let Goal::Wrist { hand, target } = c.goal else { return None };
    Some(mean_abs((c.wrists[*hand] - *target).to_array().into_iter()))
}

/// The task's hand to its target, exp(−4·mean₃|p_wrist − p_target|) (ButtonPress's official term).
pub fn hand_pos(c: &Ctx) -> f32 {
    hand_error(c).map_or(0.0, |e| (-4.0 * e).exp())
}

/// The task's hand to its target, `multiscale` of the same error.
pub fn hand_pos_multiscale(c: &Ctx) -> f32 {
    hand_error(c).map_or(0.0, multiscale)
}

/// The arm that does not reach (`Goal::Wrist`) at its default pose, exp(−4·mean|q − q₀|) over its
/// four joints (ButtonPress's official term for the right arm).
pub fn other_arm_default(c: &Ctx) -> f32 {
    let Goal::Wrist { hand, .. } = c.goal else { return 0.0 };
    let arm = if *hand == 0 { 15..19 } else { 11..15 }; // the joint order: left arm 11..15, right 15..19
    (-4.0 * mean_abs(arm.map(|k| c.dq(k)))).exp()
}

/// The terms a declared task may name (`declared.rs`), by name: those that read only the robot,
/// the wrist goals and the scene, not a skill's command.
pub const LIBRARY: &[(&str, RewardFn)] = &[
    ("alive", alive),
    ("hand_pos", hand_pos),
    ("hand_pos_multiscale", hand_pos_multiscale),
    ("other_arm_default", other_arm_default),
    ("wrist_pos", wrist_pos),
    ("wrist_pos_fine", wrist_pos_fine),
    ("wrist_pos_multiscale", wrist_pos_multiscale),
    ("box_pos", box_pos),
    ("box_pos_multiscale", box_pos_multiscale),
    ("wrist_box_distance", wrist_box_distance),
    ("orientation", orientation),
    ("base_height", base_height),
    ("base_acc", base_acc),
    ("default_joint_pos", default_joint_pos),
    ("upper_body_pos", upper_body_pos),
    ("torso_pos", torso_pos),
    ("feet_distance", feet_distance),
    ("knee_distance", knee_distance),
    ("feet_contact_forces", feet_contact_forces),
    ("collision", collision),
    ("action_smoothness", action_smoothness),
    ("torques", torques),
    ("dof_vel", dof_vel),
    ("dof_acc", dof_acc),
];

/// A [`LIBRARY`] term by name.
pub fn library_term(name: &str) -> Option<(&'static str, RewardFn)> {
    LIBRARY.iter().find(|(n, _)| *n == name).copied()
}

/// BoxPush: the cube to its goal, exp(−4·mean₃|p_box − p_goal|).
pub fn box_pos(c: &Ctx) -> f32 {
    let Goal::Box { target, .. } = c.goal else { return 0.0 };
    (-4.0 * mean_abs((c.object - *target).to_array().into_iter())).exp()
}

/// BoxPush: `multiscale` of the cube's mean per-axis error.
pub fn box_pos_multiscale(c: &Ctx) -> f32 {
    let Goal::Box { target, .. } = c.goal else { return 0.0 };
    multiscale(mean_abs((c.object - *target).to_array().into_iter()))
}

/// BoxPush: both wrists to the cube centre, exp(−4·mean₆|p_wrist − p_box|).
pub fn wrist_box_distance(c: &Ctx) -> f32 {
    let Goal::Box { .. } = c.goal else { return 0.0 };
    let d = [c.wrists[0] - c.object, c.wrists[1] - c.object];
    (-4.0 * mean_abs(d.iter().flat_map(|v| v.to_array()))).exp()
}

pub fn squatting(c: &Ctx) -> f32 {
    let Goal::Height { z } = c.goal else { return 0.0 };
    (-4.0 * (c.base.position.z - z).abs()).exp()
}

pub fn feet_pos(c: &Ctx) -> f32 {
    let Goal::Feet { target } = c.goal else { return 0.0 };
    let e =
        mean_abs((0..2).flat_map(|f| (0..2).map(move |a| (f, a))).map(|(f, a)| c.feet[f].position[a] - target[f][a]));
    (-4.0 * e).exp()
}

#[cfg(test)]
mod tests {
    //! Each term on a constructed state: a robot standing still in the default pose, then one
    //! quantity changed at a time.
    use super::*;
    use crate::envs::context::{Ctx, FootState, Gait};
    use crate::robot::h1::{DEFAULT_Q, NUM_JOINTS};
    use crate::state::{BaseState, JointState};
    use crate::{Rotation, Vector};

    struct Fixture {
        base: BaseState,
        joints: JointState,
        last_qd: [f32; NUM_JOINTS],
        actions: [[f32; NUM_JOINTS]; 3],
        feet: [FootState; 2],
        contacts: Vec<f32>,
        goal: Goal,
        gait: Gait,
        q_ref: [f32; NUM_JOINTS],
        object: Vector,
        cycle_mean: [f32; 3],
    }

    fn fixture() -> Fixture {
        let foot = |y: f32| FootState {
            position: Vector::new(0.04, y, 0.07),
            linvel: Vector::ZERO,
            force: Vector::new(0.0, 0.0, 250.0),
            contact: true,
        };
        Fixture {
            base: BaseState {
                position: Vector::new(0.0, 0.0, 0.98),
                rotation: Rotation::IDENTITY,
                linvel_world: Vector::ZERO,
                angvel_world: Vector::ZERO,
                linvel_body: Vector::ZERO,
                angvel_body: Vector::ZERO,
                projected_gravity: Vector::new(0.0, 0.0, -1.0),
                rpy: [0.0; 3],
            },
            joints: JointState { q: DEFAULT_Q, qd: [0.0; NUM_JOINTS], tau: [0.0; NUM_JOINTS] },
            last_qd: [0.0; NUM_JOINTS],
            actions: [[0.0; NUM_JOINTS]; 3],
            feet: [foot(0.2), foot(-0.2)],
            contacts: vec![0.0; 4],
            goal: Goal::Velocity { cmd: [0.0; 3], heading: None },
            gait: Gait { sin: 0.0, cos: 1.0, stance: [true, true] },
            q_ref: DEFAULT_Q,
            object: Vector::ZERO,
            cycle_mean: [0.0; 3],
        }
    }

    fn eval(f: &Fixture, term: RewardFn) -> f32 {
        let ctx = Ctx {
            dt: 0.02,
            base: &f.base,
            last_base_vel: [Vector::ZERO; 2],
            base_vel_cycle_mean: f.cycle_mean,
            joints: &f.joints,
            default_q: &DEFAULT_Q,
            last_qd: &f.last_qd,
            actions: &f.actions[0],
            last_actions: &f.actions[1],
            last_last_actions: &f.actions[2],
            feet: &f.feet,
            knees: [Vector::new(0.0, 0.2, 0.5), Vector::new(0.0, -0.2, 0.5)],
            wrists: [Vector::new(0.3, 0.2, 1.07), Vector::new(0.3, -0.2, 1.07)],
            penalized_contacts: &f.contacts,
            gait: f.gait,
            q_ref: &f.q_ref,
            feet_height: [0.0; 2],
            air_time_reward: 0.0,
            goal: &f.goal,
            object: f.object,
        };
        term(&ctx)
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn box_push_terms() {
        let mut f = fixture();
        f.object = Vector::new(0.6, 0.0, 1.05);
        f.goal = Goal::Box { spawn: f.object, target: Vector::new(0.6, 0.3, 1.05) };
        assert!(close(eval(&f, box_pos), (-4.0f32 * 0.1).exp())); // mean of (0, 0.3, 0)
                                                                  // Wrists at (0.3, ±0.2, 1.07): mean |Δ| = (0.3 + 0.2 + 0.02) / 3.
        assert!(close(eval(&f, wrist_box_distance), (-4.0f32 * 0.52 / 3.0).exp()));
        f.goal = Goal::Height { z: 0.9 };
        assert_eq!(eval(&f, box_pos), 0.0);
    }

    #[test]
    fn velocity_tracking() {
        let mut f = fixture();
        f.goal = Goal::Velocity { cmd: [1.0, 0.0, 0.5], heading: None };
        assert!(close(eval(&f, tracking_lin_vel), (-5.0f32).exp()));
        assert!(close(eval(&f, tracking_ang_vel), (-5.0f32 * 0.25).exp()));
        assert!(close(eval(&f, low_speed), -2.0)); // standing still: sign mismatch with vx 0
        f.base.linvel_body = Vector::new(1.0, 0.0, 0.0);
        f.base.angvel_body = Vector::new(0.0, 0.0, 0.5);
        assert!(close(eval(&f, tracking_lin_vel), 1.0) && close(eval(&f, tracking_ang_vel), 1.0));
        assert!(close(eval(&f, track_vel_hard), 1.0));
        assert!(close(eval(&f, low_speed), 1.2));
        f.base.linvel_body.x = 0.3;
        assert!(close(eval(&f, low_speed), -1.0));
        f.base.linvel_body.x = 1.5;
        assert!(close(eval(&f, low_speed), 0.0));
        f.base.linvel_body.z = 0.5;
        assert!(close(eval(&f, vel_mismatch_exp), 0.5 * ((-2.5f32).exp() + 1.0)));
    }

    #[test]
    fn cycle_tracking_reads_the_cycle_mean_not_the_instantaneous_velocity() {
        let mut f = fixture();
        f.goal = Goal::Velocity { cmd: [0.5, 0.5, 0.0], heading: None };
        // Mid-sway the pelvis moves at the command; over the cycle it fell 0.1 m/s short in y.
        f.base.linvel_body = Vector::new(0.5, 0.5, 0.0);
        f.cycle_mean = [0.5, 0.4, 0.0];
        assert!(close(eval(&f, tracking_lin_vel), 1.0));
        assert!(close(eval(&f, tracking_lin_vel_cycle), (-1.0f32).exp()));
        f.cycle_mean = [0.5, 0.5, 0.3];
        assert!(close(eval(&f, tracking_lin_vel_cycle), 1.0));
    }

    #[test]
    fn sway_reads_the_departure_from_the_cycle_mean_not_the_command() {
        let mut f = fixture();
        f.goal = Goal::Velocity { cmd: [0.5, 0.0, 0.0], heading: None };
        // Steady at 0.3 m/s: far from the command, but no sway.
        f.base.linvel_body = Vector::new(0.3, 0.0, 0.0);
        f.cycle_mean = [0.3, 0.0, 0.0];
        assert!(close(eval(&f, base_sway), 1.0));
        // Mid-stride 0.1 m/s sideways of a mean that tracks the command.
        f.base.linvel_body = Vector::new(0.5, 0.1, 0.0);
        f.cycle_mean = [0.5, 0.0, 0.4];
        assert!(close(eval(&f, base_sway), (-1.0f32).exp()));
        // Speeding up forwards is not sway.
        f.base.linvel_body = Vector::new(0.8, 0.0, 0.0);
        f.cycle_mean = [0.5, 0.0, 0.0];
        assert!(close(eval(&f, base_sway), 1.0));
    }

    #[test]
    fn sharp_vy_tracking_reads_the_instantaneous_sideways_velocity_only() {
        let mut f = fixture();
        f.goal = Goal::Velocity { cmd: [0.5, 0.2, 0.3], heading: None };
        f.base.linvel_body = Vector::new(0.0, 0.2, 0.0);
        f.cycle_mean = [0.0, 0.0, 0.0];
        assert!(close(eval(&f, tracking_vy_sharp), 1.0));
        f.base.linvel_body = Vector::new(0.5, 0.3, 0.0);
        assert!(close(eval(&f, tracking_vy_sharp), (-1.0f32).exp()));
    }

    #[test]
    fn posture_terms_are_one_at_the_default_pose() {
        let f = fixture();
        for (name, t) in [
            ("default_joint_pos", default_joint_pos as RewardFn),
            ("upper_body_pos", upper_body_pos),
            ("torso_pos", torso_pos),
            ("orientation", orientation),
            ("joint_pos", joint_pos),
            ("base_acc", base_acc),
            ("vel_mismatch_exp", vel_mismatch_exp),
        ] {
            assert!(close(eval(&f, t), 1.0), "{name} = {}", eval(&f, t));
        }
    }

    #[test]
    fn posture_terms_fall_off() {
        let mut f = fixture();
        for k in 10..19 {
            f.joints.q[k] += 0.1;
        }
        assert!(close(eval(&f, upper_body_pos), (-0.4f32).exp()));
        assert!(close(eval(&f, torso_pos), (-0.4f32).exp()));
        let mut f = fixture();
        f.joints.q[0] = 0.3; // hip yaw beyond the 0.1 rad dead band
        assert!(close(eval(&f, default_joint_pos), (-20.0f32).exp() - 0.003));
        // A turning gait reference moves the dead band with it: the same hip yaw is then on the
        // reference and costs only the small whole-pose term.
        f.q_ref[0] = 0.3;
        assert!(close(eval(&f, default_joint_pos), 1.0 - 0.003));
        let mut f = fixture();
        f.base.rpy = [0.1, 0.0, 0.0];
        f.base.projected_gravity = Vector::new(0.0, 0.0998, -0.995);
        assert!(close(eval(&f, orientation), 0.5 * ((-1.0f32).exp() + (-20.0f32 * 0.0998).exp())));
        let mut f = fixture();
        f.joints.q[3] += 0.5;
        assert!(close(eval(&f, joint_pos), (-1.0f32).exp() - 0.1));
    }

    #[test]
    fn walking_lets_the_feet_side_step_wider_than_the_standing_skills() {
        let mut f = fixture();
        f.feet[1].position.y = f.feet[0].position.y - 0.6; // feet 0.6 m apart: a wide side-step
        assert!(close(eval(&f, feet_distance_walking), 1.0));
        assert!(close(eval(&f, feet_distance), 0.5 * (1.0 + (-10.0f32).exp())));
        f.feet[1].position.y = f.feet[0].position.y - 0.8;
        assert!(close(eval(&f, feet_distance_walking), 0.5 * (1.0 + (-10.0f32).exp())));
    }

    #[test]
    fn feet_and_knees() {
        let mut f = fixture();
        assert!(close(eval(&f, feet_distance), 1.0));
        // Knees 0.4 m apart sit above the 0.25 m band (kept as official): half the term.
        assert!(close(eval(&f, knee_distance), 0.5 * (1.0 + (-15.0f32).exp())));
        f.feet[1].position.y = 0.1; // feet 0.1 m apart
        assert!(close(eval(&f, feet_distance), 0.5 * ((-10.0f32).exp() + 1.0)));
        assert!(close(eval(&f, feet_distance_walking), 0.5 * ((-10.0f32).exp() + 1.0)));
        assert!(close(eval(&f, feet_contact_number), 1.0));
        f.gait.stance = [true, false];
        assert!(close(eval(&f, feet_contact_number), 0.35));
        f.feet[0].linvel = Vector::new(0.09, 0.12, 0.0); // |v_xy| = 0.15 while in contact
        assert!(close(eval(&f, foot_slip), 0.15f32.sqrt()));
        f.feet[0].force = Vector::new(0.0, 0.0, 900.0);
        assert!(close(eval(&f, feet_contact_forces), 200.0));
        f.contacts = vec![0.0, 0.5, 2.0, 0.05];
        assert!(close(eval(&f, collision), 2.0));
    }

    #[test]
    fn base_height_uses_stance_feet() {
        let mut f = fixture();
        f.base.position.z = 0.91; // 0.91 − (0.07 − 0.05) = 0.89: on target
        assert!(close(eval(&f, base_height), 1.0));
        f.base.position.z = 0.92;
        assert!(close(eval(&f, base_height), (-1.0f32).exp()));
    }

    #[test]
    fn regularisation() {
        let mut f = fixture();
        f.joints.tau[0] = 3.0;
        f.joints.tau[5] = 4.0;
        assert!(close(eval(&f, torques), 25.0));
        f.joints.qd[2] = 2.0;
        assert!(close(eval(&f, dof_vel), 4.0));
        assert!(close(eval(&f, dof_acc), (2.0f32 / 0.02).powi(2)));
        f.actions[0][0] = 1.0;
        f.actions[1][0] = 0.5;
        // (0.5 − 1)² + (1 + 0 − 1)² + 0.05·1
        assert!(close(eval(&f, action_smoothness), 0.25 + 0.0 + 0.05));
    }

    #[test]
    fn goal_terms() {
        let mut f = fixture();
        f.goal = Goal::Wrists { target: [Vector::new(0.3, 0.2, 1.07), Vector::new(0.3, -0.2, 1.37)] };
        assert!(close(eval(&f, wrist_pos), (-4.0f32 * 0.3 / 6.0).exp()));
        assert!(close(eval(&f, wrist_pos_fine), (-20.0f32 * 0.3 / 6.0).exp()));
        f.goal = Goal::Height { z: 0.78 };
        assert!(close(eval(&f, squatting), (-0.8f32).exp()));
        f.goal = Goal::Feet { target: [[0.04, 0.2], [0.04, -0.4]] };
        assert!(close(eval(&f, feet_pos), (-4.0f32 * 0.2 / 4.0).exp()));
        assert!(close(eval(&f, tracking_lin_vel), 1.0)); // no command outside walking
    }

    #[test]
    fn gait_clock() {
        let g = Gait::at(0.0);
        assert!(g.stance == [true, true]); // double support at the zero crossing
        let g = Gait::at(0.16); // quarter cycle: sin = 1, left stance
        assert!(g.stance == [true, false] && close(g.sin, 1.0));
        let g = Gait::at(0.48);
        assert!(g.stance == [false, true]);
    }
}
