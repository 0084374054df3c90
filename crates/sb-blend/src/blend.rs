//! Blending frozen skills, exactly as `python/skillblender/blend.py` (docs/reference.md §4.3):
//! per-joint (or per-skill scalar) softmax weights over skills, clamped subgoals, each skill fed
//! [subgoal | the trailing block of the task observation it was trained on] (the proprioceptive
//! block, plus the gait clock for walking), actions a = Σᵢ Wᵢ ⊙ aᵢ.

use std::cell::Cell;
use std::path::Path;

use sb_sim::envs::{obs_layout, EnvKind};

use crate::gate::Gate;
use crate::hold::Hold;
use crate::memory::Memory;
use crate::mirror::{EpisodeMirror, MirrorRule};
use crate::policy::{Policy, PolicyError};

thread_local! {
    /// Per-thread buffers (network output, skill observations, skill actions), kept between
    /// calls so the steady-state step allocates nothing. They are taken out of the cell while in
    /// use, not borrowed: a skill's forward pass may run rayon tasks, and a thread waiting on
    /// them can pick up another blend call, which then finds empty buffers instead of a
    /// borrowed cell.
    static NET_OUT: Cell<Vec<f32>> = const { Cell::new(Vec::new()) };
    static SKILL_IO: Cell<(Vec<f32>, Vec<f32>)> = const { Cell::new((Vec::new(), Vec::new())) };
    /// What a blender with a mirror sees (its mirrored rows mirrored).
    static SEEN: Cell<Vec<f32>> = const { Cell::new(Vec::new()) };
    /// The network input of a blender with memory.
    static NET_IN: Cell<Vec<f32>> = const { Cell::new(Vec::new()) };
    /// The network output of a blender with a gate (the gate's values after the blender's).
    static GATED: Cell<Vec<f32>> = const { Cell::new(Vec::new()) };
}

/// `buf` resized to `n` values (contents unspecified; callers overwrite them).
fn sized(buf: &mut Vec<f32>, n: usize) -> &mut [f32] {
    buf.resize(n, 0.0);
    &mut buf[..n]
}

/// One frozen skill inside a blend.
pub struct BlendSkill {
    pub policy: Policy,
    /// Subgoal width (the skill's goal block).
    pub goal_dim: usize,
    /// Subgoal clamp.
    pub low: f32,
    pub high: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weighting {
    /// One weight per skill and joint (SkillBlender).
    PerJoint,
    /// One weight per skill, broadcast to every joint (the paper's "scalar weights" ablation).
    Scalar,
}

pub struct Blender {
    pub skills: Vec<BlendSkill>,
    /// Width of the task's own goal block, dropped from the task observation.
    pub task_goal_dim: usize,
    pub weighting: Weighting,
    pub num_joints: usize,
    /// Joints whose targets the network sets itself, after the blend (the ExBody-style row).
    pub posture: Option<Posture>,
}

/// An ExBody-style upper body: after the blend, these joints take position targets from the
/// network's last values, offsets (rad) from the default posture clamped to [`low`, `high`], as
/// Puppeteer's high level commands its tracker. The skill underneath (a walking trained while the
/// env moved its torso and arms within those ranges) keeps the legs under whatever the arms do.
///
/// Why offsets from the default pose, not residuals around the current one: with the latter a
/// constant output is a constant joint velocity, and an untrained blender's arms ran into the
/// torso or the ground in 16 of 16 FarReach rollouts.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
pub struct Posture {
    pub joints: Vec<usize>,
    /// Per joint, the target's range as offsets (rad) from the default joint position.
    pub low: Vec<f32>,
    pub high: Vec<f32>,
    /// rad per action unit (the env's `action_scale`): a target q is the action (q − q₀) / scale.
    pub action_scale: f32,
}

/// Per-call outputs besides the actions (for logs): weights [batch × K × J], subgoals [batch × Σ goal].
pub struct BlendTrace<'a> {
    pub weights: &'a mut [f32],
    pub subgoals: &'a mut [f32],
}

