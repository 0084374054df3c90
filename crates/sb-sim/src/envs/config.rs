//! Settings of a skill env, with the official values as defaults (docs/reference.md §1.3–§1.7, §2) and
//! named overrides for bindings and evaluation.

use crate::config::SimConfig;
use crate::error::{Result, SimError};

use super::goals::{self, CommandRanges};
use super::kind::EnvKind;
use super::skills::Skill;

/// Largest `init_q_noise` accepted, rad: already past the H1's narrowest joint ranges (hip roll
/// ±0.43 rad); far larger offsets start the robot folded through its limits and the first steps
/// give NaN observations (1e6 did).
pub const MAX_INIT_Q_NOISE: f32 = 0.5;

#[derive(Clone, Debug, PartialEq)]
pub struct EnvConfig {
    pub sim: SimConfig,
    pub episode_s: f32,
    /// Per-step total reward clipped at ≥ 0.
    pub only_positive_rewards: bool,
    pub obs_clip: f32,
    pub action_clip: f32,
    /// Gaussian observation noise (σ in observation units), actor only.
    pub obs_noise: bool,
    pub noise_q: f32,
    pub noise_qd: f32,
    pub noise_ang_vel: f32,
    pub noise_euler: f32,
    /// Per-env robot friction at creation, U[lo, hi].
    pub friction_range: Option<(f32, f32)>,
    /// Added pelvis mass at creation, U[lo, hi] kg.
    pub added_mass_range: Option<(f32, f32)>,
    /// Base velocity overwritten every interval (None: no pushes).
    pub push_interval_s: Option<f32>,
    pub push_lin_vel: f32,
    pub push_ang_vel: f32,
    /// a ← (1−u)·a + u·a_prev with u ~ U(0, 1) per step (docs/reference.md §1.3).
    pub action_delay: bool,
    /// a ← a + σ·N(0,1)·a.
    pub action_noise: f32,
    /// Initial joint angles = default + U(−x, x).
    pub init_q_noise: f32,
    /// Initial base yaw U(−x, x), rad; sampled goals are placed in the spawn heading's frame.
    /// Walking and reaching start at any heading (π): both observe the absolute yaw, and a
    /// skill composed in a task meets every heading once the robot has turned, so they must learn
    /// not to depend on it (the official spawns at yaw 0). The other envs start at 0.
    pub init_yaw_max: f32,
    /// Spawn height above standing, m (the official robot drops 2 cm onto the floor).
    pub spawn_drop: f32,
    /// Share of episodes that start with the torso and arms in a random reaching-like posture
    /// (`UPPER_BODY_RANGES`) instead of the default one. **Deviation:** walking (0.5) must take
    /// over from another skill, e.g. reaching, whose arm postures it has otherwise never seen
    /// (docs/deviations.md); 0 for the other envs.
    pub init_upper_body_prob: f32,
    /// Share of episodes that start as the walking skill hands over to another: legs in a
    /// walking stance (`HANDOVER_LEG_RANGES`) and the base still moving (`HANDOVER_BASE_SPEED`).
    /// **Deviation:** reaching (0.5) takes over from walking in the tasks, from postures and
    /// velocities it has otherwise never seen (docs/deviations.md); 0 for the other envs.
    pub init_walking_prob: f32,
    /// Share of episodes whose torso and arms the env drives instead of the policy: joint targets
    /// that glide between random reaching-like postures (`UPPER_BODY_RANGES`), one move every
    /// `ARM_MOVE_S`, while the policy's own torso and arm actions are ignored; such an episode ends
    /// on contacts with the ground or objects only, not on the self-contacts the moved arms make.
    /// **Deviation:** in
    /// the tasks walking must keep its balance while reaching moves the arms (per-joint blending:
    /// legs on walking, arms on reaching); a walking policy that never felt its arms move ended
    /// 35 of 60 BoxPush rollouts early within 2.5 s that way (docs/scripted-blenders.md). 0 by default.
    pub arm_motion_prob: f32,
    /// Reaching: share of episodes with BoxPush's table and cube in front of the robot (its
    /// hands' targets then drawn from the cube band half the time), so that reaching learns to
    /// keep its forearms off the table and to hold a target against a cube it pushes.
    /// **Deviation** (docs/deviations.md); 0 elsewhere, where the table and cube are not built.
    pub reach_scene_prob: f32,
    /// Reaching: share of each hand's targets that come with a load, a constant force on the
    /// wrist's link against the way to the target (from where the wrist is when the target
    /// changes), of U[0, `wrist_load_n`] newtons. A hand that pushes a cube meets such a force,
    /// and a reaching trained on free air pushed worse the more it trained; the fork trained with
    /// a load pushed no better (docs/scripted-blenders.md). 0 by default.
    pub wrist_load_prob: f32,
    pub wrist_load_n: f32,
    /// Privileged (critic) frames stacked.
    pub critic_frames: usize,
    /// Adds the time left on the current goal (s / 5) to each privileged frame: a critic that
    /// knows when the next target comes can expect the reward's drop at the switch. Off by
    /// default (the official critic has no such input).
    pub critic_goal_clock: bool,
    pub commands: CommandRanges,
    /// Overrides the env's goal period, s: each goal lasts U[lo, hi] (evaluation: FarReach
    /// switches every 5 s).
    pub goal_period_s: Option<(f32, f32)>,
    /// Reward scales replacing the env's own (`reward_scale.<term>` overrides), checked against
    /// the env's terms when it is built.
    pub reward_scales: Vec<(String, f32)>,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            sim: SimConfig::default(),
            episode_s: 24.0,
            only_positive_rewards: true,
            obs_clip: 18.0,
            action_clip: 18.0,
            obs_noise: true,
            noise_q: 0.03,
            noise_qd: 0.015,
            noise_ang_vel: 0.06,
            noise_euler: 0.018,
            friction_range: Some((0.1, 2.0)),
            added_mass_range: Some((-5.0, 5.0)),
            push_interval_s: Some(4.0),
            push_lin_vel: 0.2,
            push_ang_vel: 0.4,
            action_delay: true,
            action_noise: 0.02,
            init_q_noise: 0.1,
            init_yaw_max: 0.0,
            spawn_drop: 0.02,
            init_upper_body_prob: 0.0,
            init_walking_prob: 0.0,
            arm_motion_prob: 0.0,
            reach_scene_prob: 0.0,
            wrist_load_prob: 0.0,
            wrist_load_n: 10.0,
            critic_frames: 3,
            critic_goal_clock: false,
            // Official: vx [−1, 2] shrunk to [−1, 1] by its curriculum (quirk 6), vy [−1, 1],
            // heading ±π. Ours: the range the tasks command, in yaw-rate mode (the blender and any
            // caller command ωz directly), with an explicit share of standing (docs/deviations.md).
            commands: CommandRanges {
                vx: (-0.5, 1.5),
                vy: (-0.5, 0.5),
                yaw_rate: (-1.0, 1.0),
                heading: None,
                stand_prob: 0.15,
                edge_prob: 0.0,
                reach_table_prob: 0.0,
                reach_table_x_max: goals::REACH_TABLE_X.1,
                reach_table_lean: goals::REACH_LEAN,
                reach_table_y_across: -goals::REACH_Y_OUTWARD.0,
            },
            goal_period_s: None,
            reward_scales: Vec::new(),
        }
    }
}

