//! Tasks and skills declared as data (JSON), without Rust or a rebuild: a scene (static, dynamic,
//! markers), a wrist or object goal drawn from a box, reward terms by name from the term library
//! (`rewards::LIBRARY`) with their scales, terminations, the episode and the evaluation protocol.
//! A declaration with `"kind": "skill"` is a primitive skill (a wrist goal, no skills of its own),
//! which tasks can then blend. `declare` checks a declaration whole and registers it; every tool
//! then knows the env by name (`make`, `sb-train task|skill`, `sb-eval --task`). Files named in `SKILLBLENDER_TASKS` (paths, or
//! folders of `*.json`, separated like `PATH`) are declared when the registry is first read, so a
//! task reaches separate processes too. docs/tasks.md has the schema and a worked example.
//!
//! A declared spec lives as long as the process (it is leaked once, as compiled specs are
//! `'static`), so a registered task can never change: declaring the same name again with the
//! same declaration (as JSON values: spacing and key order aside) is a no-op, with another an error.

use std::collections::BTreeMap;
use std::sync::{Once, RwLock};

use serde::Deserialize;

use crate::scene::{ObjectKind, ObjectSpec, SceneSpec, Shape};
use crate::{Pose, Result, SimError, Vector};

use super::goals::Goal;
use super::kind::EnvKind as Kind;
use super::metrics::{self, Metric};
use super::rewards::{library_term, RewardTerm, LIBRARY};
use super::skills::Skill;
use super::spec::{EnvSpec, EvalProtocol, GoalSampler, SceneSource, SkillSpec, TaskSpec};
use super::tasks::Task;

