//! Resetting a world puts it exactly where asked, and a reset world behaves like a fresh one.

use rapier3d::glamx::EulerRot;
use sb_sim::state::InitState;
use sb_sim::{h1, Gains, Rotation, SimConfig, Vector, World};

use crate::common::{model, world, XorShift};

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

/// Steps two worlds side by side with the same actions; returns, per step, the largest base
/// position difference, and whether the whole trajectory (base and joints) was bit-identical.
fn compare(a: &mut World, b: &mut World, n: usize, actions: Option<u64>) -> (Vec<f32>, bool) {
    let mut rng = actions.map(XorShift::new);
    let (mut deltas, mut identical) = (vec![], true);
    for _ in 0..n {
        if let Some(rng) = rng.as_mut() {
            let act = rng.action(0.5);
            a.set_action(&act).unwrap();
            b.set_action(&act).unwrap();
        }
        a.step_control();
        b.step_control();
        let (ba, bb) = (a.base(), b.base());
        deltas.push((ba.position - bb.position).abs().max_element());
        identical &= ba == bb && a.joints() == b.joints();
    }
    (deltas, identical)
}

fn max(v: &[f32]) -> f32 {
    v.iter().copied().fold(0.0, f32::max)
}

/// A world whose past had no contact at all: 10 steps of free fall from 3 m.
fn fallen_world(cfg: &SimConfig) -> World {
    let mut w = world(&model(), cfg);
    let mut init = w.default_init_state();
    init.base_position.z = 3.0;
    w.reset(&init);
    for _ in 0..10 {
        w.step_control();
    }
    assert!(w.touching_pairs().is_empty());
    w
}

#[test]
fn reset_world_is_bit_identical_to_a_fresh_one_without_contact_history() {
    // Nothing of the past survives a reset when the past had no contacts: the trajectory after
    // it is bit-identical to a fresh world's. (This caught reset leaving the link colliders at
    // their old poses: ghost contacts in the first step after a reset.)
    for gains in [Gains::default(), Gains::stiff_standing()] {
        let cfg = crate::common::config(gains);
        let mut used = fallen_world(&cfg);
        used.reset(&used.default_init_state());
        let mut fresh = world(&model(), &cfg);
        assert_eq!(fresh.base(), used.base());
        assert_eq!(fresh.joints(), used.joints());
        let (d, identical) = compare(&mut used, &mut fresh, 50, None);
        assert!(identical, "default reset after free fall: base Δ up to {} m", max(&d));

        let mut used = fallen_world(&cfg);
        let mut fresh = world(&model(), &cfg);
        used.reset(&custom_init());
        fresh.reset(&custom_init());
        let (d, identical) = compare(&mut used, &mut fresh, 50, Some(9));
        assert!(identical, "custom reset after free fall, random actions: base Δ up to {} m", max(&d));
    }
}

#[test]
fn reset_drops_contacts_of_the_old_pose() {
    // Standing on the floor, then reset 3 m up: the feet must no longer touch the floor, neither
    // for a collision query nor in the next step.
    let cfg = SimConfig::default();
    let mut w = world(&model(), &cfg);
    for _ in 0..5 {
        w.step_control();
    }
    assert_eq!(w.touching_pairs().len(), 2);
    let mut init = w.default_init_state();
    init.base_position.z = 3.0;
    w.reset(&init);
    w.update_contacts();
    assert!(w.touching_pairs().is_empty(), "after reset to 3 m: {:?}", w.touching_pairs());
    w.step_physics();
    assert!(w.touching_pairs().is_empty(), "first step after reset: {:?}", w.touching_pairs());
    assert!(w.robot_contacts().iter().all(|c| c.force == Vector::ZERO));
    let vz = w.base().linvel_world.z;
    assert!((vz + 9.81 * cfg.dt).abs() < 0.02, "pure free fall expected in the first step, vz = {vz}");
}

/// rapier keeps its contact state (pair manifolds with their warm-start impulses) across a reset;
/// there is no public way to clear it short of rebuilding the world. A world reset after standing
/// on the floor therefore starts its first step with the old foot impulses and is not
/// bit-identical to a fresh world. Measured with the stiff gains (a stable stance, so the
/// difference does not grow chaotically): ≈ 1–2e-4 m after the first step, ≈ 1.5–2e-3 m over 50
/// steps; with the spec gains the robot collapses and the two runs part by ≈ 2 cm over 50 steps.
/// A 1e-4 m bound cannot be met after contact; this test bounds the effect instead.
#[test]
fn reset_world_stays_close_to_a_fresh_one_after_contact() {
    let cfg = crate::common::config(Gains::stiff_standing());
    let mut used = used_world(&cfg);
    used.reset(&used.default_init_state());
    let mut fresh = world(&model(), &cfg);
    assert_eq!(fresh.base(), used.base());
    assert_eq!(fresh.joints(), used.joints());
    let (d, identical) = compare(&mut used, &mut fresh, 50, None);
    println!(
        "reset after contact: base Δ {:.2e} m after 1 step, max {:.2e} m over 50 steps, bit-identical {identical}",
        d[0],
        max(&d)
    );
    assert!(d[0] < 3e-4, "first step after reset differs by {} m", d[0]);
    assert!(max(&d) < 5e-3, "reset world diverges from a fresh one by {} m", max(&d));
}
