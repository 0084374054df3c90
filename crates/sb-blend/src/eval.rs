//! Rollouts of a frozen skill policy under the evaluation protocol of reference spec §5.1 and the
//! paper's metrics (§5.2 accuracy, §5.3 feasibility).

use sb_sim::envs::{Buffers, EnvConfig, EnvKind, Skill, VecEnv};
use sb_sim::{h1::NUM_JOINTS, RobotModel, SimError};

use crate::policy::Policy;

/// What to evaluate.
pub struct EvalSpec {
    pub skill: Skill,
    pub rollouts: usize,
    pub seed: u64,
    pub threads: Option<usize>,
    /// Walking: (vx, vy) held fixed with heading 0.
    pub command: Option<[f32; 2]>,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Metrics {
    pub skill: String,
    pub rollouts: usize,
    pub episode_s: f32,
    /// Skill accuracy, m (walking: m/s), lower is better.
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
    pub env_steps: usize,
    pub wall_s: f64,
}

/// What a logger sees of rollout 0 after each control step.
pub struct StepView<'a> {
    pub world: &'a sb_sim::World,
    pub step: usize,
    /// Time since the start of the rollouts, s (the world's own clock restarts at every reset).
    pub time: f64,
    /// False once rollout 0's episode has ended (its env then runs on, unevaluated).
    pub active: bool,
    pub reward: f32,
    /// dt-scaled reward terms, named as `Skill::rewards()`.
    pub terms: &'a [f32],
    pub reward_names: &'a [&'static str],
}

/// Per-step hook for loggers; an error stops the evaluation.
pub type Observer<'a> = dyn FnMut(&StepView) -> Result<(), String> + 'a;

