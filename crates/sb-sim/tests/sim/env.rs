//! `Env` and `VecEnv` themselves: buffer contracts, determinism per seed and across thread
//! counts, caller-held goals, autoreset, hand-over starts, termination causes, and bad input as
//! errors.

use sb_sim::envs::env::{HANDOVER_BASE_SPEED, HANDOVER_LEG_RANGES};
use sb_sim::envs::{EnvConfig, EnvKind, OwnedBuffers, Skill, VecEnv};
use sb_sim::{h1::NUM_JOINTS, SimError};

use crate::common::{model, XorShift};

fn vec_env(kind: EnvKind, cfg: &EnvConfig, n: usize, seed: u64, threads: usize) -> VecEnv {
    VecEnv::new(&model(), kind, cfg, n, seed, Some(threads)).expect("env builds")
}

/// Small random actions (a policy's typical range), the same stream for every caller.
fn actions(rng: &mut XorShift, n: usize) -> Vec<f32> {
    (0..n * NUM_JOINTS).map(|_| 0.25 * rng.unit()).collect()
}

/// Every buffer of `steps` steps, concatenated, for a comparison bit for bit.
fn rollout(kind: EnvKind, seed: u64, threads: usize, steps: usize) -> Vec<u32> {
    let cfg = EnvConfig::for_env(kind);
    let mut env = vec_env(kind, &cfg, 4, seed, threads);
    let mut b = OwnedBuffers::for_env(&env);
    env.reset(&mut b.view()).unwrap();
    let mut rng = XorShift::new(7);
    let mut out = vec![];
    for _ in 0..steps {
        env.step(&actions(&mut rng, 4), &mut b.view()).unwrap();
        for buf in [&b.obs, &b.privileged, &b.rewards, &b.dones, &b.terms] {
            out.extend(buf.iter().map(|x| x.to_bits()));
        }
    }
    out
}

#[test]
fn every_env_fills_its_buffers_with_finite_values() {
    for kind in EnvKind::all() {
        let cfg = EnvConfig::for_env(kind);
        let mut env = vec_env(kind, &cfg, 2, 0, 1);
        let mut b = OwnedBuffers::for_env(&env);
        assert_eq!(b.obs.len(), 2 * env.num_obs());
        assert_eq!(env.obs_layout().last().unwrap().1.end, env.num_obs(), "{}: layout covers obs", kind.name());
        assert_eq!(b.terms.len(), 2 * env.reward_names().len());
        b.obs.fill(f32::NAN);
        env.reset(&mut b.view()).unwrap();
        let mut rng = XorShift::new(1);
        for _ in 0..5 {
            env.step(&actions(&mut rng, 2), &mut b.view()).unwrap();
        }
        for (what, buf) in
            [("obs", &b.obs), ("privileged", &b.privileged), ("rewards", &b.rewards), ("terms", &b.terms)]
        {
            assert!(buf.iter().all(|x| x.is_finite()), "{}: non-finite {what}", kind.name());
        }
    }
}

#[test]
fn same_seed_same_rollout_whatever_the_thread_count() {
    for kind in [EnvKind::Skill(Skill::Walking), EnvKind::from_name("box_push").unwrap()] {
        let one = rollout(kind, 3, 1, 30);
        assert_eq!(one, rollout(kind, 3, 2, 30), "{}: 1 vs 2 threads", kind.name());
        assert_ne!(one, rollout(kind, 4, 1, 30), "{}: another seed, another rollout", kind.name());
    }
}

#[test]
fn held_goals_survive_goal_switches_and_resets_until_released() {
    let kind = EnvKind::Skill(Skill::Walking);
    let cfg = EnvConfig { goal_period_s: Some((0.1, 0.1)), episode_s: 0.5, ..EnvConfig::for_env(kind) };
    let mut env = vec_env(kind, &cfg, 2, 0, 1);
    let mut b = OwnedBuffers::for_env(&env);
    env.reset(&mut b.view()).unwrap();
    let held = [0.5, -0.25, 0.75, 0.0, 0.0, 0.0];
    env.set_goals(&held).unwrap();
    let zero = vec![0.0; 2 * NUM_JOINTS];
    for _ in 0..40 {
        // 0.8 s: eight goal periods and at least one episode end (0.5 s).
        env.step(&zero, &mut b.view()).unwrap();
        assert_eq!(env.goals(), held);
    }
    env.release_goals();
    for _ in 0..10 {
        env.step(&zero, &mut b.view()).unwrap();
    }
    assert_ne!(env.goals(), held, "released goals are sampled again");
    // Wrong length, and a task (its goal comes from the task): errors, nothing held.
    assert!(matches!(env.set_goals(&[0.0; 5]), Err(SimError::Length { .. })));
    let task = EnvKind::from_name("far_reach").unwrap();
    let mut t = vec_env(task, &EnvConfig::for_env(task), 1, 0, 1);
    assert!(t.set_goals(&[0.0; 6]).is_err());
}

