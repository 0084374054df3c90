//! PD control (both variants), torque clipping and the action → target mapping.

use sb_sim::{h1, Gains, PdMode, SimConfig, World};

use crate::common::{config, joint_index, model, steps, world, XorShift};

/// Explicit PD needs a small physics step; four of them make one 50 Hz policy step.
fn explicit_config() -> SimConfig {
    SimConfig { pd_mode: PdMode::Explicit, dt: 0.005, decimation: 4, solver_iterations: 1, ..SimConfig::default() }
}

fn motor_config() -> SimConfig {
    SimConfig { pd_mode: PdMode::Motor, ..SimConfig::default() }
}

/// Pelvis pinned 2 m above the floor, default pose, at rest.
fn pinned_world(cfg: &SimConfig) -> World {
    let mut w = world(&model(), cfg);
    w.set_base_fixed(true);
    let mut init = w.default_init_state();
    init.base_position.z = 2.0;
    w.reset(&init);
    w
}

/// The torque law: τ = clip(Kp(q* − q) − Kd·q̇, ±limit).
fn pd_law(w: &World, q: &[f32], qd: &[f32], k: usize) -> f32 {
    let g = &w.config().gains;
    let limit = w.torque_limits()[k];
    (g.kp[k] * (w.joint_targets()[k] - q[k]) - g.kd[k] * qd[k]).clamp(-limit, limit)
}

fn step_response(cfg: SimConfig) {
    let mut w = pinned_world(&cfg);
    let (knee, elbow) = (joint_index("left_knee_joint"), joint_index("left_elbow_joint"));
    let mut target = *w.joint_targets();
    assert_eq!(target, h1::DEFAULT_Q);
    target[knee] += 0.4;
    target[elbow] += 0.4;
    w.set_joint_targets(&target).unwrap();
    assert_eq!(*w.joint_targets(), target);

    let mut moved = false;
    for i in 0..steps(1.5, cfg.dt) {
        let before = w.joints();
        w.step_physics();
        let after = w.joints();
        // Explicit PD applies the torque computed from the state before the step; the motor
        // variant reports the law re-evaluated at the end-of-step state.
        let state = if cfg.pd_mode == PdMode::Explicit { before } else { after };
        for k in 0..h1::NUM_JOINTS {
            let expected = pd_law(&w, &state.q, &state.qd, k);
            assert!(
                (after.tau[k] - expected).abs() <= 1e-4 * expected.abs().max(1.0),
                "{} mode, step {i}, {}: τ = {} but Kp(q*−q) − Kd·q̇ clipped = {expected}",
                cfg.pd_mode,
                h1::JOINT_NAMES[k],
                after.tau[k]
            );
            assert!(after.tau[k].abs() <= w.torque_limits()[k]);
        }
        moved |= after.tau[knee].abs() > 10.0;
    }
    assert!(moved, "the knee step never produced a sizeable torque");
    assert!((w.time() - 1.5).abs() < 1e-4, "time {}", w.time());
    let j = w.joints();
    for (name, k) in [("left_knee_joint", knee), ("left_elbow_joint", elbow)] {
        assert!(
            (j.q[k] - target[k]).abs() < 0.03,
            "{} mode: {name} at {} after 1.5 s, target {}",
            cfg.pd_mode,
            j.q[k],
            target[k]
        );
        assert!(j.qd[k].abs() < 0.05, "{} mode: {name} still moving at {} rad/s", cfg.pd_mode, j.qd[k]);
    }
    // The joints that were not stepped stay near their targets.
    for k in (0..h1::NUM_JOINTS).filter(|k| ![knee, elbow].contains(k)) {
        assert!(
            (j.q[k] - target[k]).abs() < 0.05,
            "{} mode: {} drifted to {}",
            cfg.pd_mode,
            h1::JOINT_NAMES[k],
            j.q[k]
        );
    }
}

#[test]
fn pd_step_response_explicit() {
    step_response(explicit_config());
}

#[test]
fn pd_step_response_motor() {
    step_response(motor_config());
}

