//! One env (a skill or a task): a world, its goal, domain randomisation, observations and rewards.

use crate::robot::h1::{self, NUM_JOINTS};
use crate::robot::{Frame, RobotModel};
use crate::state::{BaseState, InitState, JointState};
use crate::world::World;
use crate::{Result, Rotation, SimError, Vector};

use super::config::EnvConfig;
use super::context::{Ctx, CycleMean, FootState, Gait};
use super::goals::{self, Anchors, Goal, GoalView};
use super::kind::EnvKind;
use super::rng::Rng;
use super::skills::Skill;
use super::spec::PracticeScene;

/// Width of the shared proprioceptive block: q − q0, 0.05·q̇, last action, base ω, base rpy.
pub const PROPRIO_DIM: usize = 3 * NUM_JOINTS + 6;
const DOF_VEL_SCALE: f32 = 0.05;
const LIN_VEL_SCALE: f32 = 2.0;

/// Named slices of the actor observation.
pub fn obs_layout(kind: EnvKind) -> Vec<(&'static str, std::ops::Range<usize>)> {
    let g = kind.goal_dim();
    let c = g + kind.clock_dim();
    let n = NUM_JOINTS;
    let mut layout = vec![("goal", 0..g)];
    if c > g {
        layout.push(("clock", g..c));
    }
    layout.extend([
        ("dof_pos", c..c + n),
        ("dof_vel", c + n..c + 2 * n),
        ("last_action", c + 2 * n..c + 3 * n),
        ("base_ang_vel", c + 3 * n..c + 3 * n + 3),
        ("base_euler", c + 3 * n + 3..c + 3 * n + 6),
    ]);
    layout
}

/// One privileged frame: raw goal, clean goal observation, proprioception, base height and
/// velocities, pushes, friction, added mass, foot contacts (+ gait clock for walking, + the time
/// left on the goal with `critic_goal_clock`).
pub fn privileged_frame_dim(kind: EnvKind, cfg: &EnvConfig) -> usize {
    let gait = if kind.has_gait() { 2 + 2 + NUM_JOINTS } else { 0 };
    2 * kind.goal_dim() + 3 * NUM_JOINTS + 1 + 9 + 5 + 2 + 2 + gait + cfg.critic_goal_clock as usize
}

/// `critic_goal_clock`'s unit: seconds / this (FarReach's 5-s targets read 1 → 0).
const GOAL_CLOCK_S: f32 = 5.0;

struct Bodies {
    feet: [Frame; 2],
    knees: [Frame; 2],
    wrists: [Frame; 2],
    terminate: Vec<usize>,
    penalize: Vec<usize>,
    /// Scene indices: the task's movable object, and the markers showing the goal.
    object: Option<usize>,
    markers: Vec<usize>,
    /// With `reach_scene_prob`: the task scene's table and object (scene indices), placed or
    /// parked per episode.
    reach_scene: Option<(usize, usize, &'static PracticeScene)>,
    /// With the table: the `terminate_on` links the scene's task lets touch its table and object.
    forearms: Vec<usize>,
}

/// Where reaching parks the table and cube in episodes without them: far from the robot, the
/// cube resting on the table (so nothing falls or collides).
const PARKED_TABLE: Vector = Vector::new(50.0, 0.0, 0.975);
/// In episodes with the table, each hand's target comes from BoxPush's cube band this often.
const SCENE_BAND_PROB: f32 = 0.5;

/// Hip-yaw amplitude of the turning gait reference, rad per rad/s of commanded ωz: the left hip
/// yaw follows −k·ωz·sin φ and the right +k·ωz·sin φ, so each foot turns towards the turn while it
/// swings and the pelvis turns over it while it stands. Measured before it was added: a walking
/// policy that never turned, with this pattern added open-loop at 0.3 rad, turned at +0.25 and
/// −0.29 rad/s for the two signs without falling (other phases turned one way only or not at all).
const TURN_HIP_YAW: f32 = 0.3;

/// Hip-roll amplitude of the side-stepping gait reference, rad per m/s of commanded vy: the left
/// hip roll follows +k·vy·cos(φ + π/4) and the right −k·vy·cos(φ + π/4) (a left-right mirror pair,
/// like the turn's). Measured before it was added (`python research/bench/walking_turn_probe.py --joint
/// hip_roll --amplitude 0.1 --robots 4 --vy V`, walking 19,050, which undershoots |vy| = 0.5 by
/// 0.11–0.16 m/s): this pattern added open-loop at 0.1 rad carried the robot sideways at
/// +0.15…+0.16 / −0.12…−0.16 m/s (the two signs) from a standing command, and at a ±0.5 command raised the
/// lateral speed from 0.41 to 0.48–0.49 and from −0.41 to −0.44…−0.49 m/s, without falls (the
/// same pattern at φ₀ and at φ₀ + π with −A, so two figures per sign).
const SIDE_HIP_ROLL: f32 = 0.2;

/// Torso and arm angles (joint index, low, high; rad) of a randomised upper-body start
/// (`init_upper_body_prob`): the postures the reaching skill takes over the tasks' working space,
/// mirrored left/right (the URDF's left roll/yaw are positive outwards, the right negative).
pub const UPPER_BODY_RANGES: &[(usize, f32, f32)] = &[
    (10, -0.4, 0.4), // torso
    (11, -1.6, 0.6), // left shoulder pitch
    (12, -0.3, 0.8), // left shoulder roll
    (13, -0.6, 0.8), // left shoulder yaw
    (14, -0.3, 1.6), // left elbow
    (15, -1.6, 0.6), // right shoulder pitch
    (16, -0.8, 0.3), // right shoulder roll
    (17, -0.8, 0.6), // right shoulder yaw
    (18, -0.3, 1.6), // right elbow
];

/// How many times a random upper-body posture in a terminating contact is drawn again.
const UPPER_BODY_DRAWS: usize = 20;
/// Contact force (N) on a `terminate_on` link that ends an episode.
const TERMINATION_FORCE: f32 = 1.0;

/// Each move of the env-driven torso and arms (`arm_motion_prob`) lasts U[lo, hi] s: about how
/// long the reaching skill takes to bring a hand to a new target.
const ARM_MOVE_S: (f32, f32) = (0.5, 1.5);

/// The env-driven torso and arms of one episode (`arm_motion_prob`): joint targets (rad, in
/// `UPPER_BODY_RANGES` order) gliding from `from` to `to` over `steps` policy steps.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ArmMotion {
    from: [f32; UPPER_BODY_RANGES.len()],
    to: [f32; UPPER_BODY_RANGES.len()],
    step: u32,
    steps: u32,
}

