//! Rollouts of a frozen policy (a skill, or a task's blender over frozen skills) under the
//! evaluation protocol of docs/reference.md §5.1, and the paper's metrics (§5.2 accuracy, §5.3
//! feasibility).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use sb_sim::envs::context::CycleMean;
use sb_sim::envs::metrics::mean_abs;
use sb_sim::envs::rng::Rng;
use sb_sim::envs::{EnvConfig, EnvKind, Metric, OwnedBuffers, Skill, Termination, VecEnv};
use sb_sim::{assets_dir, h1::NUM_JOINTS, RobotModel, SimError};

use crate::blend::{BlendTrace, BlendedPolicy, Blender};
use crate::policy::Policy;
use crate::scripted::ScriptedBlender;

/// What drives the env.
pub enum Controller {
    /// A policy whose outputs are the joint actions: a skill, or a flat policy on a task.
    Skill(Policy),
    Blend(Box<BlendedPolicy>),
    /// A task's hand-written blender over the frozen skills (`--policy scripted`).
    Scripted(ScriptedBlender),
}

impl Controller {
    /// The controller of env `kind` stored in `policy` (default: the shipped one under
    /// `assets/policies/<env>`); for a task, `policy` = `scripted` picks its scripted blender
    /// over the skills in `skills_dir` (default: the shipped skills). Checks that the policy was
    /// trained on `kind`.
    pub fn load(kind: EnvKind, policy: Option<&Path>, skills_dir: Option<&Path>) -> Result<Controller, String> {
        let name = kind.name();
        let scripted = policy == Some(Path::new("scripted"));
        if skills_dir.is_some() && !scripted {
            return Err("a skills directory goes with the scripted policy".into());
        }
        let dir = policy.map_or_else(|| assets_dir().join("policies").join(name), Path::to_path_buf);
        if policy.is_none() && !dir.join("policy.json").is_file() {
            let train = match kind {
                EnvKind::Skill(_) => format!("sb-train skill {name} --out runs/{name}"),
                EnvKind::Task(_) => {
                    format!("--policy scripted for its hand-written blender, or sb-train task {name} --out runs/{name}")
                }
            };
            return Err(format!("no shipped {name} policy in {}: pass --policy DIR ({train})", dir.display()));
        }
        let controller = match kind {
            EnvKind::Skill(_) if scripted => return Err("the scripted policy applies to tasks".into()),
            EnvKind::Skill(_) => Controller::Skill(Policy::load(&dir).map_err(|e| e.to_string())?),
            EnvKind::Task(t) if scripted => {
                let skills = skills_dir.map_or_else(|| assets_dir().join("policies"), Path::to_path_buf);
                Controller::Scripted(ScriptedBlender::load(t, &skills).map_err(|e| e.to_string())?)
            }
            EnvKind::Task(_) => {
                let policy = Policy::load(&dir).map_err(|e| e.to_string())?;
                match policy.meta.blend {
                    Some(_) => Controller::Blend(Box::new(BlendedPolicy::load(&dir).map_err(|e| e.to_string())?)),
                    // A flat policy on a task (the Tables' PPO row): joint actions from the task observation.
                    None if policy.meta.action_dim == NUM_JOINTS => Controller::Skill(policy),
                    None => {
                        return Err(format!(
                            "{}: a task policy gives 19 joint actions or has a `blend` section",
                            dir.display()
                        ))
                    }
                }
            }
        };
        if controller.env_name() != name {
            return Err(format!("policy {} was trained on {}, not {name}", dir.display(), controller.env_name()));
        }
        Ok(controller)
    }

    pub fn env_name(&self) -> &str {
        match self {
            Controller::Skill(p) => &p.meta.env,
            Controller::Blend(b) => &b.net.meta.env,
            Controller::Scripted(s) => s.task.name(),
        }
    }

    fn obs_dim(&self) -> usize {
        match self {
            Controller::Skill(p) => p.meta.obs_dim,
            Controller::Blend(b) => b.obs_dim(),
            Controller::Scripted(s) => s.obs_dim(),
        }
    }

    fn action_dim(&self) -> usize {
        match self {
            Controller::Skill(p) => p.meta.action_dim,
            Controller::Blend(b) => b.blender.num_joints,
            Controller::Scripted(s) => s.blender.num_joints,
        }
    }

    /// The composition and skill names of a blending controller.
    fn blend(&self) -> Option<(&Blender, &[String])> {
        match self {
            Controller::Skill(_) => None,
            Controller::Blend(b) => Some((&b.blender, &b.skill_names)),
            Controller::Scripted(s) => Some((&s.blender, &s.skill_names)),
        }
    }

    fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        match self {
            Controller::Skill(p) => p.act(obs, batch, actions),
            Controller::Blend(b) => b.act(obs, batch, actions, trace),
            Controller::Scripted(s) => s.act(obs, batch, actions, trace),
        }
    }
}

/// What to evaluate.
pub struct EvalSpec {
    pub env: EnvKind,
    pub rollouts: usize,
    pub seed: u64,
    pub threads: Option<usize>,
    /// Walking: (vx, vy) held fixed with heading 0.
    pub command: Option<[f32; 2]>,
    /// Walking: the command-grid protocol ([`COMMAND_GRID`]) instead of one command.
    pub command_grid: bool,
    /// Non-zero stops the rollouts before the next step (a signal handler sets it): the metrics
    /// then cover the rollouts that had ended, marked `partial`.
    pub stop: Option<Arc<AtomicUsize>>,
    /// How many rollouts (the first ones) the observer is shown: 1 for a log of rollout 0, all
    /// of them for a log of every rollout.
    pub observed: usize,
}

/// The walking command grid: every combination of these body-frame vx, vy (m/s) and ωz (rad/s),
/// the range the tasks command (45 commands, standing included).
pub const COMMAND_GRID: ([f32; 5], [f32; 3], [f32; 3]) =
    ([-0.5, 0.0, 0.5, 1.0, 1.5], [-0.5, 0.0, 0.5], [-1.0, 0.0, 1.0]);
/// In the grid protocol each rollout holds a grid command for U[2, 4] s, then switches to
/// another one drawn at random; errors are read from 1 s after each switch on.
const GRID_HOLD_S: (f32, f32) = (2.0, 4.0);
const GRID_SETTLE_S: f32 = 1.0;
/// The gait-cycle means average the base velocity over one cycle of the reference gait, which
/// removes the sway of stepping (a command asks for a mean velocity; within a step the pelvis
/// swings sideways whatever the command).
const GRID_CYCLE_S: f32 = sb_sim::envs::context::Gait::CYCLE_S;

fn grid_commands() -> Vec<[f32; 3]> {
    let (vx, vy, wz) = COMMAND_GRID;
    let mut out = vec![];
    for &x in &vx {
        for &y in &vy {
            for &w in &wz {
                out.push([x, y, w]);
            }
        }
    }
    out
}

/// Tracking on the command grid: mean |v − cmd| per component, the base's planar speed at the
/// zero command, and each grid command's errors.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CommandGridMetrics {
    /// Mean |v − cmd| of the instantaneous body-frame base velocity, per component.
    pub vx_error: f64,
    pub vy_error: f64,
    pub yaw_rate_error: f64,
    /// The same of the base velocity averaged over the last gait cycle (`cycle_s`), read once a
    /// whole cycle lies `settle_s` past the change: tracking without the sway of stepping.
    pub vx_error_cycle_mean: f64,
    pub vy_error_cycle_mean: f64,
    pub yaw_rate_error_cycle_mean: f64,
    pub cycle_s: f32,
    /// Net drift while commanded to stand (m/s): the base's planar displacement over each zero-command
    /// hold (from `settle_s` after the change to the next change or the end), over the time held.
    pub zero_command_drift: f64,
    /// Mean instantaneous ‖(vx, vy)‖ while commanded to stand (m/s): drift plus the sway of
    /// stepping in place.
    pub zero_command_speed: f64,
    pub hold_s: (f32, f32),
    pub settle_s: f32,
    pub cells: Vec<CommandCell>,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CommandCell {
    /// (vx, vy, ωz)
    pub command: [f32; 3],
    pub vx_error: f64,
    pub vy_error: f64,
    pub yaw_rate_error: f64,
    /// Errors of the gait-cycle means ([`CommandGridMetrics::vx_error_cycle_mean`]).
    pub vx_error_cycle_mean: f64,
    pub vy_error_cycle_mean: f64,
    pub yaw_rate_error_cycle_mean: f64,
    /// Mean measured (vx, vy, ωz) over the settled steps: its difference from `command` is the
    /// bias (e.g. vy pulled against the turn at speed), the rest of the error is spread.
    pub velocity_mean: [f64; 3],
    pub samples: usize,
    /// Rollouts that fell while this command was held.
    pub falls: usize,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Metrics {
    /// The env evaluated (a skill or a task).
    pub env: String,
    pub rollouts: usize,
    pub episode_s: f32,
    /// Accuracy, m (walking: m/s), lower is better.
    pub accuracy: f64,
    pub accuracy_std: f64,
    pub accuracy_metric: String,
    pub accuracy_samples: usize,
    pub base_roll: f64,
    pub base_pitch: f64,
    pub root_height: f64,
    pub dof_vel: f64,
    pub dof_torque: f64,
    /// mean |q̇| × mean |τ| (the official definition, quirk 19).
    pub dof_energy: f64,
    pub falls: usize,
    /// What ended the fallen rollouts, most frequent first.
    pub terminations: Vec<TerminationCount>,
    pub env_steps: usize,
    pub wall_s: f64,
    /// The command-grid protocol's tracking figures (walking with `command_grid`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub commands: Option<CommandGridMetrics>,
    /// Reaching: the per-hand error at target switches by region of the target space.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regions: Option<Vec<RegionMetrics>>,
    /// BoxPush: the accuracy metric had the object stayed where it was after the first control
    /// step (before any hand reaches it), over the same rollouts: what doing nothing scores.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy_untouched: Option<f64>,
    /// True when the evaluation was stopped early: `rollouts` counts only those that had ended.
    pub partial: bool,
}

/// Fallen rollouts that ended the same way (`link↔partner`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct TerminationCount {
    /// E.g. `pelvis↔ground`, `torso_link↔left_elbow_link`, `non-finite state`.
    pub cause: String,
    /// The robot touched itself (the official termination counts arm–torso contact too).
    pub self_contact: bool,
    pub rollouts: usize,
    /// Mean root height at the terminating step, m (standing ≈ 1.0).
    pub base_height: f64,
}