impl EnvConfig {
    /// Training defaults of one env (its episode length).
    pub fn for_env(kind: EnvKind) -> Self {
        let any_heading = matches!(kind, EnvKind::Skill(Skill::Walking | Skill::Reaching));
        let init_yaw_max = if any_heading { std::f32::consts::PI } else { 0.0 };
        let init_upper_body_prob = if kind == EnvKind::Skill(Skill::Walking) { 0.5 } else { 0.0 };
        let init_walking_prob = if kind == EnvKind::Skill(Skill::Reaching) { 0.5 } else { 0.0 };
        Self { episode_s: kind.episode_s(), init_yaw_max, init_upper_body_prob, init_walking_prob, ..Self::default() }
    }

    /// Names accepted by [`EnvConfig::set`].
    pub const KEYS: [&'static str; 32] = [
        "episode_s",
        "only_positive_rewards",
        "obs_noise",
        "friction_randomization",
        "mass_randomization",
        "push_interval_s",
        "action_delay",
        "action_noise",
        "init_q_noise",
        "init_yaw_max",
        "init_upper_body_prob",
        "init_walking_prob",
        "arm_motion_prob",
        "vx_min",
        "vx_max",
        "vy_max",
        "vy_min",
        "yaw_rate_max",
        "heading_max",
        "stand_prob",
        "edge_prob",
        "reach_table_prob",
        "reach_table_x_max",
        "reach_table_lean",
        "reach_table_y_across",
        "reach_scene_prob",
        "wrist_load_prob",
        "wrist_load_n",
        "goal_period_s",
        "goal_period_max_s",
        "implicit_coriolis",
        "critic_goal_clock",
    ];