pub fn evaluate(
    model: &RobotModel,
    policy: &Policy,
    spec: &EvalSpec,
    progress: &mut dyn FnMut(usize, usize),
    observer: &mut Observer,
) -> Result<Metrics, SimError> {
    let mut cfg = EnvConfig::evaluation();
    let skill = spec.skill;
    cfg.episode_s = if skill == Skill::Walking { 24.0 } else { 8.0 };
    if let Some([vx, vy]) = spec.command {
        cfg.commands.vx = (vx, vx);
        cfg.commands.vy = (vy, vy);
        cfg.commands.heading = (0.0, 0.0);
    }
    let n = spec.rollouts;
    let mut env = VecEnv::new(model, EnvKind::Skill(skill), &cfg, n, spec.seed, spec.threads)?;
    if policy.meta.obs_dim != env.num_obs() || policy.meta.action_dim != NUM_JOINTS {
        return Err(SimError::Config(format!(
            "policy `{}` takes {} observations and gives {} actions; {} has {} and {}",
            policy.meta.env,
            policy.meta.obs_dim,
            policy.meta.action_dim,
            skill.name(),
            env.num_obs(),
            NUM_JOINTS
        )));
    }
    let (no, np, nt) = (env.num_obs(), env.num_privileged_obs(), skill.rewards().len());
    let (mut obs, mut pr) = (vec![0.0; n * no], vec![0.0; n * np]);
    let (mut rew, mut done, mut to, mut terms) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n * nt]);
    let mut actions = vec![0.0; n * NUM_JOINTS];
    let steps = env.max_episode_steps() as usize;
    let period = (skill.goal_period_s() / cfg.sim.policy_dt()).round() as u32;
    let c = skill.goal_dim();
    let one_second = (1.0 / cfg.sim.policy_dt()).round() as usize;
    let names = env.reward_names();
    let mut active = vec![true; n];
    let (mut acc, mut sums, mut count) = (Vec::<f64>::new(), [0.0f64; 5], 0usize);
    let mut falls = 0;
    let start = std::time::Instant::now();
    {
        let mut b = Buffers { obs: &mut obs, privileged: &mut pr, rewards: &mut rew, dones: &mut done, time_outs: &mut to, terms: &mut terms };
        env.reset(&mut b)?;
    }
    for t in 0..steps {
        let goals = env.goals();
        policy.act(&obs, n, &mut actions);
        {
            let mut b = Buffers { obs: &mut obs, privileged: &mut pr, rewards: &mut rew, dones: &mut done, time_outs: &mut to, terms: &mut terms };
            env.step(&actions, &mut b)?;
        }
        let view = StepView {
            world: env.envs()[0].world(),
            step: t,
            time: (t + 1) as f64 * cfg.sim.policy_dt() as f64,
            active: active[0] && done[0] == 0.0,
            reward: rew[0],
            terms: &terms[..nt],
            reward_names: &names,
        };
        observer(&view).map_err(SimError::Config)?;
        for i in 0..n {
            if !active[i] {
                continue;
            }
            if done[i] > 0.0 {
                active[i] = false;
                if to[i] == 0.0 {
                    falls += 1;
                }
                continue;
            }
            let e = &env.envs()[i];
            let w = e.world();
            let base = w.base();
            let j = w.joints();
            sums[0] += base.rpy[0].abs() as f64;
            sums[1] += base.rpy[1].abs() as f64;
            sums[2] += base.position.z as f64;
            sums[3] += j.qd.iter().map(|v| v.abs() as f64).sum::<f64>() / NUM_JOINTS as f64;
            sums[4] += j.tau.iter().map(|v| v.abs() as f64).sum::<f64>() / NUM_JOINTS as f64;
            count += 1;
            let g = &goals[i * c..(i + 1) * c];
            match skill {
                Skill::Walking => {
                    if t >= one_second {
                        acc.push((base.linvel_body.x - g[0]).abs() as f64);
                    }
                }
                _ if e.episode_len() % period == 0 => {
                    let err = switch_error(skill, w, base.position.z, g)?;
                    acc.push(err);
                }
                _ => {}
            }
        }
        progress(t + 1, steps);
    }
    let mean = |v: f64| if count > 0 { v / count as f64 } else { f64::NAN };
    let m = acc.iter().sum::<f64>() / acc.len().max(1) as f64;
    let sd = (acc.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / acc.len().max(1) as f64).sqrt();
    Ok(Metrics {
        skill: skill.name().into(),
        rollouts: n,
        episode_s: cfg.episode_s,
        accuracy: if acc.is_empty() { f64::NAN } else { m },
        accuracy_std: sd,
        accuracy_metric: match skill {
            Skill::Walking => "mean |vx − cmd| (m/s) after the first second".into(),
            Skill::Reaching => "mean per-axis wrist error at target switches (m)".into(),
            Skill::Squatting => "|z_root − z*| at target switches (m)".into(),
            Skill::Stepping => "mean per-axis foot xy error at target switches (m)".into(),
        },
        accuracy_samples: acc.len(),
        base_roll: mean(sums[0]),
        base_pitch: mean(sums[1]),
        root_height: mean(sums[2]),
        dof_vel: mean(sums[3]),
        dof_torque: mean(sums[4]),
        dof_energy: mean(sums[3]) * mean(sums[4]),
        falls,
        env_steps: n * steps,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Error against the previous target at a goal switch (spec §5.2).
fn switch_error(skill: Skill, w: &sb_sim::World, z: f32, g: &[f32]) -> Result<f64, SimError> {
    let pos = |name: &str| w.link_pose(name).map(|p| p.translation);
    Ok(match skill {
        Skill::Reaching => {
            let (l, r) = (pos("left_wrist_link")?, pos("right_wrist_link")?);
            let p = [l.x, l.y, l.z, r.x, r.y, r.z];
            p.iter().zip(g).map(|(a, b)| (a - b).abs() as f64).sum::<f64>() / 6.0
        }
        Skill::Squatting => (z - g[0]).abs() as f64,
        Skill::Stepping => {
            let (l, r) = (pos("left_ankle_link")?, pos("right_ankle_link")?);
            let p = [l.x, l.y, r.x, r.y];
            p.iter().zip(g).map(|(a, b)| (a - b).abs() as f64).sum::<f64>() / 4.0
        }
        Skill::Walking => unreachable!("walking accuracy is a velocity error"),
    })
}
