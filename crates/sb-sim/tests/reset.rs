//! Resetting a world puts it exactly where asked, and a reset world behaves like a fresh one.

mod common;

use rapier3d::glamx::EulerRot;
use sb_sim::state::InitState;
use sb_sim::{h1, Rotation, SimConfig, Vector, World};

use common::{model, world, XorShift};

/// A world that has been pushed around: 50 policy steps of random actions.
fn used_world(cfg: &SimConfig) -> World {
    let mut w = world(&model(), cfg);
    let mut rng = XorShift::new(42);
    for _ in 0..50 {
        w.set_action(&rng.action(0.5)).unwrap();
        w.step_control();
    }
    assert!(w.time() > 0.0);
    w
}

fn custom_init() -> InitState {
    InitState {
        base_position: Vector::new(0.3, -0.2, 1.2),
        base_rotation: Rotation::from_euler(EulerRot::ZYX, 0.2, 0.05, -0.08),
        base_linvel: Vector::new(0.1, 0.0, 0.0),
        base_angvel: Vector::new(0.0, 0.0, 0.2),
        q: std::array::from_fn(|k| h1::DEFAULT_Q[k] + 0.05),
        qd: [0.1; h1::NUM_JOINTS],
    }
}

fn assert_vec_near(what: &str, got: Vector, expected: Vector, tol: f32) {
    assert!((got - expected).abs().max_element() <= tol, "{what}: {got:?}, expected {expected:?}");
}

#[test]
fn reset_puts_the_robot_in_the_requested_state() {
    let cfg = SimConfig::default();
    let mut w = used_world(&cfg);
    let init = custom_init();
    w.reset(&init);

    let b = w.base();
    assert_vec_near("position", b.position, init.base_position, 1e-5);
    // q and −q are the same rotation.
    let r = if b.rotation.dot(init.base_rotation) < 0.0 { -b.rotation } else { b.rotation };
    assert!((r - init.base_rotation).length() < 1e-5, "rotation {:?}, expected {:?}", b.rotation, init.base_rotation);
    assert_vec_near("linvel", b.linvel_world, init.base_linvel, 1e-5);
    assert_vec_near("angvel", b.angvel_world, init.base_angvel, 1e-5);
    assert_vec_near("body linvel", b.linvel_body, init.base_rotation.inverse() * init.base_linvel, 1e-5);
    let j = w.joints();
    for k in 0..h1::NUM_JOINTS {
        assert!((j.q[k] - init.q[k]).abs() < 1e-5, "{}: q {} vs {}", h1::JOINT_NAMES[k], j.q[k], init.q[k]);
        assert!((j.qd[k] - init.qd[k]).abs() < 1e-5, "{}: qd {} vs {}", h1::JOINT_NAMES[k], j.qd[k], init.qd[k]);
    }
    assert_eq!(j.tau, [0.0; h1::NUM_JOINTS]);
    assert_eq!(*w.joint_targets(), init.q);
    assert_eq!(w.time(), 0.0);
    assert!(w.robot_contacts().iter().all(|c| c.force == Vector::ZERO));

    // Every link sits where the same reset puts it in a fresh world (no stale body poses).
    let mut fresh = world(&model(), &cfg);
    fresh.reset(&init);
    for (name, _) in &w.robot().bodies {
        let (a, f) = (w.link_pose(name).unwrap(), fresh.link_pose(name).unwrap());
        assert_vec_near(name, a.translation, f.translation, 1e-5);
    }
    let wrist = w.link_pose("left_wrist_link").unwrap().translation;
    assert_vec_near("left wrist", wrist, fresh.link_pose("left_wrist_link").unwrap().translation, 1e-5);
}

/// Max |Δ| of the base position between two worlds along `n` steps with the same actions.
fn divergence(a: &mut World, b: &mut World, n: usize, seed: u64) -> (f32, bool) {
    let mut rng = XorShift::new(seed);
    let (mut max, mut identical) = (0.0f32, true);
    for _ in 0..n {
        let act = rng.action(0.5);
        a.set_action(&act).unwrap();
        b.set_action(&act).unwrap();
        a.step_control();
        b.step_control();
        let (pa, pb) = (a.base().position, b.base().position);
        max = max.max((pa - pb).abs().max_element());
        identical &= pa.to_array().map(f32::to_bits) == pb.to_array().map(f32::to_bits) && a.joints() == b.joints();
    }
    (max, identical)
}

#[test]
fn reset_world_follows_the_fresh_world_trajectory() {
    let cfg = SimConfig::default();
    let n = 50;

    // Default init state, at rest, holding the default pose.
    let mut used = used_world(&cfg);
    let init = used.default_init_state();
    used.reset(&init);
    let mut fresh = world(&model(), &cfg);
    assert_eq!(fresh.base(), used.base());
    assert_eq!(fresh.joints(), used.joints());
    let mut max = 0.0f32;
    let mut identical = true;
    for _ in 0..n {
        used.step_control();
        fresh.step_control();
        let (pa, pb) = (used.base().position, fresh.base().position);
        max = max.max((pa - pb).abs().max_element());
        identical &= used.base() == fresh.base() && used.joints() == fresh.joints();
    }
    // rapier keeps contact manifolds (with warm-start impulses) and its broad-phase state across
    // a reset, so a reset world need not be bit-identical to a fresh one; it must stay within
    // 1e-4 m. (Measured: see the report printed with --nocapture.)
    println!("default reset: max base Δ over {n} steps {max:e} m, bit-identical {identical}");
    assert!(max < 1e-4, "reset world diverges from a fresh one by {max} m");

    // The same with random actions after a custom reset.
    let mut used = used_world(&cfg);
    let mut fresh = world(&model(), &cfg);
    let init = custom_init();
    used.reset(&init);
    fresh.reset(&init);
    let (max, identical) = divergence(&mut used, &mut fresh, n, 9);
    println!("custom reset + random actions: max base Δ over {n} steps {max:e} m, bit-identical {identical}");
    assert!(max < 1e-4, "reset world diverges from a fresh one by {max} m");
}
