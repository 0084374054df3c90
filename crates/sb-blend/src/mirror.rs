//! Episodes that run in the mirror: a controller (a script or a learned blender) that sees, for
//! some episodes, the mirror image of its world, and whose actions are mirrored back.
//!
//! Why: the robot and BoxPush's scene are left–right symmetric, the reaching skill is not: it
//! pushes with its left hand far better than with its right (docs/scripted-blenders.md, "box_push:
//! known failure modes"). A push to the left (+y) seen in the mirror is a push to the right, which the left hand
//! makes. The mirror is the reflection about the world's x–z plane: y flips, the hands swap, the
//! gait clock moves half a cycle (the other foot leads), the joints mirror
//! ([`sb_sim::h1::mirror_joints`]), roll and yaw change sign.
//!
//! Each rollout (a row of the batch, the same rollout in the same row at every call) decides at
//! its episode's first step, where the gait clock reads exactly (0, 1), and keeps the decision
//! for the whole episode: a pushed cube can cross its goal's y, and a controller that swapped hands
//! there would lose the push.

use std::ops::Range;
use std::sync::Mutex;

use sb_sim::envs::{obs_layout, EnvKind, Skill, Task};
use sb_sim::h1;

use crate::blend::BlendTrace;

/// Which episodes run in the mirror.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MirrorRule {
    /// BoxPush: those whose goal lies to the cube's left (+y) at the first step.
    LeftPushes,
}

impl MirrorRule {
    pub const ALL: [MirrorRule; 1] = [MirrorRule::LeftPushes];

    /// Its name in a blender's `policy.json` (`blend.mirror`).
    pub fn name(self) -> &'static str {
        match self {
            MirrorRule::LeftPushes => "left_pushes",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }

    /// The task it applies to: the one whose spec names it (`TaskSpec::mirror`).
    pub fn task(self) -> Task {
        Task::ALL.into_iter().find(|t| t.spec().mirror == Some(self.name())).expect("a task names every rule")
    }

    /// The rule a task's script and blenders run, from its spec.
    pub fn of(task: Task) -> Option<Self> {
        task.spec().mirror.and_then(Self::from_name)
    }
}

/// Whether a task observation row is its episode's first step: the gait clock (sin, cos) at
/// `clock_at` reads exactly (0, 1) there and never again within one.
pub fn first_step(row: &[f32], clock_at: usize) -> bool {
    row[clock_at] == 0.0 && row[clock_at + 1] == 1.0
}

/// Where `task`'s observation holds the gait clock, which [`first_step`] reads; an error (for
/// `what`: "a blender with memory", ...) if it has none.
pub fn clock_column(task: Task, what: &str) -> Result<usize, String> {
    let layout = obs_layout(EnvKind::Task(task));
    layout
        .iter()
        .find(|(n, _)| *n == "clock")
        .map(|(_, r)| r.start)
        .ok_or_else(|| format!("{} observes no gait clock: {what} cannot tell its episodes' first steps", task.name()))
}

/// One task's mirror and every rollout's decision.
pub struct EpisodeMirror {
    pub rule: MirrorRule,
    layout: Vec<(&'static str, Range<usize>)>,
    obs_dim: usize,
    clock_at: usize,
    /// The task's skills in blending order, with their subgoal widths.
    skills: Vec<(Skill, usize)>,
    /// Per rollout: its episode runs in the mirror.
    rows: Mutex<Vec<bool>>,
}

impl EpisodeMirror {
    /// The mirror of `task`'s episodes under `rule`; an error if the rule is another task's.
    pub fn new(rule: MirrorRule, task: Task) -> Result<Self, String> {
        if rule.task() != task {
            return Err(format!("the mirror `{}` applies to {}, not {}", rule.name(), rule.task().name(), task.name()));
        }
        let layout = obs_layout(EnvKind::Task(task));
        let clock_at = clock_column(task, "a mirror")?;
        let obs_dim = layout.last().map_or(0, |(_, r)| r.end);
        let skills = task
            .skills()
            .iter()
            .map(|s| Skill::from_name(s).map(|k| (k, k.goal_dim())).ok_or_else(|| format!("unknown skill {s}")))
            .collect::<Result<_, _>>()?;
        Ok(Self { rule, layout, obs_dim, clock_at, skills, rows: Mutex::new(vec![]) })
    }

