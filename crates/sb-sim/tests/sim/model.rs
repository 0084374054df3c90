//! The H1 model: joint names and order, masses, limits, torque limits, link frames.

use std::collections::HashSet;

use rapier3d_urdf::urdf_rs;
use sb_sim::{h1, SimError, Vector};

use crate::common::{config, joint_index, model, urdf_text, world};

const TOTAL_MASS: f32 = 51.65;

#[test]
fn joint_names_and_order_match_the_spec() {
    assert_eq!(h1::JOINT_NAMES.len(), h1::NUM_JOINTS);
    let unique: HashSet<&str> = h1::JOINT_NAMES.iter().copied().collect();
    assert_eq!(unique.len(), h1::NUM_JOINTS, "joint names must be unique");

    // Every spec joint exists in the URDF and is revolute, and the URDF has no other revolute joint.
    let urdf = urdf_rs::read_from_string(&urdf_text()).unwrap();
    let revolute: HashSet<&str> = urdf
        .joints
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute))
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(revolute, unique, "the URDF's revolute joints are exactly the spec joints");

    // Slot k of the loaded model is the joint named JOINT_NAMES[k]: its child and parent bodies and
    // its limits are those of that URDF joint.
    let m = model();
    let w = world(&m, &config(Default::default()));
    let robot = w.robot();
    let body_name = |h| robot.bodies.iter().find(|(_, b)| *b == h).map(|(n, _)| n.as_str()).unwrap();
    for (k, name) in h1::JOINT_NAMES.iter().enumerate() {
        let j = urdf.joints.iter().find(|j| j.name == *name).unwrap();
        let handle = &robot.joints[k];
        assert_eq!(body_name(handle.child), j.child.link, "child link of slot {k} ({name})");
        assert_eq!(body_name(handle.parent), j.parent.link, "parent link of slot {k} ({name})");
        assert_eq!(m.limits[k].lower, j.limit.lower as f32, "{name} lower");
        assert_eq!(m.limits[k].upper, j.limit.upper as f32, "{name} upper");
        assert_eq!(m.limits[k].effort, j.limit.effort as f32, "{name} effort");
        assert_eq!(m.limits[k].velocity, j.limit.velocity as f32, "{name} velocity");
        let axis = Vector::new(j.axis.xyz[0] as f32, j.axis.xyz[1] as f32, j.axis.xyz[2] as f32);
        assert!(
            (handle.axis_local - axis).length() < 1e-5,
            "{name}: axis {:?} in the child frame, URDF says {axis:?}",
            handle.axis_local
        );
    }
    // 20 links with mass become bodies; the three massless fixed frames are merged.
    assert_eq!(m.link_names.len(), 23);
    assert_eq!(robot.bodies.len(), 20);
    for name in ["left_wrist_link", "right_wrist_link", "imu_link"] {
        assert!(!robot.bodies.iter().any(|(n, _)| n == name), "{name} should be merged");
        assert!(w.frame(name).is_ok(), "{name} should still be a frame");
    }
    for name in &m.link_names {
        assert!(w.frame(name).is_ok(), "every URDF link is a frame: {name}");
    }
}

#[test]
fn total_mass_is_51_65_kg() {
    let m = model();
    assert!((m.total_mass - TOTAL_MASS).abs() < 0.05, "RobotModel::total_mass = {}", m.total_mass);

    // rapier computes a body's mass properties (from colliders plus the URDF inertial given as
    // additional mass) lazily, in the user-changes pass at the start of the next step or collision
    // update: right after `World::new`, `RigidBody::mass()` still reads 0. Run that pass first
    // (no motion), then check; and again after a real physics step.
    let urdf = urdf_rs::read_from_string(&urdf_text()).unwrap();
    let mut w = world(&m, &config(Default::default()));
    w.update_contacts();
    for stepped in [false, true] {
        if stepped {
            w.step_physics();
        }
        let bodies = &w.physics().bodies;
        let sim_mass: f32 = w.robot().bodies.iter().map(|(_, h)| bodies[*h].mass()).sum();
        assert!((sim_mass - TOTAL_MASS).abs() < 0.05, "sum of rigid-body masses = {sim_mass} (stepped: {stepped})");
        for (name, h) in &w.robot().bodies {
            let link = urdf.links.iter().find(|l| l.name == *name).unwrap();
            let expected = link.inertial.mass.value as f32;
            assert!(
                expected > 0.0 && (bodies[*h].mass() - expected).abs() < 1e-4,
                "{name}: {} kg, URDF {expected}",
                bodies[*h].mass()
            );
        }
    }
}

