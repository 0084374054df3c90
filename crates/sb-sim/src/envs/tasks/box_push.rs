//! BoxPush (docs/reference.md §3.2): push a 1 kg cube across a table to a goal.

use crate::scene::{ObjectKind, ObjectSpec, SceneSpec, Shape};
use crate::{Pose, Vector};

use super::super::goals::{Anchors, CommandRanges, Goal};
use super::super::metrics::{self, Metric};
use super::super::rewards::{self as r, RewardTerm};
use super::super::rng::Rng;
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, PracticeScene, SceneSource, TaskSpec};

// The official terms, plus the multi-scale term of the task error and 1 per second alive: the task
// reward every learned row trains on (docs/rl-blender.md).
const REWARDS: &[RewardTerm] = &[
    term("box_pos", 5.0, r::box_pos),
    term("wrist_box_distance", 5.0, r::wrist_box_distance),
    term("box_pos_multiscale", 5.0, r::box_pos_multiscale),
    term("alive", 1.0, r::alive),
];

/// The cube starts at the near edge of the table, centred ±0.3 m; its goal up to 0.1 m further
/// and ±0.5 m sideways.
fn sample_goal(rng: &mut Rng, _: &Anchors, _: &CommandRanges) -> Goal {
    let spawn = cube_spawn(rng);
    let target = spawn + Vector::new(rng.uniform(0.0, 0.1), rng.uniform(-0.5, 0.5), 0.0);
    Goal::Box { spawn, target }
}

/// Where an episode's cube starts (robot at the origin, facing +x).
pub fn cube_spawn(rng: &mut Rng) -> Vector {
    Vector::new(1.0 + rng.uniform(-0.45, -0.35), rng.uniform(-0.3, 0.3), 1.05)
}

/// The table's centre: 0.9 × 1.5 × 0.05 m, its top at z = 1.0 m, its near edge 0.55 m ahead.
pub const TABLE_CENTRE: Vector = Vector::new(1.0, 0.0, 0.975);
const TABLE_HALF: Vector = Vector::new(0.45, 0.75, 0.025);
/// The x of the table's edge nearest the robot's start (m).
pub const TABLE_NEAR_EDGE_X: f32 = TABLE_CENTRE.x - TABLE_HALF.x;
const CUBE_HALF: f32 = 0.05;
/// The scene objects' names.
pub const TABLE_NAME: &str = "table";
pub const CUBE_NAME: &str = "box";

fn table() -> ObjectSpec {
    ObjectSpec {
        name: TABLE_NAME.into(),
        shape: Shape::Cuboid { half_extents: TABLE_HALF },
        kind: ObjectKind::Static,
        pose: Pose::from_translation(TABLE_CENTRE),
        friction: 1.0,
        color: [0.55, 0.4, 0.3, 1.0],
    }
}

fn cube() -> ObjectSpec {
    ObjectSpec {
        name: CUBE_NAME.into(),
        shape: Shape::Cuboid { half_extents: Vector::splat(CUBE_HALF) },
        kind: ObjectKind::Dynamic { mass: 1.0 },
        pose: Pose::from_translation(Vector::new(0.6, 0.0, 1.05)),
        friction: 1.0,
        color: [0.9, 0.6, 0.1, 1.0],
    }
}

/// The table, a 1 kg 0.1 m cube at its near edge (the scene's movable object), and the goal
/// marker. `sample_goal` places cube and goal per episode.
fn scene() -> SceneSpec {
    let goal = ObjectSpec {
        name: "goal".into(),
        shape: Shape::Cuboid { half_extents: Vector::splat(CUBE_HALF) },
        kind: ObjectKind::Marker,
        pose: Pose::from_translation(Vector::new(0.65, 0.0, 1.05)),
        friction: 0.0,
        color: [0.1, 0.8, 0.2, 0.4],
    };
    SceneSpec { name: "box_push".into(), objects: vec![table(), cube(), goal] }
}

/// BoxPush's table and cube without a goal: the scene reaching trains in with
/// `reach_scene_prob` (the env places or parks both per episode).
fn table_scene() -> SceneSpec {
    SceneSpec { name: "box_push_table".into(), objects: vec![table(), cube()] }
}

pub const PRACTICE_SCENE: PracticeScene = PracticeScene {
    scene: table_scene,
    table: TABLE_NAME,
    object: CUBE_NAME,
    table_centre: TABLE_CENTRE,
    object_spawn: cube_spawn,
    task_terminate_on: TERMINATE_ON,
};

// Elbows may touch the table.
const TERMINATE_ON: &[&str] = &["pelvis", "torso", "shoulder"];

pub const SPEC: TaskSpec = TaskSpec {
    describe: "Push a 1 kg cube across a table to a goal.",
    env: EnvSpec {
        name: "box_push",
        rewards: REWARDS,
        terminate_on: TERMINATE_ON,
        penalize_on: &[],
        goal_dim: 9,
        // One goal per episode.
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
                error: metrics::box_error,
                describe: "mean per-axis |box − goal| at the end of the rollout (m)",
            },
        },
    },
    skills: &["h1_walking", "h1_reaching"],
    // Goal values 3..9 are wrist − cube for both wrists: reaching's subgoal to touch the cube.
    goal_passthrough: Some(("h1_reaching", 3, 9)),
    // The reaching skill pushes well with its left hand only: pushes to the left run as the mirror
    // image of pushes to the right, in the script and in the blenders (sb-blend's mirror.rs).
    mirror: Some("left_pushes"),
    // Its script reports push modes; a gated blender switches reaching's subgoal between them.
    gated_skill: Some("h1_reaching"),
};