/// Groups terminations by cause, most frequent first.
fn count_terminations<'a>(ends: impl Iterator<Item = &'a Termination>) -> Vec<TerminationCount> {
    let mut counts: Vec<TerminationCount> = vec![];
    for t in ends {
        let cause = t.label();
        match counts.iter_mut().find(|c| c.cause == cause) {
            Some(c) => {
                c.base_height += t.base_height as f64;
                c.rollouts += 1;
            }
            None => counts.push(TerminationCount {
                cause,
                self_contact: t.self_contact,
                rollouts: 1,
                base_height: t.base_height as f64,
            }),
        }
    }
    for c in &mut counts {
        c.base_height /= c.rollouts as f64;
    }
    counts.sort_by(|a, b| b.rollouts.cmp(&a.rollouts).then_with(|| a.cause.cmp(&b.cause)));
    counts
}

/// One region of the reaching target space (offsets from the rest wrist; y outward for either hand).
#[derive(Clone, Debug, serde::Serialize)]
pub struct RegionMetrics {
    pub region: &'static str,
    /// Mean per-axis error of one hand at the switch, m.
    pub error: f64,
    /// Hand targets in the region.
    pub samples: usize,
}

/// Whether a hand target (offset from the rest wrist, y outward) lies in a region.
pub type RegionTest = fn([f32; 3]) -> bool;

/// Regions reported for reaching: the official sphere, and the parts the tasks need beyond it (a
/// target can be in several).
pub const REACH_REGIONS: [(&str, RegionTest); 7] = [
    ("all targets", |_| true),
    ("within the official 0.25-m sphere", |d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() <= 0.25),
    ("forward, x > +0.30 m", |d| d[0] > 0.30),
    ("high, z > +0.50 m (FarReach)", |d| d[2] > 0.50),
    ("low, z < -0.10 m (table)", |d| d[2] < -0.10),
    ("across the midline, y < -0.15 m", |d| d[1] < -0.15),
    // Beside BoxPush's cube on the table: the core of `goals::REACH_TABLE_X` × `REACH_TABLE_Z`.
    ("BoxPush cube band, x > +0.25 m, -0.09 < z < +0.03 m", |d| d[0] > 0.25 && d[2] > -0.09 && d[2] < 0.03),
];

/// What a logger sees of one rollout: its state after the reset, then after each control step.
pub struct StepView<'a> {
    pub rollout: usize,
    pub world: &'a sb_sim::World,
    /// Control steps done: 0 is the state after the reset (reward and terms zero, no blend).
    pub step: usize,
    /// Time since the start of the rollouts, s (the world's own clock restarts at every reset).
    pub time: f64,
    /// False once the rollout's episode has ended (its env then runs on, unevaluated).
    pub active: bool,
    pub reward: f32,
    /// dt-scaled reward terms, named as the env's reward table.
    pub terms: &'a [f32],
    pub reward_names: &'a [&'static str],
    /// Task error of this step (the accuracy's quantity), if the env has one per step.
    pub task_error: Option<f64>,
    /// Blended policies: weights and subgoals of this rollout.
    pub blend: Option<BlendView<'a>>,
}

impl<'a> StepView<'a> {
    /// Rollout `i` at t = 0: the state after the reset, before the first action.
    fn at_reset(i: usize, world: &'a sb_sim::World, terms: &'a [f32], reward_names: &'a [&'static str]) -> Self {
        let (step, time, active, reward, task_error, blend) = (0, 0.0, true, 0.0, None, None);
        Self { rollout: i, world, step, time, active, reward, terms, reward_names, task_error, blend }
    }
}