    /// Overrides one setting by name (booleans as 0/1), or a reward term's scale as
    /// `reward_scale.<term>` (the term name is checked when the env is built). Unknown names are
    /// an error.
    pub fn set(&mut self, key: &str, value: f64) -> Result<()> {
        let v = value as f32;
        let on = value != 0.0;
        let term = key.strip_prefix("reward_scale.");
        // The name first: `kp=nan` is an unknown setting, not a setting that must be finite.
        if term.is_none() && !Self::KEYS.contains(&key) {
            return Err(SimError::Config(format!(
                "unknown override `{key}` (known: {}, reward_scale.<term>)",
                Self::KEYS.join(", ")
            )));
        }
        if !v.is_finite() {
            return Err(SimError::Config(format!("override `{key}` must be finite")));
        }
        if let Some(term) = term {
            self.reward_scales.retain(|(t, _)| t != term);
            self.reward_scales.push((term.to_string(), v));
            return Ok(());
        }
        match key {
            "episode_s" if v > 0.0 => self.episode_s = v,
            "only_positive_rewards" => self.only_positive_rewards = on,
            "obs_noise" => self.obs_noise = on,
            "friction_randomization" => self.friction_range = on.then_some((0.1, 2.0)),
            "mass_randomization" => self.added_mass_range = on.then_some((-5.0, 5.0)),
            "push_interval_s" => self.push_interval_s = (v > 0.0).then_some(v),
            "action_delay" => self.action_delay = on,
            "action_noise" if v >= 0.0 => self.action_noise = v,
            "init_q_noise" if (0.0..=MAX_INIT_Q_NOISE).contains(&v) => self.init_q_noise = v,
            "init_yaw_max" if (0.0..=std::f32::consts::PI).contains(&v) => self.init_yaw_max = v,
            "init_upper_body_prob" if (0.0..=1.0).contains(&v) => self.init_upper_body_prob = v,
            "init_walking_prob" if (0.0..=1.0).contains(&v) => self.init_walking_prob = v,
            "arm_motion_prob" if (0.0..=1.0).contains(&v) => self.arm_motion_prob = v,
            "implicit_coriolis" => self.sim.implicit_coriolis = on,
            "critic_goal_clock" => self.critic_goal_clock = on,
            "vx_min" => self.commands.vx.0 = v,
            "vx_max" => self.commands.vx.1 = v,
            "vy_min" => self.commands.vy.0 = v,
            "vy_max" => self.commands.vy.1 = v,
            "yaw_rate_max" if v >= 0.0 => self.commands.yaw_rate = (-v, v),
            // Switches to heading mode (the official command): ωz steers to a heading in ±v.
            "heading_max" if v >= 0.0 => self.commands.heading = Some((-v, v)),
            "stand_prob" if (0.0..=1.0).contains(&v) => self.commands.stand_prob = v,
            "edge_prob" if (0.0..=1.0).contains(&v) => self.commands.edge_prob = v,
            "reach_table_prob" if (0.0..=1.0).contains(&v) => self.commands.reach_table_prob = v,
            "reach_table_x_max" if (goals::REACH_TABLE_X.0..=0.6).contains(&v) => self.commands.reach_table_x_max = v,
            "reach_table_lean" if (0.0..=0.4).contains(&v) => self.commands.reach_table_lean = v,
            "reach_table_y_across" if (0.0..=0.6).contains(&v) => self.commands.reach_table_y_across = v,
            "reach_scene_prob" if (0.0..=1.0).contains(&v) => self.reach_scene_prob = v,
            "wrist_load_prob" if (0.0..=1.0).contains(&v) => self.wrist_load_prob = v,
            "wrist_load_n" if (0.0..=50.0).contains(&v) => self.wrist_load_n = v,
            "goal_period_s" if v > 0.0 => {
                let hi = self.goal_period_s.map_or(v, |(_, hi)| hi.max(v));
                self.goal_period_s = Some((v, hi))
            }
            "goal_period_max_s" if v > 0.0 => {
                let lo = self.goal_period_s.map_or(v, |(lo, _)| lo);
                self.goal_period_s = Some((lo, v))
            }
            "init_q_noise" => {
                return Err(SimError::Config(format!(
                    "override `init_q_noise` = {value} is out of range [0, {MAX_INIT_Q_NOISE}] rad"
                )))
            }
            _ => return Err(SimError::Config(format!("override `{key}` = {value} is out of range"))),
        }
        Ok(())
    }