#[test]
fn an_ended_episode_reports_its_final_observation_and_restarts() {
    let kind = EnvKind::Skill(Skill::Reaching);
    let cfg = EnvConfig { episode_s: 0.2, ..EnvConfig::for_env(kind) }; // 10 steps
    let mut env = vec_env(kind, &cfg, 1, 0, 1);
    let mut b = OwnedBuffers::for_env(&env);
    env.reset(&mut b.view()).unwrap();
    let zero = vec![0.0; NUM_JOINTS];
    for step in 1..=10 {
        env.step(&zero, &mut b.view()).unwrap();
        assert_eq!(b.time_outs[0] == 1.0, step == 10, "time-out exactly at the episode's end (step {step})");
    }
    assert_eq!(b.dones[0], 1.0);
    assert_eq!(env.episode_lengths(), vec![0], "the next episode has begun");
    assert_ne!(env.final_obs(), &b.obs[..], "obs is the new episode's first observation");
}

#[test]
fn no_episode_ends_before_it_starts() {
    // Every env, many seeds: no start state is one that its own termination rule ends at the
    // first step of zero actions. Walking's random upper-body postures used to (an arm in, or
    // swinging through, the torso or a hip: 84 of 1,024 with every start drawn so).
    for kind in EnvKind::all() {
        let mut cfg = EnvConfig::for_env(kind);
        if kind == EnvKind::Skill(Skill::Walking) {
            cfg.init_upper_body_prob = 1.0;
        }
        for seed in [1, 7, 11] {
            let n = 256;
            let mut env = vec_env(kind, &cfg, n, seed, 2);
            let mut b = OwnedBuffers::for_env(&env);
            env.reset(&mut b.view()).unwrap();
            env.step(&vec![0.0; n * NUM_JOINTS], &mut b.view()).unwrap();
            let ended = b.dones.iter().filter(|&&d| d == 1.0).count();
            assert_eq!(ended, 0, "{} seed {seed}: {ended} of {n} episodes ended at their first step", kind.name());
        }
    }
    // The postures are still drawn at random, not replaced by the default one.
    let kind = EnvKind::Skill(Skill::Walking);
    let cfg = EnvConfig { init_upper_body_prob: 1.0, ..EnvConfig::for_env(kind) };
    let env = vec_env(kind, &cfg, 256, 7, 2);
    let default_elbow = sb_sim::h1::DEFAULT_Q[14];
    let drawn = env.envs().iter().filter(|e| (e.world().joints().q[14] - default_elbow).abs() > 1e-3).count();
    assert!(drawn > 240, "{drawn} of 256 upper bodies drawn at random");
}

#[test]
fn reaching_starts_half_its_episodes_as_walking_hands_over() {
    let kind = EnvKind::Skill(Skill::Reaching);
    let cfg = EnvConfig { init_q_noise: 0.0, ..EnvConfig::for_env(kind) };
    assert_eq!(cfg.init_walking_prob, 0.5);
    let env = vec_env(kind, &cfg, 64, 5, 2);
    let default_q = sb_sim::h1::DEFAULT_Q;
    let mut handed_over = 0;
    for e in env.envs() {
        let q = e.world().joints().q;
        let base = e.world().base();
        let moved = (0..10).any(|k| (q[k] - default_q[k]).abs() > 1e-4);
        let speed = (base.linvel_world.x.powi(2) + base.linvel_world.y.powi(2)).sqrt();
        if moved {
            handed_over += 1;
            for &(k, lo, hi) in HANDOVER_LEG_RANGES {
                let off = q[k] - default_q[k];
                assert!(off >= lo - 1e-4 && off <= hi + 1e-4, "joint {k}: offset {off} outside [{lo}, {hi}]");
            }
            assert!(speed <= HANDOVER_BASE_SPEED + 1e-3, "base speed {speed}");
        } else {
            assert!(speed < 1e-5, "a standing start at rest: {speed} m/s");
        }
        assert!((10..NUM_JOINTS).all(|k| (q[k] - default_q[k]).abs() < 1e-4), "upper body untouched");
    }
    assert!((20..=44).contains(&handed_over), "{handed_over} of 64 hand-over starts");
}