/// One step of a blended policy in one rollout.
pub struct BlendView<'a> {
    pub skills: &'a [String],
    pub goal_dims: &'a [usize],
    /// [K × J], skill-major.
    pub weights: &'a [f32],
    /// Clamped subgoals, concatenated in skill order.
    pub subgoals: &'a [f32],
}

/// Per-step hook for loggers; an error stops the evaluation.
pub type Observer<'a> = dyn FnMut(&StepView) -> Result<(), String> + 'a;

/// A blended controller's per-rollout weights and subgoals of the current step, for loggers.
struct Traces {
    weights: Vec<f32>,
    subgoals: Vec<f32>,
    goal_dims: Vec<usize>,
}

impl Traces {
    fn new(controller: &Controller, n: usize) -> Self {
        let (k, ng) = controller.blend().map_or((0, 0), |(b, _)| (b.skills.len(), b.subgoal_dim()));
        let goal_dims = controller.blend().map_or(vec![], |(b, _)| b.skills.iter().map(|s| s.goal_dim).collect());
        Self { weights: vec![0.0; n * k * NUM_JOINTS], subgoals: vec![0.0; n * ng], goal_dims }
    }

    /// Rollout `i`'s share, if the controller blends.
    fn view<'a>(&'a self, controller: &'a Controller, i: usize) -> Option<BlendView<'a>> {
        let (b, names) = controller.blend()?;
        let (w, g) = (b.skills.len() * NUM_JOINTS, b.subgoal_dim());
        Some(BlendView {
            skills: names,
            goal_dims: &self.goal_dims,
            weights: &self.weights[i * w..(i + 1) * w],
            subgoals: &self.subgoals[i * g..(i + 1) * g],
        })
    }
}

/// Episode length and goal period of the evaluation protocol (docs/reference.md §5.1), from the env's spec.
fn protocol(kind: EnvKind, cfg: &mut EnvConfig) {
    let p = &kind.spec().eval;
    cfg.episode_s = p.episode_s;
    if let Some(period) = p.goal_period_s {
        cfg.goal_period_s = Some(period);
    }
}

/// What one rollout contributes to the metrics (kept per rollout, so that an interrupted
/// evaluation can report exactly the rollouts that had ended).
#[derive(Clone)]
struct Rollout {
    /// Sums over its steps of |roll|, |pitch|, root height, mean |q̇|, mean |τ|.
    sums: [f64; 5],
    steps: usize,
    /// Accuracy samples.
    acc: Vec<f64>,
    /// Reaching: (region mask, error) per hand at each switch.
    regions: Vec<(u32, f64)>,
    fell: bool,
    /// What ended it, when it fell.
    termination: Option<Termination>,
    /// BoxPush: the error after its last non-done step, and after its first.
    last_error: f64,
    first_error: f64,
    /// Command grid: the planar base position and step where the current zero-command hold started
    /// counting, and the latest counted ones.
    stand_from: Option<([f32; 2], usize)>,
    position: ([f32; 2], usize),
    /// Command grid: (vx, vy, ωz) of the settled steps of the current hold, the last gait cycle's.
    cycle: CycleMean,
}

impl Rollout {
    /// Adds one step's |roll|, |pitch|, root height, mean |q̇| and mean |τ| to the proxy sums.
    fn add_proxies(&mut self, w: &sb_sim::World) {
        let (base, j) = (w.base(), w.joints());
        self.sums[0] += base.rpy[0].abs() as f64;
        self.sums[1] += base.rpy[1].abs() as f64;
        self.sums[2] += base.position.z as f64;
        self.sums[3] += j.qd.iter().map(|v| v.abs() as f64).sum::<f64>() / NUM_JOINTS as f64;
        self.sums[4] += j.tau.iter().map(|v| v.abs() as f64).sum::<f64>() / NUM_JOINTS as f64;
        self.steps += 1;
    }

    /// One step of env `e` (goal `g`) under `metric`: its task error, and the accuracy sample
    /// where the protocol takes one (`settled`: past the first second).
    fn record(&mut self, e: &sb_sim::envs::Env, metric: &Metric, g: &[f32], settled: bool) -> Result<f64, SimError> {
        let w = e.world();
        Ok(match metric {
            Metric::ForwardSpeed { .. } => {
                let err = (w.base().linvel_body.x - g[0]).abs() as f64;
                if settled {
                    self.acc.push(err);
                }
                err
            }
            Metric::AtEnd { error, .. } => {
                // After this step; the last one before the episode ends is the sample.
                self.last_error = error(w, g)?;
                if self.first_error.is_nan() {
                    self.first_error = self.last_error;
                }
                self.last_error
            }
            Metric::AtGoalSwitches { error, .. } => {
                // Read when the goal is replaced: against the previous target (docs/reference.md §5.2).
                let err = error(w, g)?;
                if e.goal_age() == 0 {
                    self.acc.push(err);
                    if e.kind() == EnvKind::Skill(Skill::Reaching) {
                        self.regions.extend(reach_regions(e, w, g)?);
                    }
                }
                err
            }
        })
    }