fn torque_saturates_at_the_limit(cfg: SimConfig) {
    let m = model();
    let mut w = pinned_world(&cfg);
    let (left, right) = (joint_index("left_ankle_joint"), joint_index("right_ankle_joint"));
    let limit = 0.85 * 40.0;
    assert!((w.torque_limits()[left] - limit).abs() < 1e-5);
    let mut target = *w.joint_targets();
    target[left] += 5.0; // far beyond the upper joint limit (0.52 rad)
    target[right] -= 5.0; // far beyond the lower joint limit (−0.87 rad)
    w.set_joint_targets(&target).unwrap();
    for i in 0..steps(0.5, cfg.dt) {
        w.step_physics();
        let j = w.joints();
        for k in [left, right] {
            assert!(j.tau[k].abs() <= limit + 1e-4, "{} mode, step {i}: |τ| = {} > {limit}", cfg.pd_mode, j.tau[k]);
        }
    }
    let j = w.joints();
    assert_eq!(j.tau[left], w.torque_limits()[left], "{} mode: left ankle torque not saturated", cfg.pd_mode);
    assert_eq!(j.tau[right], -w.torque_limits()[right], "{} mode: right ankle torque not saturated", cfg.pd_mode);
    // The joint limits stop the feet.
    let (ll, rl) = (m.limits[left], m.limits[right]);
    assert!(
        j.q[left] <= ll.upper + 0.02 && j.q[left] > ll.upper - 0.1,
        "{} mode: left ankle at {}, upper limit {}",
        cfg.pd_mode,
        j.q[left],
        ll.upper
    );
    assert!(
        j.q[right] >= rl.lower - 0.02 && j.q[right] < rl.lower + 0.1,
        "{} mode: right ankle at {}, lower limit {}",
        cfg.pd_mode,
        j.q[right],
        rl.lower
    );
}

#[test]
fn torque_clipping_explicit() {
    torque_saturates_at_the_limit(explicit_config());
}

#[test]
fn torque_clipping_motor() {
    torque_saturates_at_the_limit(motor_config());
}

#[test]
fn action_maps_to_default_plus_scaled_action() {
    let m = model();
    let mut rng = XorShift::new(7);
    for gains in [Gains::default(), Gains::stiff_standing()] {
        let cfg = config(gains.clone());
        let mut w = world(&m, &cfg);
        assert_eq!(cfg.action_scale, 0.25);
        w.set_action(&[0.0; h1::NUM_JOINTS]).unwrap();
        assert_eq!(*w.joint_targets(), gains.default_q);
        for _ in 0..5 {
            let a = rng.action(2.0);
            w.set_action(&a).unwrap();
            let t = w.joint_targets();
            for k in 0..h1::NUM_JOINTS {
                let expected = gains.default_q[k] + 0.25 * a[k];
                assert!((t[k] - expected).abs() < 1e-6, "{}: target {} for action {}", h1::JOINT_NAMES[k], t[k], a[k]);
            }
        }
    }
    // The scale is the configured one.
    let cfg = SimConfig { action_scale: 0.5, ..SimConfig::default() };
    let mut w = world(&m, &cfg);
    let mut a = [0.0; h1::NUM_JOINTS];
    a[3] = 1.0;
    w.set_action(&a).unwrap();
    assert!((w.joint_targets()[3] - (h1::DEFAULT_Q[3] + 0.5)).abs() < 1e-6);
}

#[test]
fn actions_drive_the_joints() {
    // set_action really moves the robot (motor mode): arm joints of a pinned robot reach
    // default + 0.25·a.
    let mut w = pinned_world(&motor_config());
    let mut a = [0.0; h1::NUM_JOINTS];
    let elbow = joint_index("right_elbow_joint");
    let shoulder = joint_index("right_shoulder_pitch_joint");
    a[elbow] = 1.0;
    a[shoulder] = -1.0;
    w.set_action(&a).unwrap();
    for _ in 0..steps(1.5, w.config().dt) {
        w.step_control();
    }
    let q = w.joints().q;
    assert!((q[elbow] - 0.25).abs() < 0.03, "right elbow at {}", q[elbow]);
    assert!((q[shoulder] + 0.25).abs() < 0.03, "right shoulder pitch at {}", q[shoulder]);
}

/// The two integrations of the velocity-product forces (explicit, the default, and rapier's
/// semi-implicit one) follow the same fast arm and leg swing: the joint trajectories agree to
/// about 1 % of a 0.8-rad step at full PD gains over a second.
#[test]
fn explicit_and_implicit_coriolis_follow_the_same_swing() {
    assert!(!SimConfig::default().implicit_coriolis, "explicit is the default");
    let run = |implicit_coriolis: bool| {
        let mut w = pinned_world(&SimConfig { implicit_coriolis, ..motor_config() });
        let mut target = h1::DEFAULT_Q;
        for name in ["left_shoulder_pitch_joint", "right_elbow_joint", "left_hip_pitch_joint", "right_knee_joint"] {
            target[joint_index(name)] += 0.8;
        }
        w.set_joint_targets(&target).unwrap();
        (0..steps(1.0, w.config().dt))
            .map(|_| {
                w.step_physics();
                w.joints().q
            })
            .collect::<Vec<_>>()
    };
    let (explicit, implicit) = (run(false), run(true));
    let gap = explicit
        .iter()
        .zip(&implicit)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0f32, f32::max);
    assert!(gap < 0.015, "joint trajectories differ by up to {gap} rad"); // measured 0.008
    assert!(gap > 0.0, "the setting changed nothing");
    let swing = (explicit[0][joint_index("right_knee_joint")]
        - explicit.last().unwrap()[joint_index("right_knee_joint")])
    .abs();
    assert!(swing > 0.5, "the knee barely moved: {swing} rad");
}
