//! Scripted blenders: a hand-written, deterministic controller per task that computes the
//! subgoals and per-joint weights a learned blender would output, from the task observation
//! alone, over today's frozen skills. It is the ceiling check of the skills: if a script cannot
//! solve a task, no blender trained over the same skills will either (issue 10).
//!
//! Both scripts drive walking and reaching through the same composition as a learned blender
//! ([`Blender::compose`]); they only replace its network.

use std::path::Path;

use sb_sim::envs::{obs_layout, EnvKind, Skill, Task};
use sb_sim::{Rotation, Vector};

use crate::blend::{BlendSkill, BlendTrace, Blender, Weighting};
use crate::policy::{Policy, PolicyError};

/// Weight logit that makes a skill's softmax share 0 or 1 to within e⁻³⁰.
const SATURATED: f32 = 30.0;

/// FarReach: the robot walks until the targets sit this far in front of its wrists (m), in the
/// middle of the reaching skill's forward range, then reaches.
const FAR_STAND_X: f32 = 0.15;
/// The walk ends within `FAR_STOP` m of the standing spot, or after `FAR_NEAR_STEPS` policy steps
/// within `FAR_NEAR` m of it (walking cannot always stop on a point).
const FAR_STOP: f32 = 0.15;
const FAR_NEAR: f32 = 0.35;
const FAR_NEAR_STEPS: u32 = 100;
/// Then walking stands still (zero command) for `SETTLE_STEPS` before reaching takes over, its
/// weight rising over `RAMP_STEPS`. Why (`bench/reach_holds.py`, 6-s holds of FarReach-like
/// targets, reaching 7,899): reaching started from a standing robot fell in 0 of 64 rollouts in
/// every case, from walking states in 3–13 of 64; handing over mid-stride made the scripted
/// FarReach fall in 10–15 of 20. The durations (and `WALK_GAIN`) were chosen on seed 0 over 1 s / 0.5 s, 0.5 / 0.5,
/// 0.3 / 0.3 s and others (docs/scripted-blenders.md): shorter settles leave reaching more of each
/// 5-s target.
const SETTLE_STEPS: u32 = 15;
const RAMP_STEPS: u32 = 15;
/// A goal-block change larger than this in one step (m) is a new target (or a new episode): the
/// approach starts again with a walk.
const NEW_TARGET_JUMP: f32 = 0.2;
/// Walking command: speed towards the standing spot, proportional to its distance (gain 1/s) and
/// at least the training's smallest non-zero command; limits inside the trained range (m/s, rad/s).
const WALK_GAIN: f32 = 1.0;
const WALK_MIN_SPEED: f32 = 0.3;
const WALK_VX: (f32, f32) = (-0.5, 1.0);
const WALK_VY: f32 = 0.5;
const WALK_YAW_GAIN: f32 = 1.5;

/// BoxPush: the pushing hand's centre stops this far behind the cube's centre (m): the cube's
/// half-width plus the hand's.
const PUSH_CONTACT: f32 = 0.06;
/// Approach point behind the cube, and the lift that takes a hand over it when it starts on the
/// wrong side (m).
const PUSH_APPROACH: f32 = 0.10;
const PUSH_LIFT: f32 = 0.10;
/// The hand counts as behind the cube (ready to push) within these distances (m).
const PUSH_BEHIND: f32 = 0.03;
const PUSH_ALIGNED: f32 = 0.05;
/// Largest hand displacement asked for in one step (m): about what the reaching skill was trained
/// to cover in a fraction of a second.
const PUSH_MAX_STEP: f32 = 0.25;

pub struct ScriptedBlender {
    pub task: Task,
    pub blender: Blender,
    pub skill_names: Vec<String>,
    /// Index of the base yaw in the task observation.
    yaw_at: usize,
    obs_dim: usize,
    /// Per rollout (row of the batch), where its approach to the current target stands.
    rows: std::sync::Mutex<Vec<Approach>>,
}

/// Walk-then-reach tasks (FarReach, ButtonPress): the phase of one rollout's approach to its
/// current target. BoxPush keeps none.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Approach {
    /// The goal block last seen (its jumps mark new targets).
    last_goal: [f32; 6],
    phase: Phase,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Walking towards the standing spot; steps spent within `FAR_NEAR` of it.
    Walk { near_steps: u32 },
    /// Walking stands still; steps so far.
    Settle(u32),
    /// Reaching takes over; steps so far.
    Reach(u32),
}

impl Default for Approach {
    fn default() -> Self {
        Self { last_goal: [f32::INFINITY; 6], phase: Phase::Walk { near_steps: 0 } }
    }
}

fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Softmax logits (walking, reaching) that give reaching the share `w`.
fn logits(w: f32) -> (f32, f32) {
    let w = w.clamp(0.0, 1.0);
    let l = if w <= 0.0 {
        -SATURATED
    } else if w >= 1.0 {
        SATURATED
    } else {
        (w / (1.0 - w)).ln().clamp(-SATURATED, SATURATED)
    };
    (0.0, l)
}

fn vec3(s: &[f32]) -> Vector {
    Vector::new(s[0], s[1], s[2])
}

impl ScriptedBlender {
    /// The task's script over the skill policies found in `policies_dir/<skill>` (the shipped
    /// skills by default).
    pub fn load(task: Task, policies_dir: &Path) -> Result<Self, PolicyError> {
        let kind = EnvKind::Task(task);
        let names = task.skills();
        if names != ["h1_walking", "h1_reaching"] {
            return Err(PolicyError::Sidecar {
                path: policies_dir.to_path_buf(),
                message: format!("no script for the skills {names:?} of {}", task.name()),
            });
        }
        let mut skills = vec![];
        for name in names {
            let policy = Policy::load(policies_dir.join(name))?;
            let goal_dim = Skill::from_name(name).expect("a task names known skills").goal_dim();
            if policy.meta.env != *name || policy.meta.action_dim != sb_sim::h1::NUM_JOINTS {
                return Err(PolicyError::Sidecar {
                    path: policies_dir.join(name).join("policy.json"),
                    message: format!(
                        "not an {name} skill policy (env {}, {} actions)",
                        policy.meta.env, policy.meta.action_dim
                    ),
                });
            }
            // The script limits its own subgoals; the composition adds no clamp.
            skills.push(BlendSkill { policy, goal_dim, low: f32::NEG_INFINITY, high: f32::INFINITY });
        }
        let layout = obs_layout(kind);
        let block = |name: &str| {
            layout
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, r)| r.clone())
                .expect("every env observes its proprioception")
        };
        let euler = ("base_euler", block("base_euler"));
        let blender = Blender {
            skills,
            task_goal_dim: kind.goal_dim(),
            weighting: Weighting::PerJoint,
            num_joints: sb_sim::h1::NUM_JOINTS,
        };
        Ok(Self {
            task,
            blender,
            skill_names: names.iter().map(|s| s.to_string()).collect(),
            yaw_at: euler.1.end - 1,
            obs_dim: layout.last().expect("a layout").1.end,
            rows: std::sync::Mutex::new(vec![]),
        })
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The blender output for one observation row, given its rollout's approach state:
    /// [walking subgoal 3 | reaching subgoal 6 | walking logits 19 | reaching logits 19].
    fn script(&self, obs: &[f32], approach: &mut Approach, out: &mut [f32]) {
        let yaw = obs[self.yaw_at];
        let (walk, reach, w_reach) = match self.task {
            Task::FarReach => far_reach(obs, yaw, approach),
            Task::BoxPush => box_push(obs, yaw),
            Task::ButtonPress => button_press(obs, yaw, approach),
        };
        let j = self.blender.num_joints;
        out[..3].copy_from_slice(&walk);
        out[3..9].copy_from_slice(&reach);
        let (lw, lr) = logits(w_reach);
        out[9..9 + j].fill(lw);
        out[9 + j..9 + 2 * j].fill(lr);
    }

    /// Blended actions for `batch` task observations (one row per rollout, the same rollout in
    /// the same row at every call), with weights and subgoals in `trace`.
    pub fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        let od = self.blender.output_dim();
        let mut out = vec![0.0; batch * od];
        let mut rows = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        rows.resize(batch, Approach::default());
        for (r, approach) in rows.iter_mut().enumerate() {
            self.script(&obs[r * self.obs_dim..(r + 1) * self.obs_dim], approach, &mut out[r * od..(r + 1) * od]);
        }
        self.blender.compose(&out, obs, batch, actions, trace);
    }
}

/// Walking goal block (2·vx, 2·vy, ωz) for a body-frame command.
fn walking_goal(vx: f32, vy: f32, wz: f32) -> [f32; 3] {
    [2.0 * vx, 2.0 * vy, wz]
}

/// FarReach: walk (holding the spawn heading, the frame the targets are laid out in) until the
/// targets are in front of the wrists, stand, then hand every joint over to reaching, whose
/// subgoal is the task's own wrist − target difference (both are in the heading frame).
fn far_reach(obs: &[f32], yaw: f32, approach: &mut Approach) -> ([f32; 3], [f32; 6], f32) {
    let (dl, dr) = (vec3(&obs[0..3]), vec3(&obs[3..6]));
    let mut reach = [0.0; 6];
    reach.copy_from_slice(&obs[0..6]);
    walk_then_reach(-(dl + dr) * 0.5, reach, yaw, approach)
}

