//! Contacts at rest, free fall and standing.

use sb_sim::{h1, Gains, SimConfig, Vector};

use crate::common::{config, model, normalised_pairs, steps, world, G};

fn pair(a: &str, b: &str) -> (String, String) {
    (a.to_string(), b.to_string())
}

#[test]
fn only_the_feet_touch_the_ground_at_rest() {
    let m = model();
    let mut w = world(&m, &config(Gains::stiff_standing()));
    w.step_physics();
    let pairs = w.touching_pairs();
    assert_eq!(
        normalised_pairs(&pairs),
        vec![pair("ground", "left_ankle_link"), pair("ground", "right_ankle_link")],
        "touching pairs after one step: {pairs:?}"
    );
    // Both feet carry load; nothing else does.
    for (k, (name, _)) in w.robot().bodies.iter().enumerate() {
        let f = w.robot_contacts()[k].force;
        if h1::FEET.contains(&name.as_str()) {
            assert!(f.z > 5.0, "{name}: contact force {f:?}");
        } else {
            assert_eq!(f, Vector::ZERO, "{name}: unexpected contact force {f:?}");
        }
    }
}

#[test]
fn no_self_contact_at_the_default_pose() {
    let m = model();
    for gains in [Gains::default(), Gains::stiff_standing()] {
        let mut w = world(&m, &config(gains));
        w.set_base_fixed(true);
        let mut init = w.default_init_state();
        init.base_position.z += 0.5;
        w.reset(&init);
        w.update_contacts();
        let pairs = w.touching_pairs();
        assert!(pairs.is_empty(), "robot 0.5 m up, default pose: touching pairs {pairs:?}");
        // The query really ran on the raised pose: the feet are well off the floor.
        let foot = w.link_pose("left_ankle_link").unwrap().translation;
        assert!(foot.z > 0.5, "left ankle at {foot:?}");
    }
}

/// Control for the test above: `update_contacts` does see a real self-contact, reports the same
/// pairs as a physics step, and leaves out what the solver ignores.
#[test]
fn update_contacts_sees_self_contact_like_a_step() {
    let m = model();
    for self_collisions in [true, false] {
        let cfg = SimConfig { self_collisions, ..SimConfig::default() };
        let mut w = world(&m, &cfg);
        w.set_base_fixed(true);
        let mut init = w.default_init_state();
        init.base_position.z += 0.5;
        // Left upper arm turned inwards: the forearm goes through the torso.
        init.q[crate::common::joint_index("left_shoulder_yaw_joint")] = -1.57;
        w.reset(&init);
        w.update_contacts();
        let expected = if self_collisions { vec![pair("left_elbow_link", "torso_link")] } else { vec![] };
        assert_eq!(
            normalised_pairs(&w.touching_pairs()),
            expected,
            "after update_contacts, self_collisions {self_collisions}"
        );
        w.step_physics();
        assert_eq!(normalised_pairs(&w.touching_pairs()), expected, "after a step, self_collisions {self_collisions}");
    }
}

#[test]
fn free_fall_follows_half_g_t_squared() {
    let m = model();
    let cfg = config(Gains::default());
    let mut w = world(&m, &cfg);
    let mut init = w.default_init_state();
    init.base_position = Vector::new(0.0, 0.0, 3.0);
    w.reset(&init);
    let b0 = w.base();
    assert_eq!(b0.linvel_world, Vector::ZERO);
    let n = steps(0.4, cfg.dt);
    for _ in 0..n {
        w.step_physics();
        assert!(w.touching_pairs().is_empty(), "touching during free fall at t = {}", w.time());
    }
    let t = w.time() as f32;
    assert!((t - 0.4).abs() < 1e-4);
    let b = w.base();
    let drop = b0.position.z - b.position.z;
    let exact = 0.5 * G * t * t;
    // Semi-implicit Euler over substeps of h = dt/2 falls h·g·t/2 further than ½gt² (≈ 2.5 cm
    // here at dt 0.02 with 2 substeps).
    assert!((drop - exact).abs() < 0.03, "drop {drop} m vs ½gt² = {exact} m");
    assert!(drop > exact, "a semi-implicit integrator overshoots the exact drop: {drop} vs {exact}");
    let vz = b.linvel_world.z;
    assert!((vz + G * t).abs() < 0.02 * G * t, "vz {vz} vs −gt = {}", -G * t);
    let horizontal = Vector::new(b.position.x - b0.position.x, b.position.y - b0.position.y, 0.0);
    assert!(horizontal.length() < 1e-3, "horizontal drift {horizontal:?}");
    assert!(b.linvel_world.x.abs() < 1e-3 && b.linvel_world.y.abs() < 1e-3, "{:?}", b.linvel_world);
    // The robot falls rigidly: no rotation, joints stay at the default pose.
    assert!(b.rpy.iter().all(|a| a.abs() < 1e-3), "rpy {:?}", b.rpy);
    let q = w.joints().q;
    for k in 0..h1::NUM_JOINTS {
        assert!((q[k] - h1::DEFAULT_Q[k]).abs() < 1e-3, "{} moved to {}", h1::JOINT_NAMES[k], q[k]);
    }
}

