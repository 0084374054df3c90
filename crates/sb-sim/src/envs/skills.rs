//! The four primitive skills: goal, terminations and reward terms with their scales, side by side.
//! Scales are those of the official configs (reference spec §2); the env multiplies them by the
//! policy dt.

use super::goals::{self, Anchors, CommandRanges, Goal};
use super::rewards::{self as r, RewardTerm};
use super::rng::Rng;
use crate::Vector;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Skill {
    Walking,
    Reaching,
    Squatting,
    Stepping,
}

const fn term(name: &'static str, scale: f32, f: r::RewardFn) -> RewardTerm {
    RewardTerm { name, scale, f }
}

const REGULARISATION: [RewardTerm; 3] =
    [term("torques", -1e-5, r::torques), term("dof_vel", -5e-4, r::dof_vel), term("dof_acc", -1e-7, r::dof_acc)];

const WALKING: &[RewardTerm] = &[
    term("joint_pos", 1.6, r::joint_pos),
    term("feet_clearance", 2.0, r::feet_clearance),
    term("feet_contact_number", 2.4, r::feet_contact_number),
    term("feet_air_time", 1.0, r::feet_air_time),
    term("foot_slip", -0.05, r::foot_slip),
    term("feet_distance", 0.2, r::feet_distance),
    term("knee_distance", 0.2, r::knee_distance),
    term("feet_contact_forces", -0.01, r::feet_contact_forces),
    term("tracking_lin_vel", 2.4, r::tracking_lin_vel),
    term("tracking_ang_vel", 2.2, r::tracking_ang_vel),
    term("vel_mismatch_exp", 0.5, r::vel_mismatch_exp),
    term("low_speed", 0.2, r::low_speed),
    term("track_vel_hard", 1.0, r::track_vel_hard),
    term("default_joint_pos", 0.5, r::default_joint_pos),
    term("upper_body_pos", 0.5, r::upper_body_pos),
    term("orientation", 1.0, r::orientation),
    term("base_height", 0.2, r::base_height),
    term("base_acc", 0.2, r::base_acc),
    term("action_smoothness", -0.002, r::action_smoothness),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
    term("collision", -1.0, r::collision),
];

const REACHING: &[RewardTerm] = &[
    term("wrist_pos", 5.0, r::wrist_pos),
    term("wrist_pos_fine", 2.0, r::wrist_pos_fine),
    term("feet_distance", 0.5, r::feet_distance),
    term("default_joint_pos", 0.5, r::default_joint_pos),
    term("upper_body_pos", 0.5, r::torso_pos),
    term("orientation", 1.0, r::orientation),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
];

const SQUATTING: &[RewardTerm] = &[
    term("squatting", 5.0, r::squatting),
    term("feet_distance", 0.5, r::feet_distance),
    term("default_joint_pos", 0.5, r::default_joint_pos),
    term("upper_body_pos", 1.0, r::upper_body_pos),
    term("orientation", 1.0, r::orientation),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
];

const STEPPING: &[RewardTerm] = &[
    term("feet_pos", 5.0, r::feet_pos),
    term("upper_body_pos", 0.5, r::upper_body_pos),
    term("orientation", 1.0, r::orientation),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
];

impl Skill {
    pub const ALL: [Skill; 4] = [Skill::Walking, Skill::Reaching, Skill::Squatting, Skill::Stepping];

    pub fn name(self) -> &'static str {
        match self {
            Skill::Walking => "h1_walking",
            Skill::Reaching => "h1_reaching",
            Skill::Squatting => "h1_squatting",
            Skill::Stepping => "h1_stepping",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    pub fn rewards(self) -> &'static [RewardTerm] {
        match self {
            Skill::Walking => WALKING,
            Skill::Reaching => REACHING,
            Skill::Squatting => SQUATTING,
            Skill::Stepping => STEPPING,
        }
    }

    /// Contact above 1 N on a body whose name contains one of these ends the episode.
    pub fn terminate_on(self) -> &'static [&'static str] {
        match self {
            Skill::Walking | Skill::Reaching => &["pelvis", "torso", "shoulder", "elbow"],
            Skill::Squatting | Skill::Stepping => &["pelvis", "torso", "shoulder", "elbow", "hip", "knee"],
        }
    }

    /// Bodies counted by the `collision` term.
    pub fn penalize_on(self) -> &'static [&'static str] {
        match self {
            Skill::Walking => &["hip", "knee"],
            _ => &[],
        }
    }

    /// Each goal lasts U[lo, hi] s (a new one is also drawn at every reset). Walking:
    /// **deviation**, the official 8 s becomes 2–4 s so that starting, stopping and changing
    /// commands are trained (docs/deviations.md).
    pub fn goal_period_s(self) -> (f32, f32) {
        match self {
            Skill::Walking => (2.0, 4.0),
            _ => (1.0, 1.0),
        }
    }

    /// Range a blender's subgoal for this skill is clamped to, in the units of its goal block
    /// (official `low_high`): walking's scaled command ±2, the others ±1.
    pub fn subgoal_clamp(self) -> (f32, f32) {
        match self {
            Skill::Walking => (-2.0, 2.0),
            Skill::Reaching | Skill::Squatting | Skill::Stepping => (-1.0, 1.0),
        }
    }

    pub fn goal_dim(self) -> usize {
        match self {
            Skill::Walking => 3,
            Skill::Reaching => 6,
            Skill::Squatting => 1,
            Skill::Stepping => 4,
        }
    }

    pub fn sample_goal(self, rng: &mut Rng, anchors: &Anchors, commands: &CommandRanges) -> Goal {
        match self {
            Skill::Walking => goals::sample_velocity(rng, commands),
            Skill::Reaching => goals::sample_wrists(rng, anchors),
            Skill::Squatting => goals::sample_height(rng),
            Skill::Stepping => goals::sample_feet(rng, anchors),
        }
    }

    /// The goal from its raw form (the units of `VecEnv::goals`): walking (vx, vy, ωz), reaching
    /// both wrist targets, squatting the pelvis height, stepping both foot xy targets.
    pub fn goal_from_raw(self, g: &[f32]) -> Goal {
        let v = |i: usize| Vector::new(g[i], g[i + 1], g[i + 2]);
        match self {
            Skill::Walking => Goal::Velocity { cmd: [g[0], g[1], g[2]], heading: None },
            Skill::Reaching => Goal::Wrists { target: [v(0), v(3)] },
            Skill::Squatting => Goal::Height { z: g[0] },
            Skill::Stepping => Goal::Feet { target: [[g[0], g[1]], [g[2], g[3]]] },
        }
    }

    /// Uses the open-loop gait clock (rewards, critic, and the actor's `clock` block).
    pub fn has_gait(self) -> bool {
        self == Skill::Walking
    }

    /// Width of the actor's `clock` block (sin, cos of the gait phase), between goal and
    /// proprioception. **Deviation (quirk 2):** the official actor has no clock; with one, the
    /// phase-shaped rewards become learnable within a CPU budget (see docs/deviations.md).
    pub fn clock_dim(self) -> usize {
        if self.has_gait() {
            2
        } else {
            0
        }
    }
}