/// ButtonPress: FarReach's walk-then-reach with the left hand alone (the right one holds still:
/// subgoal zero). The task observes the world-frame wrist − button; reaching takes it in the
/// heading frame.
fn button_press(obs: &[f32], yaw: f32, approach: &mut Approach) -> ([f32; 3], [f32; 6], f32) {
    let left = Rotation::from_rotation_z(-yaw) * vec3(&obs[0..3]);
    let mut reach = [0.0; 6];
    reach[..3].copy_from_slice(&left.to_array());
    walk_then_reach(-left, reach, yaw, approach)
}

/// Walks (holding heading 0) until `to_targets` (heading frame, from the wrists) lies
/// `FAR_STAND_X` ahead, stands still, then hands the joints over to reaching with subgoal `reach`.
/// `approach` carries the phase between steps; a jump of the goal block (`reach`) restarts it.
fn walk_then_reach(
    to_targets: Vector,
    reach: [f32; 6],
    yaw: f32,
    approach: &mut Approach,
) -> ([f32; 3], [f32; 6], f32) {
    let jump = reach.iter().zip(&approach.last_goal).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    approach.last_goal = reach;
    if jump > NEW_TARGET_JUMP {
        approach.phase = Phase::Walk { near_steps: 0 };
    }
    let (px, py) = (to_targets.x - FAR_STAND_X, to_targets.y);
    let dist = (px * px + py * py).sqrt();
    approach.phase = match approach.phase {
        Phase::Walk { .. } if dist < FAR_STOP => Phase::Settle(0),
        Phase::Walk { near_steps } if dist < FAR_NEAR => {
            if near_steps + 1 >= FAR_NEAR_STEPS {
                Phase::Settle(0)
            } else {
                Phase::Walk { near_steps: near_steps + 1 }
            }
        }
        Phase::Walk { .. } => Phase::Walk { near_steps: 0 },
        Phase::Settle(k) if k + 1 >= SETTLE_STEPS => Phase::Reach(0),
        Phase::Settle(k) => Phase::Settle(k + 1),
        Phase::Reach(k) => Phase::Reach(k.saturating_add(1)),
    };
    match approach.phase {
        Phase::Walk { .. } => {
            // At least WALK_MIN_SPEED: the walking skill treats slower planar commands as "stand".
            let speed = (WALK_GAIN * dist).clamp(WALK_MIN_SPEED, WALK_VX.1);
            let (ux, uy) = if dist > 1e-6 { (px / dist, py / dist) } else { (0.0, 0.0) };
            let vx = (speed * ux).clamp(WALK_VX.0, WALK_VX.1);
            let vy = (speed * uy).clamp(-WALK_VY, WALK_VY);
            let wz = (-WALK_YAW_GAIN * yaw).clamp(-1.0, 1.0);
            (walking_goal(vx, vy, wz), reach, 0.0)
        }
        Phase::Settle(_) => (walking_goal(0.0, 0.0, 0.0), reach, 0.0),
        Phase::Reach(k) => (walking_goal(0.0, 0.0, 0.0), reach, smoothstep(k as f32 / RAMP_STEPS as f32)),
    }
}