/// Bodies whose contact ends an episode, unless the declaration names its own (the tasks').
const TERMINATE_ON: [&str; 5] = ["pelvis", "torso", "shoulder", "hip", "knee"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Declaration {
    name: String,
    description: String,
    /// "task" (the default) or "skill".
    #[serde(default)]
    kind: DeclKind,
    /// A task's skills, in blend order (default walking and reaching); a skill has none.
    #[serde(default)]
    skills: Option<Vec<String>>,
    #[serde(default)]
    scene: Vec<Object>,
    goal: GoalDecl,
    /// Each goal lasts U[lo, hi] s; none: one goal per episode.
    #[serde(default)]
    goal_period_s: Option<[f32; 2]>,
    episode_s: f32,
    /// Term name → scale (per second), from `rewards::LIBRARY`.
    rewards: BTreeMap<String, f32>,
    #[serde(default)]
    terminate_on: Option<Vec<String>>,
    #[serde(default)]
    penalize_on: Vec<String>,
    eval: EvalDecl,
    /// Task-goal values [start, end) that are `skill`'s subgoal (its first values).
    #[serde(default)]
    goal_passthrough: Option<Passthrough>,
}

#[derive(Deserialize, Default, PartialEq)]
#[serde(rename_all = "snake_case")]
enum DeclKind {
    #[default]
    Task,
    Skill,
}

fn default_skills() -> Vec<String> {
    vec!["h1_walking".into(), "h1_reaching".into()]
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Object {
    name: String,
    shape: ShapeDecl,
    /// "static" (collides) or "marker" (drawn only; markers follow the goal's targets, in order).
    kind: KindDecl,
    position: [f32; 3],
    #[serde(default = "default_friction")]
    friction: f32,
    #[serde(default = "default_color")]
    color: [f32; 4],
}

fn default_friction() -> f32 {
    1.0
}

fn default_color() -> [f32; 4] {
    [0.7, 0.7, 0.7, 1.0]
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum ShapeDecl {
    /// Half extents, m.
    Cuboid([f32; 3]),
    /// Radius, m.
    Sphere(f32),
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum KindDecl {
    Static,
    Marker,
    /// Moves under gravity and contact (mass, kg): the movable object an `object` goal names.
    Dynamic {
        mass: f32,
    },
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum GoalDecl {
    /// One wrist ("left" or "right") to a point in [lo, hi] (world frame, m).
    Hand { hand: String, lo: [f32; 3], hi: [f32; 3] },
    /// Both wrists, each to a point in its box.
    Wrists { left_lo: [f32; 3], left_hi: [f32; 3], right_lo: [f32; 3], right_hi: [f32; 3] },
    /// The scene's dynamic object, placed in [lo, hi] each episode, to its start plus an offset
    /// drawn in [offset_lo, offset_hi] (BoxPush's goal).
    Object { lo: [f32; 3], hi: [f32; 3], offset_lo: [f32; 3], offset_hi: [f32; 3] },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalDecl {
    episode_s: f32,
    /// "at_end" or "at_goal_switches": when the wrist error is read.
    metric: String,
    #[serde(default)]
    goal_period_s: Option<[f32; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Passthrough {
    skill: String,
    goal: [usize; 2],
}

struct Registered {
    text: String,
    /// The declaration as a JSON value: what "the same declaration" compares.
    value: serde_json::Value,
    spec: Spec,
}

#[derive(Clone, Copy)]
enum Spec {
    Task(&'static TaskSpec),
    Skill(&'static SkillSpec),
}

impl Spec {
    fn name(self) -> &'static str {
        match self {
            Spec::Task(t) => t.env.name,
            Spec::Skill(s) => s.env.name,
        }
    }

    /// The env it is, at registry place `i`.
    fn kind(self, i: usize) -> Kind {
        match self {
            Spec::Task(_) => Kind::Task(Task::Declared(i as u16)),
            Spec::Skill(_) => Kind::Skill(Skill::Declared(i as u16)),
        }
    }
}

static REGISTRY: RwLock<Vec<Registered>> = RwLock::new(Vec::new());
static FROM_ENV: Once = Once::new();

fn registry() -> std::sync::RwLockReadGuard<'static, Vec<Registered>> {
    FROM_ENV.call_once(declare_from_env);
    REGISTRY.read().unwrap_or_else(|e| e.into_inner())
}

/// The declared tasks, in the order they were declared.
pub fn tasks() -> Vec<Task> {
    let r = registry();
    (0..r.len()).filter_map(|i| r[i].spec.kind(i).task()).collect()
}

/// The declared skills, in the order they were declared.
pub fn skills() -> Vec<Skill> {
    let r = registry();
    (0..r.len()).filter_map(|i| r[i].spec.kind(i).skill()).collect()
}

/// The spec of declared task `i` (a `Task::Declared` only comes from this registry).
pub fn spec(i: u16) -> &'static TaskSpec {
    match registry()[i as usize].spec {
        Spec::Task(t) => t,
        Spec::Skill(s) => unreachable!("{} is a declared skill, not a task", s.env.name),
    }
}

/// The spec of declared skill `i` (a `Skill::Declared` only comes from this registry).
pub fn skill_spec(i: u16) -> &'static SkillSpec {
    match registry()[i as usize].spec {
        Spec::Skill(s) => s,
        Spec::Task(t) => unreachable!("{} is a declared task, not a skill", t.env.name),
    }
}

/// Checks a JSON declaration whole and registers it; returns its env (a task, or a skill where
/// it says `"kind": "skill"`). Nothing is registered when anything in it is refused.
pub fn declare(text: &str) -> Result<Kind> {
    FROM_ENV.call_once(declare_from_env);
    declare_text(text)
}

fn declare_text(text: &str) -> Result<Kind> {
    let bad = SimError::Declaration;
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    let d = Declaration::deserialize(&value).map_err(|e| bad(e.to_string()))?;
    let mut registry = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = registry.iter().position(|r| r.spec.name() == d.name) {
        return if registry[i].value == value {
            Ok(registry[i].spec.kind(i))
        } else {
            Err(bad(format!("an env called {:?} is already declared, differently", d.name)))
        };
    }
    if Skill::ALL.iter().any(|s| s.name() == d.name) || Task::ALL.iter().any(|t| t.name() == d.name) {
        return Err(bad(format!("{:?} is a compiled env's name", d.name)));
    }
    // Skills a task blends may be declared ones, registered before it (read here: the registry is
    // locked for writing, so `Skill::from_name` would wait on itself).
    let declared_skills: Vec<(&'static str, usize)> = registry
        .iter()
        .filter_map(|r| match r.spec {
            Spec::Skill(s) => Some((s.env.name, s.env.goal_dim)),
            Spec::Task(_) => None,
        })
        .collect();
    let spec = build(d, &declared_skills).map_err(bad)?;
    if registry.len() >= u16::MAX as usize {
        return Err(bad("too many declared envs".into()));
    }
    registry.push(Registered { text: text.to_string(), value, spec });
    let i = registry.len() - 1;
    Ok(registry[i].spec.kind(i))
}

/// The file beside a policy or a run that declares its task (written by `sb-train` for a declared
/// task), so the folder carries what it needs.
pub const FILE: &str = "task.json";

/// Declares the task or skill of a policy or run folder from its `task.json`, if it has one; a
/// task's declared skills (`skills/<skill>/task.json`) first.
pub fn declare_beside(dir: &std::path::Path) -> Result<()> {
    if let Ok(entries) = std::fs::read_dir(dir.join("skills")) {
        let mut skills: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        skills.sort();
        for skill in skills {
            declare_file(&skill.join(FILE))?;
        }
    }
    declare_file(&dir.join(FILE))
}

fn declare_file(file: &std::path::Path) -> Result<()> {
    if !file.is_file() {
        return Ok(());
    }
    let text = std::fs::read_to_string(file).map_err(|e| SimError::Declaration(format!("{}: {e}", file.display())))?;
    declare(&text).map(|_| ()).map_err(|e| SimError::Declaration(format!("{}: {e}", file.display())))
}

/// The JSON text a declared task or skill was declared with (None for a compiled env).
pub fn text(kind: Kind) -> Option<String> {
    let i = match kind {
        Kind::Task(Task::Declared(i)) | Kind::Skill(Skill::Declared(i)) => i,
        _ => return None,
    };
    registry().get(i as usize).map(|r| r.text.clone())
}

/// Declares every file `SKILLBLENDER_TASKS` names; a file that is refused is reported on stderr
/// in one line and skipped (the registry is read where no error can be returned).
fn declare_from_env() {
    let Some(paths) = std::env::var_os("SKILLBLENDER_TASKS") else { return };
    for path in std::env::split_paths(&paths) {
        let files = match std::fs::read_dir(&path) {
            Ok(dir) => {
                let mut f: Vec<_> = dir
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "json"))
                    .collect();
                f.sort();
                f
            }
            Err(_) => vec![path.clone()],
        };
        // Skills first, so that the tasks that blend them find them.
        let mut texts: Vec<_> = files.into_iter().map(|f| (std::fs::read_to_string(&f), f)).collect();
        texts.sort_by_key(|(text, _)| !text.as_ref().is_ok_and(|t| declares_a_skill(t)));
        for (text, file) in texts {
            let result = text.map_err(|e| SimError::Declaration(e.to_string())).and_then(|text| declare_text(&text));
            if let Err(e) = result {
                eprintln!("skillblender: SKILLBLENDER_TASKS: {} skipped: {e}", file.display());
            }
        }
    }
}

fn declares_a_skill(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text).is_ok_and(|v| v.get("kind").is_some_and(|k| k == "skill"))
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

fn finite(what: &str, v: &[f32]) -> std::result::Result<(), String> {
    match v.iter().all(|x| x.is_finite()) {
        true => Ok(()),
        false => Err(format!("{what} must be finite numbers, got {v:?}")),
    }
}

fn period(what: &str, p: Option<[f32; 2]>) -> std::result::Result<Option<(f32, f32)>, String> {
    match p {
        None => Ok(None),
        Some([lo, hi]) if lo > 0.0 && lo <= hi && hi.is_finite() => Ok(Some((lo, hi))),
        Some(p) => Err(format!("{what} must be [lo, hi] with 0 < lo ≤ hi, got {p:?}")),
    }
}

fn build(d: Declaration, declared_skills: &[(&'static str, usize)]) -> std::result::Result<Spec, String> {
    if d.name.is_empty() || !d.name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_') {
        return Err(format!("name must be lower-case letters, digits and _, got {:?}", d.name));
    }
    let is_skill = d.kind == DeclKind::Skill;
    if is_skill && (d.skills.is_some() || d.goal_passthrough.is_some()) {
        return Err("a skill blends no skills: it takes no \"skills\" or \"goal_passthrough\"".into());
    }
    if is_skill && matches!(d.goal, GoalDecl::Object { .. }) {
        return Err("a skill's goal is \"hand\" or \"wrists\" (a blender sets it as a subgoal)".into());
    }
    // Every skill a task can blend, with its goal width.
    let known: Vec<(&'static str, usize)> =
        Skill::ALL.iter().map(|k| (k.name(), k.goal_dim())).chain(declared_skills.iter().copied()).collect();
    let skills: Vec<&'static str> = d
        .skills
        .clone()
        .unwrap_or_else(default_skills)
        .iter()
        .map(|s| {
            known.iter().map(|k| k.0).find(|n| n == s).ok_or_else(|| {
                let names: Vec<_> = known.iter().map(|k| k.0).collect();
                format!("unknown skill {s:?} (known: {})", names.join(", "))
            })
        })
        .collect::<std::result::Result<_, _>>()?;
    if skills.is_empty() && !is_skill {
        return Err("a task blends at least one skill".into());
    }
    // The goal: what is sampled, observed (goal_dim) and measured.
    let (sample_goal, goal_dim, error): (_, _, metrics::GoalError) = match &d.goal {
        GoalDecl::Hand { hand, lo, hi } => {
            let (h, error): (usize, metrics::GoalError) = match hand.as_str() {
                "left" => (0, metrics::left_wrist_error),
                "right" => (1, metrics::right_wrist_error),
                h => return Err(format!("goal.hand must be \"left\" or \"right\", got {h:?}")),
            };
            check_box("goal", lo, hi)?;
            (GoalSampler::HandInBox { hand: h, lo: *lo, hi: *hi }, 3, error)
        }
        GoalDecl::Wrists { left_lo, left_hi, right_lo, right_hi } => {
            check_box("goal left", left_lo, left_hi)?;
            check_box("goal right", right_lo, right_hi)?;
            let sampler = GoalSampler::WristsInBoxes { lo: [*left_lo, *right_lo], hi: [*left_hi, *right_hi] };
            (sampler, 6, metrics::wrist_error as metrics::GoalError)
        }
        GoalDecl::Object { lo, hi, offset_lo, offset_hi } => {
            check_box("goal", lo, hi)?;
            check_box("goal offset", offset_lo, offset_hi)?;
            let dynamic = d.scene.iter().filter(|o| matches!(o.kind, KindDecl::Dynamic { .. })).count();
            if dynamic != 1 {
                return Err(format!("an object goal moves the scene's one dynamic object; the scene has {dynamic}"));
            }
            let sampler = GoalSampler::ObjectInBox { lo: *lo, hi: *hi, offset_lo: *offset_lo, offset_hi: *offset_hi };
            (sampler, 9, metrics::box_error as metrics::GoalError)
        }
    };
    if d.rewards.is_empty() {
        return Err("rewards: name at least one term".into());
    }
    let mut rewards = vec![];
    for (name, scale) in &d.rewards {
        let Some((name, f)) = library_term(name) else {
            let known: Vec<_> = LIBRARY.iter().map(|(n, _)| *n).collect();
            return Err(format!("rewards: unknown term {name:?} (the library: {})", known.join(", ")));
        };
        finite(&format!("rewards.{name}"), &[*scale])?;
        rewards.push(RewardTerm { name, scale: *scale, f });
    }
    if !(d.episode_s > 0.0 && d.episode_s <= 600.0) {
        return Err(format!("episode_s must be in (0, 600] s, got {}", d.episode_s));
    }
    if !(d.eval.episode_s > 0.0 && d.eval.episode_s <= 600.0) {
        return Err(format!("eval.episode_s must be in (0, 600] s, got {}", d.eval.episode_s));
    }
    let goal_period_s = period("goal_period_s", d.goal_period_s)?.unwrap_or((f32::INFINITY, f32::INFINITY));
    let eval_period = period("eval.goal_period_s", d.eval.goal_period_s)?;
    let what = if matches!(d.goal, GoalDecl::Object { .. }) { "object − goal" } else { "wrist − target" };
    let describe = leak(format!("mean per-axis |{what}| ({}) (m)", d.eval.metric.replace('_', " ")));
    let metric = match d.eval.metric.as_str() {
        "at_end" => Metric::AtEnd { error, describe },
        "at_goal_switches" => Metric::AtGoalSwitches { error, describe },
        m => return Err(format!("eval.metric must be \"at_end\" or \"at_goal_switches\", got {m:?}")),
    };
    let mut objects = vec![];
    for o in &d.scene {
        finite(&format!("scene object {:?}", o.name), &o.position)?;
        finite(&format!("scene object {:?}", o.name), &o.color)?;
        let shape = match o.shape {
            ShapeDecl::Cuboid(h) if h.iter().all(|x| *x > 0.0 && x.is_finite()) => {
                Shape::Cuboid { half_extents: Vector::from_array(h) }
            }
            ShapeDecl::Sphere(r) if r > 0.0 && r.is_finite() => Shape::Sphere { radius: r },
            _ => return Err(format!("scene object {:?}: sizes must be positive", o.name)),
        };
        if !(o.friction >= 0.0 && o.friction.is_finite()) {
            return Err(format!("scene object {:?}: friction must be ≥ 0", o.name));
        }
        let kind = match o.kind {
            KindDecl::Static => ObjectKind::Static,
            KindDecl::Marker => ObjectKind::Marker,
            KindDecl::Dynamic { mass } if mass > 0.0 && mass.is_finite() => ObjectKind::Dynamic { mass },
            KindDecl::Dynamic { .. } => return Err(format!("scene object {:?}: mass must be > 0 kg", o.name)),
        };
        let pose = Pose::from_translation(Vector::from_array(o.position));
        objects.push(ObjectSpec { name: o.name.clone(), shape, kind, pose, friction: o.friction, color: o.color });
    }
    let bodies = |names: Vec<String>| -> &'static [&'static str] {
        Box::leak(names.into_iter().map(leak).collect::<Vec<_>>().into_boxed_slice())
    };
    let terminate_on = d.terminate_on.unwrap_or_else(|| TERMINATE_ON.iter().map(|s| s.to_string()).collect());
    let goal_passthrough = match d.goal_passthrough {
        None => None,
        Some(Passthrough { skill, goal: [a, b] }) => {
            let Some(&name) = skills.iter().find(|s| **s == skill) else {
                return Err(format!("goal_passthrough.skill {skill:?} is not one of the task's skills"));
            };
            let skill_goal = known.iter().find(|k| k.0 == name).map_or(0, |k| k.1);
            if !(a < b && b <= goal_dim && b - a <= skill_goal) {
                return Err(format!(
                    "goal_passthrough.goal [{a}, {b}] must lie in the task goal (width {goal_dim}) and fit \
                     {name}'s subgoal (width {skill_goal})"
                ));
            }
            Some((name, a, b))
        }
    };
    let name = leak(d.name);
    let env = EnvSpec {
        name,
        rewards: Box::leak(rewards.into_boxed_slice()),
        terminate_on: bodies(terminate_on),
        penalize_on: bodies(d.penalize_on),
        goal_dim,
        goal_period_s,
        episode_s: d.episode_s,
        gait: false,
        // A blended walking skill observes the gait clock it was trained with, as in every task;
        // a skill without a gait observes none.
        clock_dim: if is_skill { 0 } else { 2 },
        scene: SceneSource::Declared(SceneSpec { name: name.to_string(), objects }),
        sample_goal,
        eval: EvalProtocol { episode_s: d.eval.episode_s, goal_period_s: eval_period, metric },
    };
    if is_skill {
        // The goal from its raw form (world-frame targets, as `VecEnv::goals` holds them).
        let goal_from_raw: fn(&[f32]) -> Goal = match env.sample_goal {
            GoalSampler::HandInBox { hand: 0, .. } => {
                |g| Goal::Wrist { hand: 0, target: Vector::new(g[0], g[1], g[2]) }
            }
            GoalSampler::HandInBox { .. } => |g| Goal::Wrist { hand: 1, target: Vector::new(g[0], g[1], g[2]) },
            _ => |g| Goal::Wrists { target: [Vector::new(g[0], g[1], g[2]), Vector::new(g[3], g[4], g[5])] },
        };
        // Subgoals in goal-block units (wrist − target, m), clamped as reaching's.
        let spec = SkillSpec { env, goal_from_raw, subgoal_clamp: (-1.0, 1.0), practice_scene: None };
        return Ok(Spec::Skill(Box::leak(Box::new(spec))));
    }
    Ok(Spec::Task(Box::leak(Box::new(TaskSpec {
        describe: leak(d.description),
        env,
        skills: Box::leak(skills.into_boxed_slice()),
        goal_passthrough,
        mirror: None,
        gated_skill: None,
    }))))
}

fn check_box(what: &str, lo: &[f32; 3], hi: &[f32; 3]) -> std::result::Result<(), String> {
    finite(what, lo)?;
    finite(what, hi)?;
    match lo.iter().zip(hi).all(|(a, b)| a <= b) {
        true => Ok(()),
        false => Err(format!("{what}: lo must be ≤ hi on every axis, got lo {lo:?}, hi {hi:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REACH: &str = r#"{"name": "unit_reach", "description": "d",
        "goal": {"kind": "hand", "hand": "left", "lo": [0.3, 0.1, 1.0], "hi": [0.4, 0.2, 1.1]},
        "episode_s": 4.0, "rewards": {"hand_pos": 5.0, "alive": 1.0},
        "eval": {"episode_s": 2.0, "metric": "at_end"}}"#;

    #[test]
    fn a_declared_task_is_registered_once_with_what_it_declares() {
        let Kind::Task(task) = declare(REACH).unwrap() else { panic!("a task declaration is a task") };
        assert_eq!(declare(REACH).unwrap(), Kind::Task(task), "the same text again is the same task");
        let respaced: serde_json::Value = serde_json::from_str(REACH).unwrap();
        assert_eq!(
            declare(&respaced.to_string()).unwrap(),
            Kind::Task(task),
            "the same declaration, written otherwise"
        );
        assert!(Task::all().contains(&task) && Kind::from_name("unit_reach") == Some(Kind::Task(task)));
        let spec = task.spec();
        assert_eq!(spec.skills, ["h1_walking", "h1_reaching"]);
        assert_eq!(spec.env.goal_dim, 3);
        let names: Vec<_> = spec.env.rewards.iter().map(|r| r.name).collect();
        assert_eq!(names, ["alive", "hand_pos"]);
        let other = REACH.replace("4.0", "5.0");
        assert!(declare(&other).unwrap_err().to_string().contains("already declared"));
    }

    #[test]
    fn a_refused_declaration_registers_nothing() {
        for bad in [
            REACH.replace("unit_reach", "unit_bad").replace("hand_pos", "no_term"),
            REACH.replace("unit_reach", "far_reach"),
            REACH.replace("unit_reach", "unit_bad").replace("[0.3, 0.1, 1.0]", "[0.5, 0.1, 1.0]"),
            "not json".to_string(),
        ] {
            let e = declare(&bad).unwrap_err();
            assert!(matches!(e, SimError::Declaration(_)), "{e}");
        }
        // (Other tests declare tasks concurrently: check by name, not by count.)
        assert!(Kind::from_name("unit_bad").is_none());
    }

    #[test]
    fn a_declared_skill_is_a_skill_that_a_declared_task_can_blend() {
        let skill =
            REACH.replace("unit_reach", "unit_skill").replace(r#""description""#, r#""kind": "skill", "description""#);
        let Kind::Skill(s) = declare(&skill).unwrap() else { panic!("kind skill is a skill") };
        assert!(Skill::all().contains(&s) && Skill::from_name("unit_skill") == Some(s));
        assert_eq!((s.goal_dim(), s.subgoal_clamp(), Kind::Skill(s).clock_dim()), (3, (-1.0, 1.0), 0));
        let g = s.goal_from_raw(&[0.1, 0.2, 0.3]);
        assert!(matches!(g, Goal::Wrist { hand: 0, target } if target == Vector::new(0.1, 0.2, 0.3)), "{g:?}");
        let blends = REACH.replace("unit_reach", "unit_blend").replace(
            r#""description": "d","#,
            r#""description": "d", "skills": ["h1_walking", "unit_skill"],
               "goal_passthrough": {"skill": "unit_skill", "goal": [0, 3]},"#,
        );
        let Kind::Task(t) = declare(&blends).unwrap() else { panic!() };
        assert_eq!(t.skills(), ["h1_walking", "unit_skill"]);
        assert_eq!(t.goal_passthrough(), Some(("unit_skill", 0, 3)));
        // A skill has no skills of its own, and its goal is a subgoal a blender can set.
        for bad in [
            skill
                .replace("unit_skill", "unit_bad_skill")
                .replace(r#""episode_s": 4.0"#, r#""episode_s": 4.0, "skills": []"#),
            skill
                .replace("unit_skill", "unit_bad_skill")
                .replace(r#""kind": "hand", "hand": "left","#, r#""kind": "object","#),
        ] {
            assert!(declare(&bad).is_err());
        }
        assert!(Kind::from_name("unit_bad_skill").is_none());
    }

    #[test]
    fn library_names_are_unique() {
        let mut names: Vec<_> = LIBRARY.iter().map(|(n, _)| *n).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), LIBRARY.len());
    }
}