    /// Its episode ended this step: timed out, or ended by `termination` (a fall).
    fn end(&mut self, timed_out: bool, termination: Option<&Termination>, metric: &Metric) {
        self.fell = !timed_out;
        if self.fell {
            self.termination = termination.cloned();
        }
        if matches!(metric, Metric::AtEnd { .. }) && self.last_error.is_finite() {
            self.acc.push(self.last_error);
        }
    }

    fn new(dt: f32) -> Self {
        Self {
            sums: [0.0; 5],
            steps: 0,
            acc: vec![],
            regions: vec![],
            fell: false,
            termination: None,
            last_error: f64::NAN,
            first_error: f64::NAN,
            stand_from: None,
            position: ([0.0; 2], 0),
            cycle: CycleMean::new(dt),
        }
    }
}

/// The command-grid protocol (walking): each rollout's current grid command, when it switches
/// next and how long it has held it, and the errors summed per grid command.
struct GridRun {
    grid: Vec<[f32; 3]>,
    rng: Rng,
    dt: f32,
    settle: usize,
    cell: Vec<usize>,
    switch_at: Vec<usize>,
    since: Vec<usize>,
    /// Per grid command: summed |errors| (vx, vy, ωz) and planar speed; summed measured (vx, vy,
    /// ωz); samples; the summed |errors| of the gait-cycle means and their count; falls.
    sums: Vec<[f64; 4]>,
    velocity: Vec<[f64; 3]>,
    count: Vec<usize>,
    cycle_sums: Vec<[f64; 3]>,
    cycle_count: Vec<usize>,
    falls: Vec<usize>,
}

impl GridRun {
    /// The schedule for `env`'s rollouts, their first commands set: rollout 0 starts standing
    /// (so the drift is always measured), the others spread over the grid.
    fn start(seed: u64, env: &mut VecEnv, dt: f32) -> Result<Self, SimError> {
        let n = env.num_envs();
        let grid = grid_commands();
        let m = grid.len();
        let mut run = Self {
            rng: Rng::new(seed, u64::MAX),
            dt,
            settle: (GRID_SETTLE_S / dt).round() as usize,
            cell: vec![0; n],
            switch_at: vec![0; n],
            since: vec![0; n],
            sums: vec![[0.0; 4]; m],
            velocity: vec![[0.0; 3]; m],
            count: vec![0; m],
            cycle_sums: vec![[0.0; 3]; m],
            cycle_count: vec![0; m],
            falls: vec![0; m],
            grid,
        };
        let zero = run.zero();
        let mut goals = vec![0.0; n * 3];
        for i in 0..n {
            run.cell[i] = (zero + i) % m;
            run.switch_at[i] = run.hold_steps();
            goals[3 * i..3 * i + 3].copy_from_slice(&run.grid[run.cell[i]]);
        }
        env.set_goals(&goals)?;
        Ok(run)
    }

    fn zero(&self) -> usize {
        self.grid.iter().position(|c| *c == [0.0; 3]).expect("the grid holds the zero command")
    }

    fn hold_steps(&mut self) -> usize {
        (self.rng.uniform(GRID_HOLD_S.0, GRID_HOLD_S.1) / self.dt).round() as usize
    }

    /// Moves the rollouts due a switch at step `t` to another command, drawn at random.
    fn switch(
        &mut self,
        t: usize,
        rollouts: &mut [Rollout],
        drift: &mut [f64; 2],
        env: &mut VecEnv,
    ) -> Result<(), SimError> {
        if t == 0 || !self.switch_at.contains(&t) {
            return Ok(());
        }
        let mut goals = env.goals();
        let m = self.grid.len();
        for (i, r) in rollouts.iter_mut().enumerate() {
            if self.switch_at[i] != t {
                continue;
            }
            end_stand(r, drift);
            r.cycle.clear();
            let next = (self.cell[i] + 1 + (self.rng.unit() * (m - 1) as f32) as usize) % m;
            self.cell[i] = next.min(m - 1);
            self.switch_at[i] = t + self.hold_steps();
            self.since[i] = 0;
            goals[3 * i..3 * i + 3].copy_from_slice(&self.grid[self.cell[i]]);
        }
        env.set_goals(&goals)
    }