/// A random torso-and-arms posture (rad, in `UPPER_BODY_RANGES` order): a randomised start's and
/// each move's end of the env-driven arms.
fn random_upper_body_posture(rng: &mut Rng) -> [f32; UPPER_BODY_RANGES.len()] {
    std::array::from_fn(|i| rng.uniform(UPPER_BODY_RANGES[i].1, UPPER_BODY_RANGES[i].2))
}

impl ArmMotion {
    /// A move from `from` to a random posture.
    fn start(from: [f32; UPPER_BODY_RANGES.len()], rng: &mut Rng, dt: f32) -> Self {
        let to = random_upper_body_posture(rng);
        let steps = (rng.uniform(ARM_MOVE_S.0, ARM_MOVE_S.1) / dt).round().max(1.0) as u32;
        Self { from, to, step: 0, steps }
    }

    /// This step's targets (smoothstep between the postures, so the arms start and stop gently),
    /// then the next step; a finished move starts the next one.
    fn advance(&mut self, rng: &mut Rng, dt: f32) -> [f32; UPPER_BODY_RANGES.len()] {
        let x = (self.step as f32 / self.steps as f32).clamp(0.0, 1.0);
        let w = x * x * (3.0 - 2.0 * x);
        let q = std::array::from_fn(|i| self.from[i] + w * (self.to[i] - self.from[i]));
        self.step += 1;
        if self.step > self.steps {
            *self = Self::start(self.to, rng, dt);
        }
        q
    }
}

/// Leg angles (joint index, low, high; rad, offsets from the default pose) of a start as walking
/// hands over (`init_walking_prob`): the 5–95 % range of the walking skill's legs at a 0.3 m/s
/// command, the speed the scripted tasks hand over at (`research/bench/handover_stats.py`, walking
/// iteration 6,749). It walks with its feet turned out, hip yaws near ±0.43.
pub const HANDOVER_LEG_RANGES: &[(usize, f32, f32)] = &[
    (0, 0.0, 0.43), // left hip yaw, up to its joint limit
    (1, -0.12, 0.09),
    (2, -0.2, 0.05),
    (3, 0.0, 0.4),
    (4, -0.25, 0.08),
    (5, -0.43, 0.0), // right hip yaw
    (6, -0.12, 0.09),
    (7, -0.2, 0.05),
    (8, 0.0, 0.4),
    (9, -0.25, 0.08),
];
/// Largest planar base speed (m/s) and angular velocity per axis (rad/s) of a hand-over start:
/// the same measurement's 95th percentiles (0.38 m/s; yaw rate 0.19, roll rate 1.2, kept at 0.5).
pub const HANDOVER_BASE_SPEED: f32 = 0.4;
pub const HANDOVER_BASE_ANG_VEL: f32 = 0.5;

/// What a policy step observed of the robot.
struct Snapshot {
    base: BaseState,
    joints: JointState,
    feet: [FootState; 2],
    knees: [Vector; 2],
    wrists: [Vector; 2],
    object: [Vector; 2],
}

impl Snapshot {
    fn goal_view(&self) -> GoalView {
        GoalView {
            base_z: self.base.position.z,
            yaw: self.base.rpy[2],
            wrists: self.wrists,
            feet: self.feet.map(|f| f.position),
            object: self.object,
        }
    }
}

/// One env of any kind (skill or task).
pub struct Env {
    kind: EnvKind,
    cfg: EnvConfig,
    /// Scale of each reward term (the env's own, or a `reward_scale.<term>` override).
    scales: Vec<f32>,
    world: World,
    rng: Rng,
    bodies: Bodies,
    anchors: Anchors,
    max_steps: u32,
    /// Each goal lasts U[lo, hi] policy steps.
    goal_period: (u32, u32),
    push_period: Option<u32>,
    /// A goal given by the caller, kept instead of sampling (across resets) until released.
    held_goal: Option<Goal>,
    // Per-episode state.
    /// Base yaw at the reset: sampled goals are placed in this frame.
    spawn_yaw: f32,
    goal: Goal,
    /// Policy steps since the goal was set, and how long it lasts.
    goal_age: u32,
    goal_steps: u32,
    episode_len: u32,
    actions: [f32; NUM_JOINTS],
    last_actions: [f32; NUM_JOINTS],
    last_last_actions: [f32; NUM_JOINTS],
    last_qd: [f32; NUM_JOINTS],
    last_base_vel: [Vector; 2],
    base_vel_cycle: CycleMean,
    feet_air_time: [f32; 2],
    last_contacts: [bool; 2],
    feet_height: [f32; 2],
    last_feet_z: [f32; 2],
    push: [f32; 5],
    friction: f32,
    added_mass: f32,
    history: Vec<f32>,
    /// Why the last episode that ended early ended (kept until the next one does).
    last_termination: Option<Termination>,
    /// The episode's env-driven torso and arms (`arm_motion_prob`), if it has them.
    arm_motion: Option<ArmMotion>,
    /// Reaching with `reach_scene_prob`: whether this episode has the table in front.
    table_episode: bool,
}