#[test]
fn bad_buffers_and_actions_are_errors_that_step_nothing() {
    let kind = EnvKind::Skill(Skill::Walking);
    let mut env = vec_env(kind, &EnvConfig::for_env(kind), 2, 0, 1);
    let mut b = OwnedBuffers::for_env(&env);
    env.reset(&mut b.view()).unwrap();
    let before = env.episode_lengths();
    assert!(matches!(env.step(&[0.0; 3], &mut b.view()), Err(SimError::Length { .. })));
    let mut nan = vec![0.0; 2 * NUM_JOINTS];
    nan[NUM_JOINTS + 3] = f32::NAN;
    match env.step(&nan, &mut b.view()) {
        Err(SimError::NonFiniteAction { env: 1, joint: 3, .. }) => {}
        other => panic!("expected a non-finite-action error for env 1, joint 3: {other:?}"),
    }
    let mut short = OwnedBuffers::for_env(&env);
    short.obs.pop();
    assert!(env.step(&[0.0; 2 * NUM_JOINTS], &mut short.view()).is_err());
    assert_eq!(env.episode_lengths(), before, "nothing was stepped");
    assert!(VecEnv::new(&model(), kind, &EnvConfig::for_env(kind), 0, 0, Some(1)).is_err());
}

#[test]
fn button_press_rewards_the_left_hand_at_the_button_and_the_right_arm_at_rest() {
    let kind = EnvKind::from_name("button_press").unwrap();
    let cfg = EnvConfig::evaluation(); // no observation noise: the goal block is exact
    let mut env = vec_env(kind, &cfg, 3, 5, 1);
    assert_eq!(env.reward_names(), ["wrist_button_distance", "right_arm_default", "wrist_button_multiscale", "alive"]);
    let mut b = OwnedBuffers::for_env(&env);
    env.reset(&mut b.view()).unwrap();
    let mut a = vec![0.0; 3 * NUM_JOINTS];
    for k in 0..3 {
        a[k * NUM_JOINTS + 15] = 2.0; // right shoulder pitch away from its default in env 1 and 2
        a[k * NUM_JOINTS + 15] *= (k > 0) as u8 as f32;
    }
    for _ in 0..10 {
        env.step(&a, &mut b.view()).unwrap();
    }
    let (no, dt, nt) = (env.num_obs(), 0.02, env.reward_names().len());
    for k in 0..3 {
        let (obs, terms) = (&b.obs[k * no..k * no + 3], &b.terms[nt * k..nt * (k + 1)]);
        let mean = obs.iter().map(|d| d.abs()).sum::<f32>() / 3.0;
        let expected = 5.0 * dt * (-4.0 * mean).exp();
        assert!((terms[0] - expected).abs() < 1e-5, "env {k}: wrist term {} vs {expected}", terms[0]);
        // The multi-scale term: the mean of exp(−e/σ) over σ = 0.25, 0.05, 0.01 m; alive: 1 per second.
        let multiscale = [0.25f32, 0.05, 0.01].iter().map(|s| (-mean / s).exp()).sum::<f32>() / 3.0;
        assert!((terms[2] - 5.0 * dt * multiscale).abs() < 1e-5, "env {k}: multi-scale term {}", terms[2]);
        assert!((terms[3] - dt).abs() < 1e-7, "env {k}: alive term {}", terms[3]);
        let arm = terms[1] / (0.5 * dt);
        if k == 0 {
            assert!(arm > 0.9, "right arm at rest scores {arm}"); // PD sag under gravity: ~0.02 rad
        } else {
            // One joint of four 0.5 rad off (action 2 × scale 0.25): exp(−4 · 0.125) = 0.61, less sag.
            assert!(arm < 0.65, "right arm raised scores {arm}");
        }
    }
}