#[test]
fn stiff_gains_stand_for_10_s() {
    let m = model();
    let cfg = config(Gains::stiff_standing());
    let mut w = world(&m, &cfg);
    let feet = [w.frame(h1::FEET[0]).unwrap(), w.frame(h1::FEET[1]).unwrap()];
    let (mut z_min, mut z_max, mut tilt) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f32);
    for _ in 0..steps(10.0, cfg.dt) {
        w.step_physics();
        let b = w.base();
        z_min = z_min.min(b.position.z);
        z_max = z_max.max(b.position.z);
        tilt = tilt.max(b.rpy[0].abs()).max(b.rpy[1].abs());
    }
    assert!((w.time() - 10.0).abs() < 1e-6);
    assert!(z_min >= 0.94 && z_max <= 0.99, "pelvis height in [{z_min}, {z_max}]");
    assert!(tilt < 0.1, "max |roll|, |pitch| = {tilt}");

    let weight = m.total_mass * G;
    let forces: Vec<Vector> = feet.iter().map(|f| w.link_contact(*f).force).collect();
    for (name, f) in h1::FEET.iter().zip(&forces) {
        assert!(f.z > 5.0, "{name} not in contact: {f:?}");
    }
    let total: Vector = forces.iter().copied().sum();
    assert!((total.z - weight).abs() < 0.05 * weight, "feet carry {total:?}, weight {weight} N");
    // The ground reaction is all on the feet.
    let all: Vector = w.robot_contacts().iter().map(|c| c.force).sum();
    assert!((all - total).length() < 1e-3, "non-foot contact force {:?}", all - total);
}

#[test]
fn spec_gains_stay_finite_and_bounded_for_10_s() {
    let m = model();
    let cfg = SimConfig::default();
    let mut w = world(&m, &cfg);
    let mut max_ke = 0.0f32;
    for i in 0..steps(10.0, cfg.dt) {
        w.step_physics();
        let b = w.base();
        let j = w.joints();
        assert!(
            b.position.is_finite()
                && b.rotation.is_finite()
                && b.linvel_world.is_finite()
                && b.angvel_world.is_finite(),
            "non-finite base at step {i}: {b:?}"
        );
        assert!(j.q.iter().chain(&j.qd).chain(&j.tau).all(|v| v.is_finite()), "non-finite joints at step {i}: {j:?}");
        let ke = w.robot_kinetic_energy();
        assert!(ke.is_finite() && ke < 2000.0, "kinetic energy {ke} J at step {i}");
        max_ke = max_ke.max(ke);
    }
    // The robot did something physical (sags or sits down), and stays above the floor.
    assert!(max_ke > 0.0);
    assert!(w.base().position.z > 0.0, "pelvis below the floor: {:?}", w.base().position);
}

/// With every gain zero the robot is unactuated and collapses within about a second, as in MuJoCo
/// on the same URDF (bench/physics_crosscheck.py: pelvis 0.60 m at 0.5 s, 0.10 m at 1.0 s). rapier
/// reads a motor with zero stiffness and damping as infinitely stiff, which used to hold it up
/// (pelvis still at 0.97 m after 1 s) while reporting zero torque.
#[test]
fn zero_gains_leave_the_robot_unactuated() {
    let m = model();
    let zero = Gains { kp: [0.0; h1::NUM_JOINTS], kd: [0.0; h1::NUM_JOINTS], ..Gains::default() };
    let cfg = config(zero);
    let mut w = world(&m, &cfg);
    w.reset(&w.default_init_state());
    for _ in 0..steps(1.0, cfg.dt) {
        w.step_physics();
        assert!(w.joints().tau.iter().all(|t| *t == 0.0));
    }
    let z = w.base().position.z;
    assert!(z < 0.3, "pelvis at {z} m after 1 s without actuation");
}