    /// Rollout `i`'s step `t` under command `g`: its |vx − cmd| (the accuracy sample), summed
    /// into its command's errors once the command has settled.
    fn sample(&mut self, i: usize, t: usize, r: &mut Rollout, base: &sb_sim::state::BaseState, g: &[f32]) -> f64 {
        self.since[i] += 1;
        let v = base.linvel_body;
        let e = [(v.x - g[0]).abs(), (v.y - g[1]).abs(), (base.angvel_body.z - g[2]).abs()];
        if self.since[i] > self.settle && t >= self.settle {
            let c = self.cell[i];
            r.position = ([base.position.x, base.position.y], t);
            if self.grid[c] == [0.0; 3] && r.stand_from.is_none() {
                r.stand_from = Some(r.position);
            }
            for a in 0..3 {
                self.sums[c][a] += e[a] as f64;
            }
            self.sums[c][3] += (v.x * v.x + v.y * v.y).sqrt() as f64;
            for (sum, m) in self.velocity[c].iter_mut().zip([v.x, v.y, base.angvel_body.z]) {
                *sum += m as f64;
            }
            self.count[c] += 1;
            r.acc.push(e[0] as f64);
            r.cycle.push([v.x, v.y, base.angvel_body.z]);
            if r.cycle.is_full() {
                for (a, mean) in r.cycle.mean().into_iter().enumerate() {
                    self.cycle_sums[c][a] += (mean - g[a]).abs() as f64;
                }
                self.cycle_count[c] += 1;
            }
        }
        e[0] as f64
    }

    /// Rollout `i` ended (fell or timed out).
    fn ended(&mut self, i: usize, r: &mut Rollout, drift: &mut [f64; 2]) {
        self.falls[self.cell[i]] += usize::from(r.fell);
        end_stand(r, drift);
    }

    fn metrics(&self, drift: [f64; 2]) -> CommandGridMetrics {
        let per = |x: f64, k: usize| if k > 0 { x / k as f64 } else { f64::NAN };
        let cells = (0..self.grid.len())
            .map(|c| {
                let (s, k, cs, kc) = (self.sums[c], self.count[c], self.cycle_sums[c], self.cycle_count[c]);
                CommandCell {
                    command: self.grid[c],
                    vx_error: per(s[0], k),
                    vy_error: per(s[1], k),
                    yaw_rate_error: per(s[2], k),
                    vx_error_cycle_mean: per(cs[0], kc),
                    vy_error_cycle_mean: per(cs[1], kc),
                    yaw_rate_error_cycle_mean: per(cs[2], kc),
                    velocity_mean: self.velocity[c].map(|x| per(x, k)),
                    samples: k,
                    falls: self.falls[c],
                }
            })
            .collect();
        let total: usize = self.count.iter().sum();
        let component = |a: usize| self.sums.iter().map(|s| s[a]).sum::<f64>() / total.max(1) as f64;
        let cycles: usize = self.cycle_count.iter().sum();
        let cycle_component = |a: usize| per(self.cycle_sums.iter().map(|s| s[a]).sum::<f64>(), cycles);
        let zero = self.zero();
        CommandGridMetrics {
            vx_error: component(0),
            vy_error: component(1),
            yaw_rate_error: component(2),
            vx_error_cycle_mean: cycle_component(0),
            vy_error_cycle_mean: cycle_component(1),
            yaw_rate_error_cycle_mean: cycle_component(2),
            cycle_s: GRID_CYCLE_S,
            zero_command_drift: if drift[1] > 0.0 { drift[0] / (drift[1] * self.dt as f64) } else { f64::NAN },
            zero_command_speed: per(self.sums[zero][3], self.count[zero]),
            hold_s: GRID_HOLD_S,
            settle_s: GRID_SETTLE_S,
            cells,
        }
    }
}

/// Adds the planar displacement and steps of a zero-command hold that is ending to `drift`.
fn end_stand(r: &mut Rollout, drift: &mut [f64; 2]) {
    if let Some((p, t0)) = r.stand_from.take() {
        let (q, t) = r.position;
        drift[0] += (q[0] - p[0]).hypot(q[1] - p[1]) as f64;
        drift[1] += (t - t0) as f64;
    }
}