/// Steps one env with a constant action until its episode ends early; the step count.
fn steps_until_terminated(env: &mut VecEnv, action: &[f32; NUM_JOINTS], max_steps: usize) -> Option<usize> {
    let mut b = OwnedBuffers::for_env(env);
    env.reset(&mut b.view()).unwrap();
    for step in 1..=max_steps {
        env.step(action, &mut b.view()).unwrap();
        if b.dones[0] == 1.0 && b.time_outs[0] == 0.0 {
            return Some(step);
        }
    }
    None
}

#[test]
fn a_termination_names_the_link_what_it_touched_and_the_root_height() {
    let kind = EnvKind::Skill(Skill::Walking);
    let mut env = vec_env(kind, &EnvConfig::for_env(kind), 1, 0, 1);
    assert!(env.envs()[0].last_termination().is_none(), "nothing has ended yet");
    // Knees and hips folded hard: the robot collapses onto the ground.
    let mut collapse = [0.0; NUM_JOINTS];
    for k in [2, 7] {
        collapse[k] = -6.0;
    }
    for k in [3, 8] {
        collapse[k] = 8.0;
    }
    let steps = steps_until_terminated(&mut env, &collapse, 300).expect("a folded robot falls");
    let t = env.envs()[0].last_termination().expect("a termination is recorded").clone();
    assert!(kind.terminate_on().iter().any(|p| t.link.contains(p)), "{t:?}");
    assert!(t.touching.iter().any(|p| p == "ground") && !t.self_contact, "{t:?}");
    assert!(t.base_height < 0.7, "fallen: {t:?} after {steps} steps");
    assert_eq!(t.label(), format!("{}↔ground", t.link));
}

#[test]
fn arms_pressed_into_the_torso_end_the_episode_as_self_contact() {
    // The official termination counts any contact on a `terminate_on` link, the robot's own included.
    let kind = EnvKind::Skill(Skill::Reaching);
    let mut env = vec_env(kind, &EnvConfig::for_env(kind), 1, 0, 1);
    let mut adduct = [0.0; NUM_JOINTS];
    (adduct[12], adduct[16]) = (-4.0, 4.0); // both shoulder rolls towards the midline
    steps_until_terminated(&mut env, &adduct, 100).expect("arms swung into the body end the episode");
    let t = env.envs()[0].last_termination().unwrap();
    assert!(t.self_contact && t.link == "torso_link", "{t:?}");
    assert!(t.touching.iter().all(|p| p.contains("shoulder") || p.contains("elbow")), "{t:?}");
    assert!(t.base_height > 0.9, "still standing: {t:?}");
}

#[test]
fn the_critic_goal_clock_counts_down_to_each_goal_switch() {
    let kind = EnvKind::Skill(Skill::Reaching);
    let plain = EnvConfig { goal_period_s: Some((0.5, 0.5)), ..EnvConfig::for_env(kind) };
    let cfg = EnvConfig { critic_goal_clock: true, ..plain.clone() };
    let mut env = vec_env(kind, &cfg, 1, 3, 1);
    // One value more in each stacked frame, the newest frame last.
    assert_eq!(env.num_privileged_obs(), vec_env(kind, &plain, 1, 3, 1).num_privileged_obs() + cfg.critic_frames);
    let mut b = OwnedBuffers::for_env(&env);
    env.reset(&mut b.view()).unwrap();
    let dt = cfg.sim.policy_dt();
    let mut clock = vec![*b.privileged.last().unwrap()];
    for _ in 0..30 {
        env.step(&[0.0; NUM_JOINTS], &mut b.view()).unwrap();
        assert_eq!(b.dones[0], 0.0, "zero actions stand for more than 0.6 s");
        clock.push(*b.privileged.last().unwrap());
    }
    // 0.5 s left on a fresh goal (in units of 5 s), one step less each step, full again at the switch.
    let steps = (0.5 / dt).round() as usize;
    for (k, &c) in clock.iter().enumerate() {
        let left = (steps - k % steps) as f32 * dt / 5.0;
        assert!((c - left).abs() < 1e-6, "step {k}: clock {c}, expected {left}");
    }
}