impl Blender {
    pub fn subgoal_dim(&self) -> usize {
        self.skills.iter().map(|s| s.goal_dim).sum()
    }

    /// Width of the blender network's output.
    pub fn output_dim(&self) -> usize {
        let per_skill = match self.weighting {
            Weighting::PerJoint => self.num_joints,
            Weighting::Scalar => 1,
        };
        self.subgoal_dim() + self.skills.len() * per_skill + self.posture.as_ref().map_or(0, |p| p.joints.len())
    }

    /// Composes `batch` rows: `out` [batch × output_dim], `task_obs` [batch × task_obs_dim] →
    /// `actions` [batch × J], plus weights and clamped subgoals in `trace`.
    pub fn compose(&self, out: &[f32], task_obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        let (k, j, od) = (self.skills.len(), self.num_joints, self.output_dim());
        let task_dim = task_obs.len() / batch;
        let proprio = task_dim - self.task_goal_dim;
        let ng = self.subgoal_dim();
        let np = self.posture.as_ref().map_or(0, |p| p.joints.len());
        assert_eq!(out.len(), batch * od, "blender output size");
        assert_eq!(actions.len(), batch * j, "action buffer size");
        assert_eq!(trace.weights.len(), batch * k * j, "weight buffer size");
        assert_eq!(trace.subgoals.len(), batch * ng, "subgoal buffer size");

        // Weights: softmax over skills, per joint (or one logit per skill).
        for r in 0..batch {
            let logits = &out[r * od + ng..(r + 1) * od - np];
            for jj in 0..j {
                let logit = |i: usize| match self.weighting {
                    Weighting::PerJoint => logits[i * j + jj],
                    Weighting::Scalar => logits[i],
                };
                let max = (0..k).map(logit).fold(f32::NEG_INFINITY, f32::max);
                let mut sum = 0.0;
                for i in 0..k {
                    let e = (logit(i) - max).exp();
                    trace.weights[(r * k + i) * j + jj] = e;
                    sum += e;
                }
                for i in 0..k {
                    trace.weights[(r * k + i) * j + jj] /= sum;
                }
            }
        }
        actions.fill(0.0);
        let (mut obs_buf, mut act_buf) = SKILL_IO.take();
        let mut goal_at = 0;
        for (i, s) in self.skills.iter().enumerate() {
            let sd = s.policy.meta.obs_dim;
            let tail = sd - s.goal_dim;
            assert!(tail <= proprio, "skill {i} needs {tail} shared observations, the task has {proprio}");
            let obs = sized(&mut obs_buf, batch * sd);
            for r in 0..batch {
                let row = &mut obs[r * sd..(r + 1) * sd];
                for g in 0..s.goal_dim {
                    let v = out[r * od + goal_at + g].clamp(s.low, s.high);
                    row[g] = v;
                    trace.subgoals[r * ng + goal_at + g] = v;
                }
                row[s.goal_dim..].copy_from_slice(&task_obs[(r + 1) * task_dim - tail..(r + 1) * task_dim]);
            }
            let a = sized(&mut act_buf, batch * j);
            s.policy.act(obs, batch, a);
            for r in 0..batch {
                for jj in 0..j {
                    actions[r * j + jj] += trace.weights[(r * k + i) * j + jj] * a[r * j + jj];
                }
            }
            goal_at += s.goal_dim;
        }
        SKILL_IO.set((obs_buf, act_buf));
        if let Some(p) = &self.posture {
            for r in 0..batch {
                let offsets = &out[(r + 1) * od - np..(r + 1) * od];
                for (m, (&jj, &x)) in p.joints.iter().zip(offsets).enumerate() {
                    actions[r * j + jj] = x.clamp(p.low[m], p.high[m]) / p.action_scale;
                }
            }
        }
    }
}