    /// Applies a set of overrides as a whole: in the order of [`EnvConfig::KEYS`] (a range's low
    /// end before its high end), reward scales last, whatever order they come in, then
    /// [`EnvConfig::validate`]. So `goal_period_s=3, goal_period_max_s=2` is refused every time,
    /// not in some orders only.
    pub fn apply<'a>(&mut self, overrides: impl IntoIterator<Item = (&'a str, f64)>) -> Result<()> {
        let mut all: Vec<(&str, f64)> = overrides.into_iter().collect();
        let rank = |k: &str| Self::KEYS.iter().position(|n| *n == k).unwrap_or(Self::KEYS.len());
        all.sort_by(|a, b| rank(a.0).cmp(&rank(b.0)).then(a.0.cmp(b.0)));
        for (k, v) in all {
            self.set(k, v)?;
        }
        self.validate()
    }

    /// Checks the settings as a whole (after every override is applied, so their order does
    /// not matter).
    pub fn validate(&self) -> Result<()> {
        let c = &self.commands;
        if c.vx.0 > c.vx.1 {
            return Err(SimError::Config(format!("vx_min ({}) must be ≤ vx_max ({})", c.vx.0, c.vx.1)));
        }
        if c.vy.0 > c.vy.1 {
            return Err(SimError::Config(format!("vy_min ({}) must be ≤ vy_max ({})", c.vy.0, c.vy.1)));
        }
        if let Some((lo, hi)) = self.goal_period_s {
            if lo > hi {
                return Err(SimError::Config(format!("goal_period_s ({lo}) must be ≤ goal_period_max_s ({hi})")));
            }
        }
        Ok(())
    }

    /// Evaluation protocol of docs/reference.md §5.1: no observation noise, no friction randomisation, no
    /// pushes; the action delay, action noise and base-mass randomisation stay on.
    pub fn evaluation() -> Self {
        Self { obs_noise: false, friction_range: None, push_interval_s: None, ..Self::default() }
    }

    pub fn max_episode_steps(&self) -> u32 {
        (self.episode_s / self.sim.policy_dt()).round() as u32
    }
}