/// What ended an episode early: a contact on one of the spec's `terminate_on` links, or a
/// non-finite state.
#[derive(Clone, Debug, PartialEq)]
pub struct Termination {
    /// The first `terminate_on` link over the 1-N threshold ("" for a non-finite state).
    pub link: String,
    /// What that link touched: "ground" and scene objects first, then other robot links.
    pub touching: Vec<String>,
    /// Whether it touched only robot links (self-contact), not the ground or an object.
    pub self_contact: bool,
    /// Root height above the ground at that step (m): a fallen robot is far below its standing height.
    pub base_height: f32,
}

impl Termination {
    /// `link↔partner` (the first partner), e.g. `torso_link↔left_elbow_link`, `pelvis↔ground`.
    pub fn label(&self) -> String {
        match (self.link.as_str(), self.touching.first()) {
            ("", _) => "non-finite state".into(),
            (l, Some(p)) => format!("{l}↔{p}"),
            (l, None) => l.into(),
        }
    }
}

/// Outcome of one policy step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    pub reward: f32,
    pub done: bool,
    pub time_out: bool,
}

fn body_indices(world: &World, patterns: &[&str]) -> Vec<usize> {
    let names = &world.robot().bodies;
    (0..names.len()).filter(|&i| patterns.iter().any(|p| names[i].0.contains(p))).collect()
}

impl Env {
    /// `stream` (the env index) decorrelates the random streams of envs sharing a seed.
    pub fn new(model: &RobotModel, kind: EnvKind, cfg: &EnvConfig, seed: u64, stream: u64) -> Result<Self> {
        cfg.validate()?;
        let practice = match (cfg.reach_scene_prob > 0.0, kind.practice_scene()) {
            (false, _) => None,
            (true, Some(p)) => Some(p),
            (true, None) => {
                return Err(SimError::Config(format!(
                    "reach_scene_prob applies to a skill with a practice scene (h1_reaching), not {}",
                    kind.name()
                )))
            }
        };
        if cfg.wrist_load_prob > 0.0 && kind != EnvKind::Skill(Skill::Reaching) {
            return Err(SimError::Config(format!("wrist_load_prob applies to h1_reaching only, not {}", kind.name())));
        }
        let scene = practice.map_or_else(|| kind.scene(), |p| (p.scene)());
        let mut world = World::new(model, &cfg.sim, &scene)?;
        let frame = |w: &World, n: &str| w.frame(n);
        let bodies = Bodies {
            feet: [frame(&world, h1::FEET[0])?, frame(&world, h1::FEET[1])?],
            knees: [frame(&world, h1::KNEES[0])?, frame(&world, h1::KNEES[1])?],
            wrists: [frame(&world, h1::WRISTS[0])?, frame(&world, h1::WRISTS[1])?],
            terminate: body_indices(&world, kind.terminate_on()),
            penalize: body_indices(&world, kind.penalize_on()),
            object: world.movable_object(),
            markers: world.markers().collect(),
            reach_scene: match practice {
                Some(p) => Some((world.object_index(p.table)?, world.object_index(p.object)?, p)),
                None => None,
            },
            // The skill's `terminate_on` links that the scene's task does not list (the forearms).
            forearms: match practice {
                Some(p) => {
                    let extra: Vec<&str> =
                        kind.terminate_on().iter().copied().filter(|l| !p.task_terminate_on.contains(l)).collect();
                    body_indices(&world, &extra)
                }
                None => vec![],
            },
        };
        let wrists = bodies.wrists.map(|f| world.frame_pose(f).translation);
        let shoulders = [frame(&world, h1::SHOULDERS[0])?, frame(&world, h1::SHOULDERS[1])?]
            .map(|f| world.frame_pose(f).translation);
        let feet = bodies.feet.map(|f| world.frame_pose(f).translation.truncate().to_array());
        let mut rng = Rng::new(seed, stream);
        let friction = cfg.friction_range.map_or(cfg.sim.friction, |(lo, hi)| rng.uniform(lo, hi));
        let added_mass = cfg.added_mass_range.map_or(0.0, |(lo, hi)| rng.uniform(lo, hi));
        world.set_robot_friction(friction);
        world.set_base_added_mass(added_mass);
        let policy_dt = cfg.sim.policy_dt();
        let steps_of = |s: f32| ((s / policy_dt).round() as u32).max(1);
        let frame_dim = privileged_frame_dim(kind, cfg);
        let mut scales: Vec<f32> = kind.rewards().iter().map(|t| t.scale).collect();
        for (name, v) in &cfg.reward_scales {
            let k = kind.rewards().iter().position(|t| t.name == name).ok_or_else(|| {
                let known: Vec<_> = kind.rewards().iter().map(|t| t.name).collect();
                SimError::Config(format!("{} has no reward term `{name}` (terms: {})", kind.name(), known.join(", ")))
            })?;
            scales[k] = *v;
        }
        let mut env = Self {
            kind,
            scales,
            cfg: cfg.clone(),
            world,
            rng,
            bodies,
            anchors: Anchors { wrists, shoulders, feet: [[feet[0][0], feet[0][1]], [feet[1][0], feet[1][1]]] },
            max_steps: cfg.max_episode_steps(),
            goal_period: {
                let (lo, hi) = cfg.goal_period_s.unwrap_or(kind.goal_period_s());
                (steps_of(lo), steps_of(hi))
            },
            push_period: cfg.push_interval_s.map(steps_of),
            held_goal: None,
            goal: Goal::Height { z: 0.0 },
            goal_age: 0,
            goal_steps: 1,
            episode_len: 0,
            actions: [0.0; NUM_JOINTS],
            last_actions: [0.0; NUM_JOINTS],
            last_last_actions: [0.0; NUM_JOINTS],
            last_qd: [0.0; NUM_JOINTS],
            last_base_vel: [Vector::ZERO; 2],
            base_vel_cycle: CycleMean::new(policy_dt),
            feet_air_time: [0.0; 2],
            last_contacts: [false; 2],
            feet_height: [0.0; 2],
            last_feet_z: [0.0; 2],
            push: [0.0; 5],
            spawn_yaw: 0.0,
            friction,
            added_mass,
            history: vec![0.0; cfg.critic_frames * frame_dim],
            last_termination: None,
            arm_motion: None,
            table_episode: false,
        };
        env.reset();
        let (markers, points) = (env.bodies.markers.len(), env.goal.marker_points().len());
        // A scene without markers shows no goal (the skills); one with markers shows all of it.
        if markers != 0 && markers != points {
            return Err(SimError::Config(format!(
                "{}: its scene has {markers} goal markers but its goal shows {points} points",
                kind.name()
            )));
        }
        Ok(env)
    }

