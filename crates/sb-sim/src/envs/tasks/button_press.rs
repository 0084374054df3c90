//! ButtonPress (docs/reference.md §3.3): press a point on a wall with the left hand, the right arm
//! kept at its default pose. Everything the task needs is in this file: scene, goal, reward terms,
//! metric, and the spec that names them.

use crate::scene::{ObjectKind, ObjectSpec, SceneSpec, Shape};
use crate::{Pose, Result, Vector, World};

use super::super::goals::{Anchors, CommandRanges, Goal};
use super::super::metrics::{self, Metric};
use super::super::rewards::{alive, hand_pos, hand_pos_multiscale, other_arm_default, RewardTerm};
use super::super::rng::Rng;
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, SceneSource, TaskSpec};

/// The pressing hand: the left one (official).
const HAND: usize = 0;
/// The wall's centre plane, x (m): its front face is 2.5 cm nearer (official quirk: the point is
/// inside the wall, so the reward saturates at the surface).
const WALL_X: f32 = 1.5;

/// A 0.05 × 2 × 3 m wall centred 1.5 m ahead, and a marker on the button.
fn scene() -> SceneSpec {
    SceneSpec {
        name: "button_press".into(),
        objects: vec![
            ObjectSpec {
                name: "wall".into(),
                shape: Shape::Cuboid { half_extents: Vector::new(0.025, 1.0, 1.5) },
                kind: ObjectKind::Static,
                pose: Pose::from_translation(Vector::new(WALL_X, 0.0, 1.5)),
                friction: 1.0,
                color: [0.75, 0.75, 0.7, 1.0],
            },
            ObjectSpec {
                name: "button".into(),
                shape: Shape::Sphere { radius: 0.05 },
                kind: ObjectKind::Marker,
                pose: Pose::from_translation(Vector::new(WALL_X, 0.0, 1.0)),
                friction: 0.0,
                color: [0.9, 0.1, 0.1, 1.0],
            },
        ],
    }
}

/// y ∈ U[−0.5, 0.5], z ∈ 1 + U[−0.5, 0.5] on the wall's centre plane; one button per episode.
fn sample_goal(rng: &mut Rng, _: &Anchors, _: &CommandRanges) -> Goal {
    let target = Vector::new(WALL_X, rng.uniform(-0.5, 0.5), 1.0 + rng.uniform(-0.5, 0.5));
    Goal::Wrist { hand: HAND, target }
}

/// The hand against the button in the wall's plane (y, z; x is inside the wall), m.
fn button_error(w: &World, goal: &[f32]) -> Result<f64> {
    let p = w.link_pose("left_wrist_link")?.translation;
    Ok(metrics::mean_abs(&[p.y, p.z], &goal[1..3]))
}

// The official terms, plus the multi-scale term of the task error and 1 per second alive: the task
// reward every learned row trains on (docs/rl-blender.md).
const REWARDS: &[RewardTerm] = &[
    term("wrist_button_distance", 5.0, hand_pos),
    term("right_arm_default", 0.5, other_arm_default),
    term("wrist_button_multiscale", 5.0, hand_pos_multiscale),
    term("alive", 1.0, alive),
];

pub const SPEC: TaskSpec = TaskSpec {
    describe: "Press a point on a wall with the left hand.",
    env: EnvSpec {
        name: "button_press",
        rewards: REWARDS,
        terminate_on: &["pelvis", "torso", "shoulder", "hip", "knee"],
        penalize_on: &[],
        goal_dim: 3,
        // One button per episode.
        goal_period_s: (f32::INFINITY, f32::INFINITY),
        episode_s: 8.0,
        gait: false,
        clock_dim: 2,
        scene: SceneSource::Code(scene),
        sample_goal: GoalSampler::Code(sample_goal),
        eval: EvalProtocol {
            episode_s: 2.5,
            goal_period_s: None,
            metric: Metric::AtEnd {
                error: button_error,
                describe: "mean |wrist − button| over y and z at the end of the rollout (m)",
            },
        },
    },
    skills: &["h1_walking", "h1_reaching"],
    // The goal block is the left wrist − button: the first half of reaching's subgoal.
    goal_passthrough: Some(("h1_reaching", 0, 3)),
    mirror: None,
    gated_skill: None,
};
