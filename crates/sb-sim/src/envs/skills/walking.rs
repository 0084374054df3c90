//! Walking: track a body-frame velocity command (vx, vy, ωz), with a gait clock.

use crate::scene::SceneSpec;

use super::super::goals::{self, Goal};
use super::super::metrics::Metric;
use super::super::rewards::{self as r, RewardTerm};
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, SceneSource, SkillSpec, REGULARISATION};

const REWARDS: &[RewardTerm] = &[
    term("joint_pos", 1.6, r::joint_pos),
    term("feet_clearance", 2.0, r::feet_clearance),
    term("feet_contact_number", 2.4, r::feet_contact_number),
    term("feet_air_time", 1.0, r::feet_air_time),
    term("foot_slip", -0.05, r::foot_slip),
    term("feet_distance", 0.2, r::feet_distance_walking),
    term("knee_distance", 0.2, r::knee_distance),
    term("feet_contact_forces", -0.01, r::feet_contact_forces),
    term("tracking_lin_vel", 2.4, r::tracking_lin_vel),
    // **Addition** (since walking iteration 22,401): the gait-cycle mean against the command.
    term("tracking_lin_vel_cycle", 1.5, r::tracking_lin_vel_cycle),
    // **Additions** (since walking iteration 26,100): the stride's sway about that mean (off; `walk_sway4`
    // tried 4.0), and the instantaneous vy against the command, sharply.
    term("base_sway", 0.0, r::base_sway),
    term("tracking_vy_sharp", 3.0, r::tracking_vy_sharp),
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

pub const SPEC: SkillSpec = SkillSpec {
    env: EnvSpec {
        name: "h1_walking",
        rewards: REWARDS,
        terminate_on: &["pelvis", "torso", "shoulder", "elbow"],
        penalize_on: &["hip", "knee"],
        goal_dim: 3,
        // **Deviation:** the official 8 s becomes 2–4 s so that starting, stopping and changing
        // commands are trained (docs/deviations.md).
        goal_period_s: (2.0, 4.0),
        episode_s: 24.0,
        gait: true,
        // **Deviation (quirk 2):** the official actor has no clock; with one, the phase-shaped
        // rewards become learnable within a CPU budget (docs/deviations.md).
        clock_dim: 2,
        scene: SceneSource::Code(SceneSpec::empty),
        sample_goal: GoalSampler::Code(|rng, _, commands| goals::sample_velocity(rng, commands)),
        eval: EvalProtocol {
            episode_s: 24.0,
            goal_period_s: None,
            metric: Metric::ForwardSpeed { describe: "mean |vx − cmd| (m/s) after the first second" },
        },
    },
    goal_from_raw: |g| Goal::Velocity { cmd: [g[0], g[1], g[2]], heading: None },
    subgoal_clamp: (-2.0, 2.0),
    practice_scene: None,
};