/// The env of the evaluation protocol, `spec.rollouts` worlds, checked against the controller.
fn eval_env(model: &RobotModel, controller: &Controller, spec: &EvalSpec) -> Result<(EnvConfig, VecEnv), SimError> {
    let kind = spec.env;
    let mut cfg = EnvConfig::evaluation();
    protocol(kind, &mut cfg);
    if let Some([vx, vy]) = spec.command {
        cfg.commands.vx = (vx, vx);
        cfg.commands.vy = (vy, vy);
        cfg.commands.heading = Some((0.0, 0.0));
        cfg.commands.stand_prob = 0.0;
    }
    let n = spec.rollouts;
    if spec.command_grid && kind != EnvKind::Skill(Skill::Walking) {
        return Err(SimError::Evaluation("the command grid applies to h1_walking only".into()));
    }
    let env = VecEnv::new(model, kind, &cfg, n, spec.seed, spec.threads)?;
    if controller.obs_dim() != env.num_obs() || controller.action_dim() != NUM_JOINTS {
        return Err(SimError::Evaluation(format!(
            "policy `{}` takes {} observations and gives {} actions; {} has {} and {}",
            controller.env_name(),
            controller.obs_dim(),
            controller.action_dim(),
            kind.name(),
            env.num_obs(),
            NUM_JOINTS
        )));
    }
    Ok((cfg, env))
}

pub fn evaluate(
    model: &RobotModel,
    controller: &Controller,
    spec: &EvalSpec,
    progress: &mut dyn FnMut(usize, usize),
    observer: &mut Observer,
) -> Result<Metrics, SimError> {
    let kind = spec.env;
    let n = spec.rollouts;
    let (cfg, mut env) = eval_env(model, controller, spec)?;
    let nt = kind.rewards().len();
    let metric = &kind.spec().eval.metric;
    let mut bufs = OwnedBuffers::for_env(&env);
    let mut actions = vec![0.0; n * NUM_JOINTS];
    let mut trace = Traces::new(controller, n);
    let steps = env.max_episode_steps() as usize;
    let c = kind.goal_dim();
    let one_second = (1.0 / cfg.sim.policy_dt()).round() as usize;
    let names = env.reward_names();
    let mut active = vec![true; n];
    let dt = cfg.sim.policy_dt();
    let mut rollouts = vec![Rollout::new(dt); n];
    let start = std::time::Instant::now();
    let mut grid = if spec.command_grid { Some(GridRun::start(spec.seed, &mut env, dt)?) } else { None };
    // Zero-command holds: summed planar displacement (m) and steps.
    let mut drift = [0.0f64; 2];
    env.reset(&mut bufs.view())?;
    // The log starts at t = 0: the state after the reset, before the first action.
    let observed = spec.observed.min(n);
    // Task error of each observed rollout in the current step (reused: no allocation per step).
    let mut step_errors: Vec<Option<f64>> = vec![None; observed];
    for i in 0..observed {
        observer(&StepView::at_reset(i, env.envs()[i].world(), &bufs.terms[i * nt..(i + 1) * nt], &names))
            .map_err(SimError::Evaluation)?;
    }
    let mut steps_done = 0;
    for t in 0..steps {
        if spec.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed) != 0) {
            break;
        }
        if let Some(grid) = grid.as_mut() {
            grid.switch(t, &mut rollouts, &mut drift, &mut env)?;
        }
        let goals = env.goals();
        controller.act(
            &bufs.obs,
            n,
            &mut actions,
            BlendTrace { weights: &mut trace.weights, subgoals: &mut trace.subgoals },
        );
        env.step(&actions, &mut bufs.view())?;
        steps_done = t + 1;
        step_errors.fill(None);
        for (i, r) in rollouts.iter_mut().enumerate() {
            if !active[i] {
                continue;
            }
            if bufs.dones[i] > 0.0 {
                active[i] = false;
                r.end(bufs.time_outs[i] > 0.0, env.envs()[i].last_termination(), metric);
                if let Some(grid) = grid.as_mut() {
                    grid.ended(i, r, &mut drift);
                }
                continue;
            }
            let e = &env.envs()[i];
            let g = &goals[i * c..(i + 1) * c];
            let err = match grid.as_mut() {
                // The grid is a walking protocol (checked above).
                Some(grid) => Some(grid.sample(i, t, r, &e.world().base(), g)),
                None => Some(r.record(e, metric, g, t >= one_second)?),
            };
            r.add_proxies(e.world());
            if i < observed {
                step_errors[i] = err;
            }
        }
        for (i, &task_error) in step_errors.iter().enumerate() {
            let view = StepView {
                rollout: i,
                world: env.envs()[i].world(),
                step: t + 1,
                time: (t + 1) as f64 * cfg.sim.policy_dt() as f64,
                active: active[i],
                reward: bufs.rewards[i],
                terms: &bufs.terms[i * nt..(i + 1) * nt],
                reward_names: &names,
                task_error,
                blend: trace.view(controller, i),
            };
            observer(&view).map_err(SimError::Evaluation)?;
        }
        progress(t + 1, steps);
    }
    let partial = steps_done < steps;
    for (r, &running) in rollouts.iter_mut().zip(&active) {
        end_stand(r, &mut drift);
        // A rollout still running at the end takes its last error (BoxPush: none, with the
        // protocol's 2.5-s time-out).
        if !partial && running && r.last_error.is_finite() {
            r.acc.push(r.last_error);
        }
    }
    // Stopped early: only the rollouts that had ended count (a running one would bias every mean).
    let counted: Vec<&Rollout> =
        rollouts.iter().zip(&active).filter(|(_, &a)| !partial || !a).map(|(r, _)| r).collect();
    let mut m = summarize(kind, &counted, spec.command_grid);
    m.episode_s = cfg.episode_s;
    m.env_steps = n * steps_done;
    m.wall_s = start.elapsed().as_secs_f64();
    m.commands = grid.map(|grid| grid.metrics(drift));
    m.partial = partial;
    Ok(m)
}