/// BoxPush: the hand on the far side of the cube from its goal goes behind the cube (over it if
/// it starts on the wrong side), then drives it to the goal; the other hand stays where it is.
/// Reaching drives every joint (the walking skill is unused within the 2.5-s episode).
fn box_push(obs: &[f32], yaw: f32) -> ([f32; 3], [f32; 6], f32) {
    let box_to_goal = -vec3(&obs[0..3]);
    let wrist_rel = [vec3(&obs[3..6]), vec3(&obs[6..9])]; // wrist − box, world frame
    let planar = Vector::new(box_to_goal.x, box_to_goal.y, 0.0);
    let mut reach = [0.0; 6];
    if planar.length() > 1e-3 {
        let u = planar.normalize();
        // Pushing left (+y) takes the right hand, pushing right the left one.
        let hand = if u.y >= 0.0 { 1 } else { 0 };
        let rel = wrist_rel[hand];
        let along = rel.x * u.x + rel.y * u.y;
        let across = (Vector::new(rel.x, rel.y, 0.0) - u * along).length();
        let behind = along < -PUSH_BEHIND && across < PUSH_ALIGNED && rel.z.abs() < PUSH_ALIGNED;
        // Target of the hand relative to the cube.
        let target = if behind {
            box_to_goal - u * PUSH_CONTACT
        } else if along > -PUSH_BEHIND && across < PUSH_APPROACH {
            // On the goal side or level with the cube: go over it.
            -u * PUSH_APPROACH + Vector::Z * PUSH_LIFT
        } else {
            -u * PUSH_APPROACH
        };
        let mut step = rel - target; // wrist − target, world frame
        if step.length() > PUSH_MAX_STEP {
            step = step.normalize() * PUSH_MAX_STEP;
        }
        let heading = Rotation::from_rotation_z(-yaw) * step;
        reach[3 * hand..3 * hand + 3].copy_from_slice(&heading.to_array());
    }
    (walking_goal(0.0, 0.0, 0.0), reach, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_reach_walks_stands_then_reaches_and_starts_again_for_a_new_target() {
        let mut obs = vec![0.0; 12];
        let mut approach = Approach::default();
        // Targets 1.5 m ahead and 1 m to the left of both wrists.
        for h in 0..2 {
            obs[3 * h..3 * h + 3].copy_from_slice(&[-1.5, -1.0, -0.5]);
        }
        let (walk, _, w) = far_reach(&obs, 0.0, &mut approach);
        assert_eq!(w, 0.0);
        // Towards the standing spot (1.35, 1.0) m away at 1 m/s, vy capped at 0.5 m/s; goal block = 2·v.
        assert!(
            (walk[0] - 2.0 * 1.35 / 1.35f32.hypot(1.0)).abs() < 1e-4 && walk[1] == 1.0 && walk[2] == 0.0,
            "{walk:?}"
        );
        // A turned robot turns back to the spawn heading while walking.
        assert!(far_reach(&obs, 0.3, &mut approach).0[2] < -0.4);
        // Arrived (the goal block moves smoothly: no new target): walking stands still for a
        // second with reaching's weight at 0, then reaching takes over within half a second.
        for h in 0..2 {
            obs[3 * h..3 * h + 3].copy_from_slice(&[-FAR_STAND_X, 0.0, -0.5]);
        }
        let mut approach = Approach { last_goal: [-FAR_STAND_X, 0.0, -0.5, -FAR_STAND_X, 0.0, -0.5], ..approach };
        for step in 0..SETTLE_STEPS {
            let (walk, _, w) = far_reach(&obs, 0.0, &mut approach);
            assert_eq!((walk, w), ([0.0; 3], 0.0), "settling, step {step}");
        }
        let weights: Vec<f32> = (0..=RAMP_STEPS + 1).map(|_| far_reach(&obs, 0.0, &mut approach).2).collect();
        assert!(weights.windows(2).all(|p| p[1] >= p[0]) && weights[RAMP_STEPS as usize + 1] == 1.0, "{weights:?}");
        let (walk, reach, _) = far_reach(&obs, 0.0, &mut approach);
        assert_eq!(walk, [0.0; 3]);
        assert_eq!(&reach[..3], &obs[..3]);
        // A new target (the goal block jumps): walking again.
        obs[0] = -1.0;
        obs[3] = -1.0;
        assert_eq!(far_reach(&obs, 0.0, &mut approach).2, 0.0);
        assert!(matches!(approach.phase, Phase::Walk { .. }));
    }

    #[test]
    fn box_push_goes_behind_the_cube_then_pushes_it_to_its_goal() {
        // Goal 0.3 m to the left (+y) of the cube: the right hand pushes.
        let mut obs = vec![0.0; 12];
        obs[0..3].copy_from_slice(&[0.0, -0.3, 0.0]);
        obs[3..6].copy_from_slice(&[-0.3, 0.22, 0.05]); // left wrist − box
        obs[6..9].copy_from_slice(&[-0.3, -0.2, 0.05]); // right wrist − box: behind-right, not aligned
        let (_, reach, w) = box_push(&obs, 0.0);
        assert_eq!(w, 1.0);
        assert_eq!(&reach[..3], &[0.0; 3]); // the left hand stays
                                            // Approach: towards (0, −0.10, 0) relative to the cube, so wrist − target = (−0.3, −0.1, 0.05).
        assert!((reach[3] + 0.25 * 0.3 / (0.3f32.powi(2) + 0.01 + 0.0025).sqrt()).abs() < 1e-4, "{reach:?}");
        // Behind and aligned: push to the goal.
        obs[6..9].copy_from_slice(&[0.0, -0.07, 0.0]);
        let (_, reach, _) = box_push(&obs, 0.0);
        // target = (0, 0.3 − 0.06, 0): wrist − target = (0, −0.31, 0), capped at 0.25.
        assert!((reach[3]).abs() < 1e-6 && (reach[4] + 0.25).abs() < 1e-5, "{reach:?}");
        // At the goal: nothing to do.
        obs[0..3].copy_from_slice(&[0.0, 0.0, 0.0]);
        assert_eq!(box_push(&obs, 0.0).1, [0.0; 6]);
    }
}