impl Posture {
    /// The posture if it fits a blend over `num_joints` joints (`blend.posture` of a sidecar).
    pub fn checked(&self, num_joints: usize) -> Result<Posture, String> {
        let mut seen = vec![false; num_joints];
        for &j in &self.joints {
            if j >= num_joints || std::mem::replace(&mut seen[j], true) {
                return Err(format!("posture joint {j}: each must be one of the {num_joints} joints, once"));
            }
        }
        let n = self.joints.len();
        if self.low.len() != n || self.high.len() != n || self.low.iter().zip(&self.high).any(|(l, h)| l > h) {
            return Err(format!("posture: {n} joints need {n} ranges low ≤ high"));
        }
        if !(self.action_scale > 0.0) {
            return Err("posture action_scale must be positive".into());
        }
        Ok(self.clone())
    }
}

/// A task's exported blender: its network and the frozen skills it carries (docs/policy-format.md).
pub struct BlendedPolicy {
    pub net: Policy,
    pub blender: Blender,
    pub skill_names: Vec<String>,
    /// The episodes it runs in the mirror (`blend.mirror`), if any.
    pub mirror: Option<EpisodeMirror>,
    /// What it remembers of the episode, read by its network after the task observation (`blend.memory`).
    pub memory: Option<Memory>,
    /// The gate over one skill's subgoal candidates (`blend.gate`), if it has one.
    pub gate: Option<Gate>,
    /// Decisions every k control steps (`blend.hold` > 1), if so trained.
    pub hold: Option<Hold>,
    /// Width of the task observation (the network reads any memory after it).
    obs_dim: usize,
}

impl BlendedPolicy {
    pub fn load(dir: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let dir = dir.as_ref();
        let net = Policy::load(dir)?;
        let sidecar = |message: String| PolicyError::Sidecar { path: dir.join("policy.json"), message };
        let meta = net.meta.blend.clone().ok_or_else(|| sidecar("no `blend` section: not a blender policy".into()))?;
        let weighting = match meta.weighting.as_str() {
            "per_joint" => Weighting::PerJoint,
            "scalar" => Weighting::Scalar,
            w => return Err(sidecar(format!("unknown weighting `{w}`"))),
        };
        let mut skills = vec![];
        for s in &meta.skills {
            let policy = Policy::load(dir.join(&s.dir))?;
            if policy.meta.obs_dim < s.goal_dim || policy.meta.action_dim != meta.num_joints {
                return Err(sidecar(format!(
                    "skill {} does not fit the blend ({} inputs, {} actions)",
                    s.name, policy.meta.obs_dim, policy.meta.action_dim
                )));
            }
            skills.push(BlendSkill { policy, goal_dim: s.goal_dim, low: s.low, high: s.high });
        }
        let posture = meta.posture.as_ref().map(|p| p.checked(meta.num_joints)).transpose().map_err(sidecar)?;
        let blender =
            Blender { skills, task_goal_dim: meta.task_goal_dim, weighting, num_joints: meta.num_joints, posture };
        let gate = meta.gate.as_ref().map(|g| Gate::new(g, &meta.skills)).transpose().map_err(sidecar)?;
        let gate_dim = gate.as_ref().map_or(0, Gate::extra_dim);
        if blender.output_dim() + gate_dim != net.meta.action_dim {
            return Err(sidecar(format!(
                "the network gives {} values, the blend needs {}",
                net.meta.action_dim,
                blender.output_dim() + gate_dim
            )));
        }
        let task = || match EnvKind::from_name(&net.meta.env) {
            Some(EnvKind::Task(task)) => Ok(task),
            _ => Err(sidecar(format!("a mirror, memory or hold needs a task blender, not {}", net.meta.env))),
        };
        let memory = match &meta.memory {
            None => None,
            Some(m) => {
                Some(Memory::new(task()?, meta.task_goal_dim, m.horizon_s, net.meta.policy_dt).map_err(sidecar)?)
            }
        };
        let extra = memory.as_ref().map_or(0, Memory::dim);
        let obs_dim =
            net.meta.obs_dim.checked_sub(extra).ok_or_else(|| {
                sidecar(format!("the network reads {} values, fewer than its memory", net.meta.obs_dim))
            })?;
        if obs_dim < meta.task_goal_dim {
            return Err(sidecar(format!("the network reads {obs_dim} task observations, fewer than the task goal")));
        }
        let proprio = obs_dim - meta.task_goal_dim;
        if let Some(s) =
            blender.skills.iter().zip(&meta.skills).find(|(b, _)| b.policy.meta.obs_dim - b.goal_dim > proprio)
        {
            return Err(sidecar(format!("skill {} needs more shared observations than the task has", s.1.name)));
        }
        let mirror = match &meta.mirror {
            None => None,
            Some(name) => {
                let rule = MirrorRule::from_name(name).ok_or_else(|| sidecar(format!("unknown mirror `{name}`")))?;
                let mirror = EpisodeMirror::new(rule, task()?).map_err(sidecar)?;
                Some(mirror.for_skills(meta.skills.iter().map(|s| s.name.as_str())).map_err(sidecar)?)
            }
        };
        if mirror.is_some() || extra > 0 {
            let task_obs_dim = obs_layout(EnvKind::Task(task()?)).last().map_or(0, |(_, r)| r.end);
            if task_obs_dim != obs_dim {
                return Err(sidecar(format!(
                    "{} observes {task_obs_dim} values, the network reads {obs_dim} besides any memory",
                    net.meta.env
                )));
            }
        }
        let hold = match meta.hold {
            1 => None,
            k => Some(Hold::new(task()?, k).map_err(sidecar)?),
        };
        let skill_names = meta.skills.iter().map(|s| s.name.clone()).collect();
        Ok(Self { net, blender, skill_names, mirror, memory, gate, hold, obs_dim })
    }