#[test]
fn joint_limits_and_efforts_match_the_spec() {
    let m = model();
    let check = |name: &str, lower: f32, upper: f32, effort: Option<f32>| {
        let l = m.limits[joint_index(name)];
        assert!((l.lower - lower).abs() < 1e-6 && (l.upper - upper).abs() < 1e-6, "{name}: {l:?}");
        if let Some(e) = effort {
            assert_eq!(l.effort, e, "{name} effort");
        }
    };
    check("left_knee_joint", -0.26, 2.05, Some(300.0));
    check("right_knee_joint", -0.26, 2.05, Some(300.0));
    check("left_elbow_joint", -1.25, 2.61, Some(18.0));
    check("right_shoulder_roll_joint", -3.11, 0.34, Some(40.0));
    check("left_shoulder_roll_joint", -0.34, 3.11, Some(40.0));
    check("left_ankle_joint", -0.87, 0.52, Some(40.0));
    check("left_hip_yaw_joint", -0.43, 0.43, Some(200.0));
    check("torso_joint", -2.35, 2.35, Some(200.0));
}

#[test]
fn torque_limits_are_0_85_effort() {
    let m = model();
    let w = world(&m, &config(Default::default()));
    let tl = w.torque_limits();
    for k in 0..h1::NUM_JOINTS {
        let expected = 0.85 * m.limits[k].effort;
        assert!((tl[k] - expected).abs() < 1e-4, "{}: {} vs {expected}", h1::JOINT_NAMES[k], tl[k]);
    }
    assert!((tl[joint_index("left_ankle_joint")] - 34.0).abs() < 1e-4);
    assert!((tl[joint_index("left_knee_joint")] - 255.0).abs() < 1e-3);
    assert!((tl[joint_index("left_elbow_joint")] - 15.3).abs() < 1e-4);
}

/// Position of a frame in the pelvis frame, right after construction (default spec pose).
fn in_pelvis_frame(w: &sb_sim::World, name: &str) -> Vector {
    let base = w.base();
    let p = w.link_pose(name).unwrap().translation;
    base.rotation.inverse() * (p - base.position)
}

fn assert_near(name: &str, got: Vector, expected: Vector, tol: f32) {
    let d = got - expected;
    assert!(
        d.x.abs() < tol && d.y.abs() < tol && d.z.abs() < tol,
        "{name}: {got:?} in the pelvis frame, expected {expected:?} ± {tol}"
    );
}

#[test]
fn wrist_and_ankle_frames_at_the_default_pose() {
    let m = model();
    let w = world(&m, &config(Default::default()));
    assert_eq!(w.joints().q, h1::DEFAULT_Q);
    assert_near("left_wrist_link", in_pelvis_frame(&w, "left_wrist_link"), Vector::new(0.2985, 0.2135, 0.0866), 0.005);
    assert_near(
        "right_wrist_link",
        in_pelvis_frame(&w, "right_wrist_link"),
        Vector::new(0.2985, -0.2135, 0.0866),
        0.005,
    );
    assert_near("left_ankle_link", in_pelvis_frame(&w, "left_ankle_link"), Vector::new(0.0395, 0.2029, -0.911), 0.005);
    assert_near(
        "right_ankle_link",
        in_pelvis_frame(&w, "right_ankle_link"),
        Vector::new(0.0395, -0.2029, -0.911),
        0.005,
    );

    // The same frames through `frame` + `frame_pose`.
    let f = w.frame("left_wrist_link").unwrap();
    assert_eq!(w.frame_pose(f), w.link_pose("left_wrist_link").unwrap());
    // The pelvis frame is the base.
    let pelvis = w.link_pose(h1::ROOT_LINK).unwrap();
    assert!((pelvis.translation - w.base().position).length() < 1e-6);
}