    pub fn kind(&self) -> EnvKind {
        self.kind
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn goal(&self) -> &Goal {
        &self.goal
    }

    /// The raw goal as the critic sees it (targets; BoxPush adds the cube's position, velocity).
    pub fn write_raw_goal(&self, out: &mut [f32]) {
        self.goal.write_raw(&self.snapshot().goal_view(), out);
    }

    /// Replaces the goal (evaluation: fixed commands, scripted targets) until the next switch.
    pub fn set_goal(&mut self, goal: Goal) {
        self.goal = goal;
    }

    /// Holds a caller's goal instead of sampling one (a joystick, a planner, a test), across
    /// goal switches and resets, until `None` releases it; the goal changes at once.
    pub fn hold_goal(&mut self, goal: Option<Goal>) {
        self.held_goal = goal;
        if let Some(g) = goal {
            self.goal = g;
            self.move_markers();
        }
    }

    pub fn held_goal(&self) -> Option<&Goal> {
        self.held_goal.as_ref()
    }

    /// Policy steps since the current goal was set (0 right after a switch or a reset).
    pub fn goal_age(&self) -> u32 {
        self.goal_age
    }

    pub fn episode_len(&self) -> u32 {
        self.episode_len
    }

    /// Sets the episode counter (training starts at random episode lengths, spreading resets and
    /// gait phases).
    pub fn set_episode_len(&mut self, n: u32) {
        self.episode_len = n.min(self.max_steps.saturating_sub(1));
    }

    pub fn num_obs(&self) -> usize {
        self.kind.goal_dim() + self.kind.clock_dim() + PROPRIO_DIM
    }

    pub fn num_privileged_obs(&self) -> usize {
        self.history.len()
    }

    pub fn max_episode_steps(&self) -> u32 {
        self.max_steps
    }

    pub fn anchors(&self) -> &Anchors {
        &self.anchors
    }

    /// New episode: randomised joint angles, standing spot, fresh goal, zeroed buffers.
    pub fn reset(&mut self) {
        let mut init: InitState = self.world.default_init_state();
        let default_q = init.q;
        for q in init.q.iter_mut() {
            *q += self.rng.uniform(-self.cfg.init_q_noise, self.cfg.init_q_noise);
        }
        // Drawn only where asked for, so the other envs keep their random streams.
        let upper_body_drawn = self.cfg.init_upper_body_prob > 0.0 && self.rng.unit() < self.cfg.init_upper_body_prob;
        if upper_body_drawn {
            self.draw_upper_body_posture(&mut init);
        }
        init.base_position.z += self.cfg.spawn_drop;
        // Drawn only where asked for, so the other envs keep their random streams.
        let yaw = if self.cfg.init_yaw_max > 0.0 {
            self.rng.uniform(-self.cfg.init_yaw_max, self.cfg.init_yaw_max)
        } else {
            0.0
        };
        init.base_rotation = Rotation::from_rotation_z(yaw);
        if self.cfg.init_walking_prob > 0.0 && self.rng.unit() < self.cfg.init_walking_prob {
            for &(k, lo, hi) in HANDOVER_LEG_RANGES {
                init.q[k] = default_q[k] + self.rng.uniform(lo, hi);
            }
            let (speed, dir) = (
                self.rng.uniform(0.0, HANDOVER_BASE_SPEED),
                self.rng.uniform(-std::f32::consts::PI, std::f32::consts::PI),
            );
            init.base_linvel = Vector::new(speed * dir.cos(), speed * dir.sin(), 0.0);
            let w = HANDOVER_BASE_ANG_VEL;
            init.base_angvel = Vector::new(self.rng.uniform(-w, w), self.rng.uniform(-w, w), self.rng.uniform(-w, w));
        }
        if upper_body_drawn {
            self.keep_upper_body_out_of_contact(&mut init, &default_q);
        }
        // Drawn only where asked for, so the other envs keep their random streams.
        self.arm_motion = (self.cfg.arm_motion_prob > 0.0 && self.rng.unit() < self.cfg.arm_motion_prob).then(|| {
            let from = std::array::from_fn(|i| init.q[UPPER_BODY_RANGES[i].0]);
            ArmMotion::start(from, &mut self.rng, self.cfg.sim.policy_dt())
        });
        self.spawn_yaw = yaw;
        self.world.reset(&init);
        self.episode_len = 0;
        self.actions = [0.0; NUM_JOINTS];
        self.last_actions = [0.0; NUM_JOINTS];
        self.last_last_actions = [0.0; NUM_JOINTS];
        self.last_qd = [0.0; NUM_JOINTS];
        self.last_base_vel = [Vector::ZERO; 2];
        self.base_vel_cycle.clear();
        self.feet_air_time = [0.0; 2];
        self.last_contacts = [false; 2];
        self.feet_height = [0.0; 2];
        self.last_feet_z = self.bodies.feet.map(|f| self.world.frame_pose(f).translation.z - 0.05);
        self.push = [0.0; 5];
        self.history.fill(0.0);
        if let Some((table, cube, p)) = self.bodies.reach_scene {
            // In front of the robot as the task has them (turned with the spawn heading), or parked.
            self.table_episode = self.rng.unit() < self.cfg.reach_scene_prob;
            let turn = Rotation::from_rotation_z(yaw);
            let (table_at, cube_at) = match self.table_episode {
                true => (turn * p.table_centre, turn * (p.object_spawn)(&mut self.rng)),
                false => (PARKED_TABLE, PARKED_TABLE + Vector::new(0.0, 0.0, 0.075)),
            };
            self.world.set_object_pose(table, crate::Pose::from_parts(table_at, turn));
            self.world.set_object_pose(cube, crate::Pose::from_parts(cube_at, turn));
        }
        self.new_goal();
        if let (Goal::Box { spawn, .. }, Some(i)) = (self.goal, self.bodies.object) {
            // Deviation: the official reset rewrites only the cube's position; we reset its
            // orientation and velocity too, so episodes are independent.
            self.world.set_object_pose(i, crate::Pose::from_translation(spawn));
        }
    }

    fn draw_upper_body_posture(&mut self, init: &mut InitState) {
        let posture = random_upper_body_posture(&mut self.rng);
        for (&(k, _, _), q) in UPPER_BODY_RANGES.iter().zip(posture) {
            init.q[k] = q;
        }
    }

    /// A random upper-body posture can put an arm into the torso or a hip, or swing it through
    /// them on its way back to the default posture (where zero actions take it): a `terminate_on`
    /// contact before the policy has done anything, an episode that ends at its first step. Such
    /// a posture is drawn again (the stream of this env only), up to `UPPER_BODY_DRAWS` times,
    /// and then the default upper body is taken. The test is one control step of zero actions,
    /// simulated and undone: resets are rare enough (one in hundreds of steps) for it to cost
    /// nothing measurable.
    fn keep_upper_body_out_of_contact(&mut self, init: &mut InitState, default_q: &[f32; NUM_JOINTS]) {
        for _ in 0..UPPER_BODY_DRAWS {
            if !self.first_step_ends(init) {
                return;
            }
            self.draw_upper_body_posture(init);
        }
        for &(k, _, _) in UPPER_BODY_RANGES {
            init.q[k] = default_q[k];
        }
    }

    /// Whether one control step of zero actions from `init` puts a `terminate_on` link over the
    /// termination threshold (the world is left in that step's state: the caller resets it).
    fn first_step_ends(&mut self, init: &InitState) -> bool {
        self.world.reset(init);
        self.world.set_action(&[0.0; NUM_JOINTS]).expect("zero actions are finite");
        self.world.step_control();
        let contacts = self.world.robot_contacts();
        self.bodies.terminate.iter().any(|&b| contacts[b].magnitude() > TERMINATION_FORCE)
    }

    /// Samples a goal (or keeps the held one), draws how long it lasts and moves the goal
    /// markers (viewers only; markers touch nothing).
    fn new_goal(&mut self) {
        self.goal = match self.held_goal {
            Some(g) => g,
            None => {
                let mut ranges = self.cfg.commands;
                if self.table_episode {
                    ranges.reach_table_prob = ranges.reach_table_prob.max(SCENE_BAND_PROB);
                }
                self.kind.sample_goal(&mut self.rng, &self.anchors, &ranges).rotated_z(self.spawn_yaw)
            }
        };
        let (lo, hi) = self.goal_period;
        // A fixed period draws nothing, so those envs keep their random streams.
        self.goal_steps = if hi > lo { lo + (self.rng.unit() * (hi - lo + 1) as f32) as u32 } else { lo }.clamp(lo, hi);
        self.goal_age = 0;
        self.move_markers();
        self.draw_wrist_loads();
    }

    /// `wrist_load_prob`: a load per hand for the new wrist targets (drawn only where asked for,
    /// so the other envs keep their random streams).
    fn draw_wrist_loads(&mut self) {
        let Goal::Wrists { target } = self.goal else { return };
        if self.cfg.wrist_load_prob <= 0.0 {
            return;
        }
        for (&frame, target) in self.bodies.wrists.iter().zip(target) {
            let load = if self.rng.unit() < self.cfg.wrist_load_prob {
                let wrist = self.world.frame_pose(frame).translation;
                (wrist - target).normalize_or_zero() * self.rng.uniform(0.0, self.cfg.wrist_load_n)
            } else {
                Vector::ZERO
            };
            self.world.set_link_force(frame, load);
        }
    }

    fn move_markers(&mut self) {
        // Scene markers and goal points pair up in order (`Env::new` checks the counts agree).
        for (&m, &p) in self.bodies.markers.iter().zip(self.goal.marker_points()) {
            self.world.set_object_pose(m, crate::Pose::from_translation(p));
        }
    }

    fn snapshot(&self) -> Snapshot {
        let w = &self.world;
        let foot = |f: Frame| {
            let force = w.link_contact(f).force;
            FootState {
                position: w.frame_pose(f).translation,
                linvel: w.frame_linvel(f),
                force,
                contact: force.z > 5.0,
            }
        };
        Snapshot {
            base: w.base(),
            joints: w.joints(),
            feet: self.bodies.feet.map(foot),
            knees: self.bodies.knees.map(|f| w.frame_pose(f).translation),
            wrists: self.bodies.wrists.map(|f| w.frame_pose(f).translation),
            object: self
                .bodies
                .object
                .map_or([Vector::ZERO; 2], |i| [w.object_pose(i).translation, w.object_linvel(i)]),
        }
    }

    /// Gait reference: the default pose plus mirrored swing offsets (hip flexes, knee flexes twice
    /// as much, ankle keeps the foot parallel), zero near double support; and, for a turn, hip yaws
    /// swinging with the commanded ωz (see `TURN_HIP_YAW`).
    fn gait_reference(&self, gait: &Gait) -> [f32; NUM_JOINTS] {
        let mut q = self.cfg.sim.gains.default_q;
        if !self.kind.has_gait() {
            return q;
        }
        let (vy, wz) = match self.goal {
            Goal::Velocity { cmd, .. } => (cmd[1], cmd[2]),
            _ => (0.0, 0.0),
        };
        q[0] -= TURN_HIP_YAW * wz * gait.sin;
        q[5] += TURN_HIP_YAW * wz * gait.sin;
        let side = SIDE_HIP_ROLL * vy * (gait.cos - gait.sin) * std::f32::consts::FRAC_1_SQRT_2; // k·vy·cos(φ + π/4)
        q[1] += side;
        q[6] -= side;
        if gait.sin.abs() < 0.1 {
            return q;
        }
        let swing = [(-gait.sin).max(0.0), gait.sin.max(0.0)]; // left swings while sin < 0
        for (leg, s) in [0usize, 5].into_iter().zip(swing) {
            q[leg + 2] -= 0.17 * s;
            q[leg + 3] += 0.34 * s;
            q[leg + 4] -= 0.17 * s;
        }
        q
    }

    /// One policy step. Writes the next observation (after an automatic reset if the episode ended)
    /// and the dt-scaled value of every reward term.
    /// `final_obs` receives the actor observation of the state that ended the episode (without
    /// observation noise, so the random streams stay as they are) when the step ends one, and is
    /// left alone otherwise; `obs` then already holds the next episode's first observation.
    pub fn step(
        &mut self,
        action: &[f32],
        obs: &mut [f32],
        privileged: &mut [f32],
        terms: &mut [f32],
        final_obs: &mut [f32],
    ) -> StepResult {
        let dt = self.cfg.sim.policy_dt();
        // Action delay and noise, as in training and evaluation of the official code (§1.3).
        let u = if self.cfg.action_delay { self.rng.unit() } else { 0.0 };
        self.last_last_actions = self.last_actions;
        self.last_actions = self.actions;
        for k in 0..NUM_JOINTS {
            let mut a = (1.0 - u) * action[k] + u * self.last_actions[k];
            if self.cfg.action_noise > 0.0 {
                a += self.cfg.action_noise * self.rng.normal() * a;
            }
            self.actions[k] = a.clamp(-self.cfg.action_clip, self.cfg.action_clip);
        }
        if let Some(motion) = self.arm_motion.as_mut() {
            // The env's torso and arm targets replace the policy's, as actions: the policy then
            // observes what moved the arms, as it observes a blend's actions in a task.
            let q = motion.advance(&mut self.rng, dt);
            for (i, &(k, _, _)) in UPPER_BODY_RANGES.iter().enumerate() {
                self.actions[k] = (q[i] - self.cfg.sim.gains.default_q[k]) / self.cfg.sim.action_scale;
            }
        }
        self.world.set_action(&self.actions).expect("finite, checked by the caller");
        self.world.step_control();
        self.episode_len += 1;

        let s = self.snapshot();
        let gait = Gait::at(self.episode_len as f32 * dt);
        // Swing-height accumulator and air time (humanoid-gym's feet_clearance / feet_air_time).
        let mut air_time_reward = 0.0;
        for i in 0..2 {
            let z = s.feet[i].position.z - 0.05;
            self.feet_height[i] += z - self.last_feet_z[i];
            self.last_feet_z[i] = z;
            let filtered = s.feet[i].contact || gait.stance[i] || self.last_contacts[i];
            self.last_contacts[i] = s.feet[i].contact;
            let first_contact = self.feet_air_time[i] > 0.0 && filtered;
            self.feet_air_time[i] += dt;
            if first_contact {
                air_time_reward += self.feet_air_time[i].clamp(0.0, 0.5);
            }
            if filtered {
                self.feet_air_time[i] = 0.0;
            }
        }
        goals::steer_heading(&mut self.goal, s.base.rpy[2]);
        let (v, w) = (s.base.linvel_body, s.base.angvel_body);
        self.base_vel_cycle.push([v.x, v.y, w.z]);
        let q_ref = self.gait_reference(&gait);
        let contacts = self.world.robot_contacts();
        let mut penalized = [0.0f32; 8];
        for (p, &b) in penalized.iter_mut().zip(&self.bodies.penalize) {
            *p = contacts[b].magnitude();
        }
        let penalized = &penalized[..self.bodies.penalize.len().min(8)];
        let ctx = Ctx {
            dt,
            base: &s.base,
            last_base_vel: self.last_base_vel,
            base_vel_cycle_mean: self.base_vel_cycle.mean(),
            joints: &s.joints,
            default_q: &self.cfg.sim.gains.default_q,
            last_qd: &self.last_qd,
            actions: &self.actions,
            last_actions: &self.last_actions,
            last_last_actions: &self.last_last_actions,
            feet: &s.feet,
            knees: s.knees,
            wrists: s.wrists,
            penalized_contacts: penalized,
            gait,
            q_ref: &q_ref,
            feet_height: self.feet_height,
            air_time_reward,
            goal: &self.goal,
            object: s.object[0],
        };
        let mut reward = 0.0;
        for ((t, term), scale) in terms.iter_mut().zip(self.kind.rewards()).zip(&self.scales) {
            *t = (term.f)(&ctx) * scale * dt;
            reward += *t;
        }
        if self.cfg.only_positive_rewards {
            reward = reward.max(0.0);
        }
        for i in 0..2 {
            if s.feet[i].contact {
                self.feet_height[i] = 0.0;
            }
        }

        let over = |b: &usize| contacts[*b].magnitude() > TERMINATION_FORCE;
        let mut touched = self.bodies.terminate.iter().copied().find(over);
        if touched.is_some() && (self.arm_motion.is_some() || self.table_episode) {
            // Contacts that do not end the episode: with the env moving the arms, the robot
            // touching itself (an elbow it drives into the torso is not the policy's fall); in
            // front of a task's table (BoxPush's), a forearm touching only the table or the object, as
            // the task allows (else reaching would learn to keep off the cube it is meant to push).
            let excused = |b: usize| {
                let forearm_at_table = self.table_episode && self.bodies.forearms.contains(&b);
                if self.arm_motion.is_none() && !forearm_at_table {
                    return false; // no exemption can apply: skip listing the contacts
                }
                let t = self.termination(Some(b), &s.base);
                let scene = self.bodies.reach_scene.map(|(_, _, p)| [p.table, p.object]);
                let on_scene_only = !t.touching.is_empty()
                    && scene.is_some_and(|names| t.touching.iter().all(|n| names.contains(&n.as_str())));
                (self.arm_motion.is_some() && t.self_contact) || (forearm_at_table && on_scene_only)
            };
            touched = self.bodies.terminate.iter().copied().filter(over).find(|&b| !excused(b));
        }
        let terminated = touched.is_some() || !s.base.position.is_finite();
        if terminated {
            self.last_termination = Some(self.termination(touched, &s.base));
        }
        let time_out = self.episode_len >= self.max_steps;
        self.last_qd = s.joints.qd;
        self.last_base_vel = [s.base.linvel_world, s.base.angvel_world];

        let done = terminated || time_out;
        if done {
            self.write_actor_obs(&s, final_obs, false);
            self.reset();
            self.write_observations(obs, privileged);
        } else {
            self.goal_age += 1;
            if self.goal_age >= self.goal_steps {
                self.new_goal();
            }
            if self.push_period.is_some_and(|p| self.episode_len.is_multiple_of(p)) {
                self.push_robot(&s.base);
            }
            // Observations of the state the rewards saw (as the official code: a push shows next step).
            self.write_observations_of(&s, obs, privileged);
        }
        StepResult { reward, done, time_out: time_out && !terminated }
    }

    /// The cause of a termination at the current state (only computed when one happens).
    fn termination(&self, link: Option<usize>, base: &BaseState) -> Termination {
        let Some(b) = link else {
            return Termination {
                link: String::new(),
                touching: vec![],
                self_contact: false,
                base_height: base.position.z,
            };
        };
        let link = self.world.robot().bodies[b].0.clone();
        let touching = self
            .world
            .touching_pairs()
            .into_iter()
            .filter_map(|(a, c)| match (a == link, c == link) {
                (true, false) => Some(c),
                (false, true) => Some(a),
                _ => None,
            })
            .collect::<Vec<_>>();
        // The ground and objects first, so that the label names them when the link touched both.
        let robot = &self.world.robot().bodies;
        let is_robot = |p: &String| robot.iter().any(|(n, _)| n == p);
        let mut touching = touching;
        touching.sort_by_key(is_robot);
        let self_contact = !touching.is_empty() && touching.iter().all(is_robot);
        Termination { link, touching, self_contact, base_height: base.position.z }
    }

    /// Why the last episode that ended early ended; `None` until one has.
    pub fn last_termination(&self) -> Option<&Termination> {
        self.last_termination.as_ref()
    }

    /// Overwrites the base velocity with a random one (domain randomisation of §1.6).
    fn push_robot(&mut self, base: &BaseState) {
        let (l, a) = (self.cfg.push_lin_vel, self.cfg.push_ang_vel);
        for (i, p) in self.push.iter_mut().enumerate() {
            let r = if i < 2 { l } else { a };
            *p = self.rng.uniform(-r, r);
        }
        let lin = Vector::new(self.push[0], self.push[1], base.linvel_world.z);
        let ang = Vector::new(self.push[2], self.push[3], self.push[4]);
        self.world.set_base_velocity(lin, ang);
    }

    /// Writes the actor and critic observations of the current state.
    pub fn write_observations(&mut self, obs: &mut [f32], privileged: &mut [f32]) {
        let s = self.snapshot();
        self.write_observations_of(&s, obs, privileged);
    }

    /// The actor observation of snapshot `s` (observation noise drawn only if `noise`).
    fn write_actor_obs(&mut self, s: &Snapshot, obs: &mut [f32], noise: bool) {
        let c = self.kind.goal_dim();
        let view = s.goal_view();
        self.goal.write_obs(&view, &mut obs[..c]);
        let gait = Gait::at(self.episode_len as f32 * self.cfg.sim.policy_dt());
        if self.kind.clock_dim() > 0 {
            obs[c] = gait.sin;
            obs[c + 1] = gait.cos;
        }
        let q0 = &self.cfg.sim.gains.default_q;
        let mut at = c + self.kind.clock_dim();
        let mut put = |v: f32, sigma: f32, rng: &mut Rng, obs: &mut [f32]| {
            obs[at] = if noise && sigma > 0.0 { v + sigma * rng.normal() } else { v };
            at += 1;
        };
        for k in 0..NUM_JOINTS {
            put(s.joints.q[k] - q0[k], self.cfg.noise_q, &mut self.rng, obs);
        }
        for k in 0..NUM_JOINTS {
            put(DOF_VEL_SCALE * s.joints.qd[k], self.cfg.noise_qd, &mut self.rng, obs);
        }
        for k in 0..NUM_JOINTS {
            put(self.actions[k], 0.0, &mut self.rng, obs);
        }
        for v in s.base.angvel_body.to_array() {
            put(v, self.cfg.noise_ang_vel, &mut self.rng, obs);
        }
        for v in s.base.rpy {
            put(v, self.cfg.noise_euler, &mut self.rng, obs);
        }
        let clip = self.cfg.obs_clip;
        obs.iter_mut().for_each(|x| *x = x.clamp(-clip, clip));
    }

    fn write_observations_of(&mut self, s: &Snapshot, obs: &mut [f32], privileged: &mut [f32]) {
        self.write_actor_obs(s, obs, self.cfg.obs_noise);
        let c = self.kind.goal_dim();
        let q0 = &self.cfg.sim.gains.default_q;
        let view = s.goal_view();
        let gait = Gait::at(self.episode_len as f32 * self.cfg.sim.policy_dt());
        let clip = self.cfg.obs_clip;

        // Privileged frame (clean), appended to the history.
        let q_ref = self.gait_reference(&gait);
        let frame_dim = privileged_frame_dim(self.kind, &self.cfg);
        self.history.copy_within(frame_dim.., 0);
        let start = self.history.len() - frame_dim;
        let f = &mut self.history[start..];
        self.goal.write_raw(&view, &mut f[..c]);
        self.goal.write_obs(&view, &mut f[c..2 * c]);
        let mut i = 2 * c;
        let mut push = |v: f32| {
            f[i] = v;
            i += 1;
        };
        (0..NUM_JOINTS).for_each(|k| push(s.joints.q[k] - q0[k]));
        (0..NUM_JOINTS).for_each(|k| push(DOF_VEL_SCALE * s.joints.qd[k]));
        self.actions.iter().for_each(|&a| push(a));
        push(s.base.position.z);
        (s.base.linvel_body * LIN_VEL_SCALE).to_array().into_iter().for_each(&mut push);
        s.base.angvel_body.to_array().into_iter().for_each(&mut push);
        s.base.rpy.into_iter().for_each(&mut push);
        self.push.into_iter().for_each(&mut push);
        push(self.friction);
        push(self.added_mass / 5.0);
        s.feet.iter().for_each(|ft| push(ft.contact as u8 as f32));
        if self.kind.has_gait() {
            push(gait.sin);
            push(gait.cos);
            gait.stance.iter().for_each(|&st| push(st as u8 as f32));
            (0..NUM_JOINTS).for_each(|k| push(s.joints.q[k] - q_ref[k]));
        }
        if self.cfg.critic_goal_clock {
            let left = self.goal_steps.saturating_sub(self.goal_age) as f32 * self.cfg.sim.policy_dt();
            push(left / GOAL_CLOCK_S);
        }
        self.history.iter_mut().for_each(|x| *x = x.clamp(-clip, clip));
        privileged.copy_from_slice(&self.history);
    }
}