/// The metrics of the rollouts that count: accuracy over all their samples, the proxies over
/// all their steps (the paper's definitions), falls and what ended them.
fn summarize(kind: EnvKind, counted: &[&Rollout], command_grid: bool) -> Metrics {
    let metric = &kind.spec().eval.metric;
    let acc: Vec<f64> = counted.iter().flat_map(|r| r.acc.iter().copied()).collect();
    let count: usize = counted.iter().map(|r| r.steps).sum();
    let mut sums = [0.0f64; 5];
    for r in counted {
        for (s, v) in sums.iter_mut().zip(r.sums) {
            *s += v;
        }
    }
    let falls = counted.iter().filter(|r| r.fell).count();
    let mean = |v: f64| if count > 0 { v / count as f64 } else { f64::NAN };
    let regions = (kind == EnvKind::Skill(Skill::Reaching)).then(|| {
        REACH_REGIONS
            .iter()
            .enumerate()
            .map(|(k, (name, _))| {
                let errs: Vec<f64> = counted
                    .iter()
                    .flat_map(|r| r.regions.iter())
                    .filter(|(m, _)| m & (1 << k) != 0)
                    .map(|(_, e)| *e)
                    .collect();
                let error = if errs.is_empty() { f64::NAN } else { errs.iter().sum::<f64>() / errs.len() as f64 };
                RegionMetrics { region: name, error, samples: errs.len() }
            })
            .collect()
    });
    let accuracy_untouched = matches!(metric, Metric::AtEnd { .. }).then(|| {
        let first: Vec<f64> = counted.iter().map(|r| r.first_error).filter(|e| e.is_finite()).collect();
        first.iter().sum::<f64>() / first.len().max(1) as f64
    });
    let m = acc.iter().sum::<f64>() / acc.len().max(1) as f64;
    let sd = (acc.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / acc.len().max(1) as f64).sqrt();
    Metrics {
        env: kind.name().into(),
        rollouts: counted.len(),
        accuracy: if acc.is_empty() { f64::NAN } else { m },
        accuracy_std: if acc.is_empty() { f64::NAN } else { sd }, // null beside a null accuracy
        accuracy_metric: accuracy_metric(kind, command_grid).into(),
        accuracy_samples: acc.len(),
        base_roll: mean(sums[0]),
        base_pitch: mean(sums[1]),
        root_height: mean(sums[2]),
        dof_vel: mean(sums[3]),
        dof_torque: mean(sums[4]),
        dof_energy: mean(sums[3]) * mean(sums[4]),
        falls,
        terminations: count_terminations(counted.iter().filter_map(|r| r.termination.as_ref())),
        regions,
        accuracy_untouched,
        ..Metrics::default()
    }
}

fn accuracy_metric(kind: EnvKind, grid: bool) -> &'static str {
    if grid {
        "mean |vx − cmd| (m/s) on the command grid, from 1 s after each change"
    } else {
        kind.spec().eval.metric.describe()
    }
}

/// Each hand's (region mask, error) at a reaching switch against target pair `g`.
fn reach_regions(e: &sb_sim::envs::Env, w: &sb_sim::World, g: &[f32]) -> Result<[(u32, f64); 2], SimError> {
    let rest = e.anchors().wrists;
    let mut out = [(0, 0.0); 2];
    for (h, name) in ["left_wrist_link", "right_wrist_link"].into_iter().enumerate() {
        let p = w.link_pose(name)?.translation;
        let t = &g[3 * h..3 * h + 3];
        let side = if h == 0 { 1.0 } else { -1.0 };
        let d = [t[0] - rest[h].x, side * (t[1] - rest[h].y), t[2] - rest[h].z];
        let mask = REACH_REGIONS.iter().enumerate().filter(|(_, (_, inside))| inside(d)).map(|(k, _)| 1 << k).sum();
        out[h] = (mask, mean_abs(&[p.x, p.y, p.z], t));
    }
    Ok(out)
}