#[test]
fn standing_height_puts_the_soles_on_the_floor() {
    let m = model();
    let w = world(&m, &config(Default::default()));
    // Ankle frame at −0.911 in the pelvis frame, sole 0.07 below the ankle frame, 1 mm clearance.
    let h = w.standing_height();
    assert!((h - (0.911 + 0.07 + 0.001)).abs() < 0.003, "standing height {h}");
    assert!((w.base().position.z - h).abs() < 1e-6);
}

#[test]
fn unknown_link_is_an_error() {
    let m = model();
    let w = world(&m, &config(Default::default()));
    for name in ["no_such_link", "", "left_wrist"] {
        match w.link_pose(name) {
            Err(SimError::UnknownLink(n)) => assert_eq!(n, name),
            other => panic!("link_pose({name:?}) = {other:?}"),
        }
        let e = w.frame(name).unwrap_err();
        assert!(matches!(e, SimError::UnknownLink(_)));
        assert!(e.to_string().contains(&format!("`{name}`")), "{e}");
    }
}

#[test]
fn visuals_draw_every_link_and_never_collide() {
    let m = model();
    let urdf = urdf_rs::read_from_string(&urdf_text()).unwrap();
    // The rapier loader made colliders from the collision elements only.
    let collisions: usize = urdf.links.iter().map(|l| l.collision.len()).sum();
    let visuals: usize = urdf.links.iter().map(|l| l.visual.len()).sum();
    assert!(visuals > collisions, "the shipped URDF has visual geometry ({visuals} visuals)");
    let w = world(&m, &config(Default::default()));
    assert_eq!(w.robot().collider_body.len(), collisions, "one collider per <collision>, none per <visual>");
    // Every link is drawn, in its URDF materials' colours.
    let drawn = m.visuals();
    assert_eq!(drawn.len(), m.link_names.len());
    for (name, v) in drawn {
        assert!(!v.is_empty(), "{name} has nothing to draw");
    }
    let hand = &drawn.iter().find(|(n, _)| n == "left_wrist_link").unwrap().1[0];
    assert_eq!(hand.shape, sb_sim::robot::VisualShape::Sphere { radius: 0.035 });
    assert_eq!(hand.rgba, [0.92, 0.55, 0.2, 1.0], "named material resolved from the robot's <material> list");
}

#[test]
fn a_link_without_visuals_is_drawn_from_its_collision_shapes() {
    // Strip the pelvis's <visual>: its collision box stands in, in the default colour.
    let text = urdf_text();
    let start = text.find("<link name=\"pelvis\">").unwrap();
    let v0 = start + text[start..].find("<visual>").unwrap();
    let v1 = v0 + text[v0..].find("</visual>").unwrap() + "</visual>".len();
    let stripped = format!("{}{}", &text[..v0], &text[v1..]);
    let m = sb_sim::RobotModel::from_urdf_str(&stripped, std::path::Path::new("stripped.urdf")).unwrap();
    let pelvis = &m.visuals().iter().find(|(n, _)| n == "pelvis").unwrap().1;
    assert_eq!(pelvis.len(), 1);
    assert_eq!(pelvis[0].shape, sb_sim::robot::VisualShape::Box { size: [0.14, 0.31, 0.09] });
    assert_eq!(pelvis[0].rgba, sb_sim::robot::visual::DEFAULT_RGBA);
    assert!((pelvis[0].origin.translation.z + 0.04).abs() < 1e-6);
}
