//! Scripted blenders: a hand-written, deterministic controller per task that computes the
//! subgoals and per-joint weights a learned blender would output, from the task observation
//! alone, over today's frozen skills. It is the ceiling check of the skills: if a script cannot
//! solve a task, no blender trained over the same skills will either (issue 10).
//!
//! The scripts drive walking and reaching through the same composition as a learned blender
//! ([`Blender::compose`]); they only replace its network. BoxPush's also runs pushes to the left
//! in the mirror (`PUSH_MIRROR_LEFT`, [`crate::mirror`]). FarReach's and ButtonPress's walk then
//! reach (here); BoxPush's side-steps and pushes (`box_push.rs`, with its tuning constants).

mod box_push;

pub use box_push::PushMode;
use box_push::{box_push, box_push_aim, PushAim, PushPhase, PUSH_MIRROR_LEFT};

use std::path::Path;

use sb_sim::envs::{obs_layout, EnvKind, Skill, Task};
use sb_sim::{Rotation, Vector};

use crate::blend::{BlendSkill, BlendTrace, Blender, Weighting};
use crate::mirror::{first_step, EpisodeMirror, MirrorRule};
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
/// weight rising over `RAMP_STEPS`. Why (`research/bench/reach_holds.py`, 6-s holds of FarReach-like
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

pub struct ScriptedBlender {
    pub task: Task,
    pub blender: Blender,
    pub skill_names: Vec<String>,
    /// Index of the base yaw in the task observation.
    yaw_at: usize,
    /// Index of the gait clock (sin, cos) in the task observation, if the task observes one:
    /// it reads exactly (0, 1) at the first step of an episode.
    clock_at: Option<usize>,
    obs_dim: usize,
    /// BoxPush: the episodes that run in the mirror (`PUSH_MIRROR_LEFT`).
    mirror: Option<EpisodeMirror>,
    /// Per rollout (row of the batch), where its approach to the current target stands.
    rows: std::sync::Mutex<Vec<Approach>>,
}

/// One rollout's script state. Walk-then-reach tasks (FarReach, ButtonPress): the phase of the
/// approach to the current target. BoxPush: the phase of the episode's side-step and push.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Approach {
    /// The goal block last seen (its jumps mark new targets).
    last_goal: [f32; 6],
    phase: Phase,
    push: PushPhase,
    /// BoxPush: where the push aims, fixed at the episode's first step.
    aim: PushAim,
    /// BoxPush: the push's mode at the last step ([`PushMode`]), a label for a learned
    /// blender's gate.
    mode: PushMode,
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
        Self {
            last_goal: [f32::INFINITY; 6],
            phase: Phase::Walk { near_steps: 0 },
            push: PushPhase::Push,
            aim: PushAim::default(),
            mode: PushMode::None,
        }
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
        if let Task::Declared(_) = task {
            return Err(PolicyError::NoScript(format!(
                "{} is a declared task: it has no script (train its blender: sb-train task {})",
                task.name(),
                task.name()
            )));
        }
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
        let clock_at = layout.iter().find(|(n, _)| *n == "clock").map(|(_, r)| r.start);
        let blender = Blender {
            skills,
            task_goal_dim: kind.goal_dim(),
            weighting: Weighting::PerJoint,
            num_joints: sb_sim::h1::NUM_JOINTS,
            posture: None,
        };
        Ok(Self {
            task,
            blender,
            skill_names: names.iter().map(|s| s.to_string()).collect(),
            yaw_at: euler.1.end - 1,
            clock_at,
            obs_dim: layout.last().expect("a layout").1.end,
            mirror: MirrorRule::of(task)
                .filter(|_| PUSH_MIRROR_LEFT)
                .map(|rule| EpisodeMirror::new(rule, task).expect("a mirrored task observes its gait clock")),
            rows: std::sync::Mutex::new(vec![]),
        })
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// BoxPush: each row's push mode at the last call of [`Self::act`] ([`PushMode::index`]), in
    /// the frame the script saw (a mirrored episode's hands are swapped); `PushMode::None` for
    /// the other tasks.
    pub fn push_modes(&self) -> Vec<u8> {
        let rows = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        rows.iter().map(|r| r.mode.index()).collect()
    }

    /// The first step of an episode (`mirror::first_step`); never, for a task without a clock.
    fn episode_start(&self, obs: &[f32]) -> bool {
        self.clock_at.is_some_and(|c| first_step(obs, c))
    }

    /// The blender output for one observation row, given its rollout's approach state:
    /// [walking subgoal 3 | reaching subgoal 6 | walking logits 19 | reaching logits 19].
    fn script(&self, obs: &[f32], episode_start: bool, approach: &mut Approach, out: &mut [f32]) {
        let yaw = obs[self.yaw_at];
        let (walk, reach, w_reach) = match self.task {
            Task::FarReach => far_reach(obs, yaw, approach),
            Task::BoxPush => box_push(obs, yaw, episode_start, approach),
            Task::ButtonPress => button_press(obs, yaw, approach),
            Task::Declared(_) => unreachable!("ScriptedBlender::load refuses declared tasks"),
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
    /// BoxPush runs mirrored episodes in the mirror (`PUSH_MIRROR_LEFT`): their rows are mirrored
    /// on the way in, their actions, weights and subgoals on the way out.
    pub fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        EpisodeMirror::act_in_world(self.mirror.as_ref(), actions, batch, trace, |a, t| {
            self.act_as_seen(obs, batch, a, t)
        });
    }

    /// As [`Self::act`], the actions, weights and subgoals left in the frame the script saw: a
    /// mirrored episode's stay mirrored. For a learned blender that runs in the same mirror and
    /// learns from the script: it must see what the script saw, and the script must be given the
    /// world's observation, whose gait clock tells each episode's first step (a mirrored clock
    /// reads half a cycle on there).
    pub fn act_as_seen(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        let (od, d) = (self.blender.output_dim(), self.obs_dim);
        let mut out = vec![0.0; batch * od];
        let mut seen = obs.to_vec(); // what the script and the skills see
        if let Some(mirror) = &self.mirror {
            mirror.observe(obs, batch, &mut seen);
        }
        let mut rows = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        rows.resize(batch, Approach::default());
        for (r, approach) in rows.iter_mut().enumerate() {
            let start = self.episode_start(&obs[r * d..(r + 1) * d]);
            if self.task == Task::BoxPush && start {
                approach.aim = box_push_aim(&obs[r * d..(r + 1) * d]);
            }
            self.script(&seen[r * d..(r + 1) * d], start, approach, &mut out[r * od..(r + 1) * od]);
        }
        self.blender.compose(&out, &seen, batch, actions, trace);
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
}