    /// Width of the task observation it acts on.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Blended actions for `batch` task observations, with weights and subgoals in `trace`. With
    /// a mirror, one row per rollout, the same rollout in the same row at every call: the
    /// mirrored episodes' rows are mirrored on the way in, their actions and trace on the way out.
    pub fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        EpisodeMirror::act_in_world(self.mirror.as_ref(), actions, batch, trace, |a, t| {
            self.act_as_seen(obs, batch, a, t)
        });
    }

    /// As [`Self::act`], the actions, weights and subgoals left in the frame the blender saw (a
    /// mirrored episode's stay mirrored): for a skill trained inside the blend, in the mirror the
    /// blender runs (skillblender/in_task.py).
    pub fn act_as_seen(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: BlendTrace) {
        let (mut out, mut seen, mut input, mut gated) = (NET_OUT.take(), SEEN.take(), NET_IN.take(), GATED.take());
        let out_rows = sized(&mut out, batch * self.blender.output_dim());
        let seen_rows: &[f32] = match &self.mirror {
            None => obs,
            Some(mirror) => {
                let rows = sized(&mut seen, obs.len());
                mirror.observe(obs, batch, rows);
                rows
            }
        };
        let d = self.obs_dim;
        let width = d + self.memory.as_ref().map_or(0, Memory::dim);
        let net_in: &[f32] = if width == d {
            seen_rows
        } else {
            // [seen row | memory]
            let rows = sized(&mut input, batch * width);
            for r in 0..batch {
                rows[r * width..r * width + d].copy_from_slice(&seen_rows[r * d..(r + 1) * d]);
            }
            if let Some(memory) = &self.memory {
                memory.fill(obs, seen_rows, batch, rows, width, d);
            }
            rows
        };
        match &self.gate {
            None => self.net.act(net_in, batch, out_rows),
            Some(gate) => {
                let od = self.blender.output_dim();
                let raw = sized(&mut gated, batch * (od + gate.extra_dim()));
                self.net.act(net_in, batch, raw);
                gate.apply(raw, batch, od, out_rows);
            }
        }
        if let Some(hold) = &self.hold {
            hold.apply(obs, batch, out_rows);
        }
        self.blender.compose(out_rows, seen_rows, batch, actions, trace);
        NET_OUT.set(out);
        SEEN.set(seen);
        NET_IN.set(input);
        GATED.set(gated);
    }
}