    /// The same mirror for a blend over `skills` (their names, in blend order) instead of all
    /// the task's: a blender over one of them (the Tables' ablations, the ExBody-style row).
    pub fn for_skills<'a>(mut self, skills: impl IntoIterator<Item = &'a str>) -> Result<Self, String> {
        self.skills = skills
            .into_iter()
            .map(|s| Skill::from_name(s).map(|k| (k, k.goal_dim())).ok_or_else(|| format!("unknown skill {s}")))
            .collect::<Result<_, _>>()?;
        Ok(self)
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Whether an episode whose first observation is `row` runs in the mirror.
    fn decide(&self, row: &[f32]) -> bool {
        match self.rule {
            MirrorRule::LeftPushes => row[1] < 0.0, // cube − goal: the goal lies to the left
        }
    }

    /// Takes `batch` observation rows: decides for the rows at an episode's first step, and
    /// writes what the controller sees into `seen` (the mirrored rows mirrored, the others copied).
    pub fn observe(&self, obs: &[f32], batch: usize, seen: &mut [f32]) {
        let d = self.obs_dim;
        assert_eq!((obs.len(), seen.len()), (batch * d, batch * d), "observation buffer size");
        let mut rows = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        rows.resize(batch, false);
        for (r, mirrored) in rows.iter_mut().enumerate() {
            let (row, out) = (&obs[r * d..(r + 1) * d], &mut seen[r * d..(r + 1) * d]);
            if first_step(row, self.clock_at) {
                *mirrored = self.decide(row);
            }
            if *mirrored {
                self.mirror_obs(row, out);
            } else {
                out.copy_from_slice(row);
            }
        }
    }

    /// Every rollout's decision, as of the last [`observe`](Self::observe).
    pub fn mirrored(&self) -> Vec<bool> {
        self.rows.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// What a blender's `act` does, whichever blender it is: `act_as_seen` fills the actions,
    /// weights and subgoals in the frame the blender saw, and a mirrored episode's are put back
    /// into the world's frame.
    pub fn act_in_world(
        mirror: Option<&EpisodeMirror>,
        actions: &mut [f32],
        batch: usize,
        trace: BlendTrace,
        act_as_seen: impl FnOnce(&mut [f32], BlendTrace),
    ) {
        let BlendTrace { weights, subgoals } = trace;
        act_as_seen(actions, BlendTrace { weights: &mut *weights, subgoals: &mut *subgoals });
        if let Some(mirror) = mirror {
            mirror.restore(actions, batch, Some(BlendTrace { weights, subgoals }));
        }
    }

    /// Back into the world: the actions of the mirrored rows, and their weights [batch × K × J]
    /// and subgoals (the task's skills in order) when given.
    pub fn restore(&self, actions: &mut [f32], batch: usize, trace: Option<BlendTrace>) {
        let j = h1::NUM_JOINTS;
        assert_eq!(actions.len(), batch * j, "action buffer size");
        let (k, ng) = (self.skills.len(), self.skills.iter().map(|(_, d)| d).sum::<usize>());
        let rows = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        let mut trace = trace;
        for (r, _) in rows.iter().enumerate().take(batch).filter(|(_, &m)| m) {
            let mut m = [0.0; h1::NUM_JOINTS];
            h1::mirror_joints(&actions[r * j..(r + 1) * j], &mut m);
            actions[r * j..(r + 1) * j].copy_from_slice(&m);
            if let Some(BlendTrace { weights, subgoals }) = trace.as_mut() {
                for i in 0..k {
                    let w = &mut weights[(r * k + i) * j..(r * k + i + 1) * j];
                    let mirrored: [f32; h1::NUM_JOINTS] = std::array::from_fn(|jj| w[h1::MIRROR_PERM[jj]]);
                    w.copy_from_slice(&mirrored);
                }
                let mut at = r * ng;
                for &(skill, dim) in &self.skills {
                    mirror_subgoal(skill, &mut subgoals[at..at + dim]);
                    at += dim;
                }
            }
        }
    }

    /// One observation row as the mirror image of its world would give it.
    pub fn mirror_obs(&self, obs: &[f32], out: &mut [f32]) {
        let flip_y = |v: &[f32], to: &mut [f32]| to.copy_from_slice(&[v[0], -v[1], v[2]]);
        for (name, r) in &self.layout {
            let (src, dst) = (&obs[r.clone()], &mut out[r.clone()]);
            match (self.rule.task(), *name) {
                // [cube − goal | left wrist − cube | right wrist − cube], world frame.
                (Task::BoxPush, "goal") => {
                    flip_y(&src[0..3], &mut dst[0..3]);
                    flip_y(&src[6..9], &mut dst[3..6]);
                    flip_y(&src[3..6], &mut dst[6..9]);
                }
                (_, "clock") => dst.iter_mut().zip(src).for_each(|(d, s)| *d = -s),
                (_, "dof_pos" | "dof_vel" | "last_action") => h1::mirror_joints(src, dst),
                (_, "base_ang_vel" | "base_euler") => dst.copy_from_slice(&[-src[0], src[1], -src[2]]),
                (task, other) => unreachable!("{} observes no `{other}` block", task.name()),
            }
        }
    }
}

/// A skill's subgoal in the mirror: walking's (2·vx, 2·vy, ωz) body-frame command has vy and ωz
/// change sign; reaching's [left | right] wrist − target, heading frame, swaps the hands with y
/// flipped.
pub fn mirror_subgoal(skill: Skill, g: &mut [f32]) {
    match skill {
        Skill::Walking => {
            g[1] = -g[1];
            g[2] = -g[2];
        }
        Skill::Reaching => {
            let (left, right) = ([g[0], -g[1], g[2]], [g[3], -g[4], g[5]]);
            g[0..3].copy_from_slice(&right);
            g[3..6].copy_from_slice(&left);
        }
        other => unreachable!("no mirror for {other:?}'s subgoal"),
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::BlendedPolicy;

    fn box_push_mirror() -> EpisodeMirror {
        EpisodeMirror::new(MirrorRule::LeftPushes, Task::BoxPush).expect("BoxPush mirrors")
    }

    /// A BoxPush observation: cube − goal `to_goal`, the gait clock at `clock`, every other value
    /// distinct and mirror-asymmetric.
    fn row(m: &EpisodeMirror, to_goal: [f32; 3], clock: [f32; 2]) -> Vec<f32> {
        let mut obs: Vec<f32> = (0..m.obs_dim()).map(|i| 0.01 * ((i * 7) % 13) as f32 - 0.06).collect();
        obs[0..3].copy_from_slice(&to_goal);
        obs[m.clock_at..m.clock_at + 2].copy_from_slice(&clock);
        obs
    }

    #[test]
    fn rules_are_named_and_belong_to_their_task() {
        for rule in MirrorRule::ALL {
            assert_eq!(MirrorRule::from_name(rule.name()), Some(rule));
        }
        assert_eq!(MirrorRule::from_name("right_pushes"), None);
        let err = EpisodeMirror::new(MirrorRule::LeftPushes, Task::FarReach).err().expect("not FarReach's");
        assert!(err.contains("applies to box_push"), "{err}");
    }

    #[test]
    fn an_episode_keeps_the_decision_of_its_first_step() {
        let m = box_push_mirror();
        let (start, later) = ([0.0, 1.0], [0.3, 0.95]);
        let d = m.obs_dim();
        // Rollout 0 pushes left, rollout 1 right.
        let mut obs = [row(&m, [0.0, -0.2, 0.0], start), row(&m, [0.0, 0.2, 0.0], start)].concat();
        let mut seen = vec![0.0; 2 * d];
        m.observe(&obs, 2, &mut seen);
        assert_eq!(m.mirrored(), [true, false]);
        let mut expected = vec![0.0; d];
        m.mirror_obs(&obs[..d], &mut expected);
        assert_eq!((&seen[..d], &seen[d..]), (&expected[..], &obs[d..]));
        // The cubes cross their goals' y mid-episode: nothing changes.
        obs = [row(&m, [0.0, 0.05, 0.0], later), row(&m, [0.0, -0.05, 0.0], later)].concat();
        m.observe(&obs, 2, &mut seen);
        assert_eq!(m.mirrored(), [true, false]);
        // A new episode decides again.
        obs = [row(&m, [0.0, 0.3, 0.0], start), row(&m, [0.0, -0.3, 0.0], later)].concat();
        m.observe(&obs, 2, &mut seen);
        assert_eq!(m.mirrored(), [false, false]);
    }

    #[test]
    fn mirroring_undoes_itself() {
        let m = box_push_mirror();
        let obs = row(&m, [0.01, -0.3, 0.02], [0.0, 1.0]);
        let (mut once, mut twice) = (vec![0.0; obs.len()], vec![0.0; obs.len()]);
        m.mirror_obs(&obs, &mut once);
        m.mirror_obs(&once, &mut twice);
        assert_eq!(twice, obs);
        assert_ne!(once, obs);
        let g = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        for (skill, n) in [(Skill::Walking, 3), (Skill::Reaching, 6)] {
            let mut x = g[..n].to_vec();
            mirror_subgoal(skill, &mut x);
            assert_ne!(x, g[..n]);
            mirror_subgoal(skill, &mut x);
            assert_eq!(x, g[..n]);
        }
    }

    /// A blender with the mirror acts on a left push as the mirror image of its action on the
    /// mirrored (right) push, and reports weights and subgoals in the world frame.
    #[test]
    fn a_mirrored_blender_acts_as_the_mirror_image_of_itself() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/policies/box_push");
        let mut plain = BlendedPolicy::load(&dir).expect("the shipped blender");
        assert_eq!(plain.mirror.as_ref().map(|m| m.rule), Some(MirrorRule::LeftPushes), "shipped with the mirror");
        plain.mirror = None;
        let mut with_mirror = BlendedPolicy::load(&dir).expect("the shipped blender");
        let m = box_push_mirror();
        let left = row(&m, [0.0, -0.2, 0.0], [0.0, 1.0]);
        let mut right = vec![0.0; left.len()];
        m.mirror_obs(&left, &mut right);
        with_mirror.mirror = Some(m);
        let (k, j, ng) = (2, h1::NUM_JOINTS, plain.blender.subgoal_dim());
        let act = |p: &BlendedPolicy, obs: &[f32]| {
            let (mut a, mut w, mut g) = (vec![0.0; j], vec![0.0; k * j], vec![0.0; ng]);
            p.act(obs, 1, &mut a, BlendTrace { weights: &mut w, subgoals: &mut g });
            (a, w, g)
        };
        let (a_left, w_left, g_left) = act(&with_mirror, &left);
        let (a_right, w_right, mut g_right) = act(&plain, &right);
        let mut a_back = [0.0; h1::NUM_JOINTS];
        h1::mirror_joints(&a_right, &mut a_back);
        for (jj, (a, b)) in a_left.iter().zip(&a_back).enumerate() {
            assert!((a - b).abs() < 1e-5, "joint {jj}: {a} against {b}");
        }
        assert_eq!(w_left[h1::MIRROR_PERM[3]], w_right[3]);
        mirror_subgoal(Skill::Walking, &mut g_right[..3]);
        mirror_subgoal(Skill::Reaching, &mut g_right[3..]);
        assert_eq!(g_left, g_right);
        // Without the mirror the left push is another action.
        assert_ne!(act(&plain, &left).0, a_left);
    }
}
