//! Every user mistake ends in a `SimError`, never in a panic.

use std::path::Path;

use sb_sim::{h1, BatchSim, PdMode, RobotModel, SceneSpec, SimConfig, SimError, World};

use crate::common::{model, urdf_text, world};

fn from_text(text: &str) -> sb_sim::Result<RobotModel> {
    RobotModel::from_urdf_str(text, Path::new("test.urdf"))
}

/// The shipped URDF with `from` replaced by `to` exactly once.
fn mutated(from: &str, to: &str) -> String {
    let text = urdf_text();
    assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once in the URDF");
    text.replace(from, to)
}

#[test]
fn missing_file_is_io_error() {
    let path = Path::new("/nonexistent/dir/h1.urdf");
    match RobotModel::load(path) {
        Err(e @ SimError::Io { .. }) => {
            let SimError::Io { path: p, source } = &e else { unreachable!() };
            assert_eq!(p, path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            assert!(e.to_string().contains("/nonexistent/dir/h1.urdf"), "{e}");
        }
        other => panic!("expected Io, got {other:?}"),
    }
    // A directory is not a robot file either.
    assert!(matches!(RobotModel::load(std::env::temp_dir()), Err(SimError::Io { .. })));
}

#[test]
fn malformed_xml_is_malformed_urdf() {
    match from_text("<robot name=\"h1\"><link name=\"pelvis\"></robot") {
        Err(e @ SimError::MalformedUrdf { .. }) => assert!(e.to_string().contains("test.urdf"), "{e}"),
        other => panic!("expected MalformedUrdf, got {other:?}"),
    }
    // Assorted garbage: always an error, never a panic.
    let text = urdf_text();
    for bad in ["", "not xml at all", "<robot>", "<robot name=\"x\"/>", &text[..text.len() / 2]] {
        assert!(from_text(bad).is_err(), "accepted {bad:?}");
    }
}

#[test]
fn renamed_joint_is_missing_joint() {
    let text = mutated("name=\"left_knee_joint\"", "name=\"left_knee_jointX\"");
    match from_text(&text) {
        Err(e @ SimError::MissingJoint { .. }) => {
            let SimError::MissingJoint { joint, .. } = &e else { unreachable!() };
            assert_eq!(joint, "left_knee_joint");
            assert!(e.to_string().contains("`left_knee_joint`"), "{e}");
        }
        other => panic!("expected MissingJoint, got {other:?}"),
    }
}

#[test]
fn fixed_actuated_joint_is_not_revolute() {
    let text = mutated(
        "<joint name=\"left_elbow_joint\" type=\"revolute\">",
        "<joint name=\"left_elbow_joint\" type=\"fixed\">",
    );
    match from_text(&text) {
        Err(e @ SimError::NotRevolute { .. }) => {
            let SimError::NotRevolute { joint, kind, .. } = &e else { unreachable!() };
            assert_eq!(joint, "left_elbow_joint");
            assert_eq!(kind, "fixed");
            let msg = e.to_string();
            assert!(msg.contains("left_elbow_joint") && msg.contains("fixed"), "{msg}");
        }
        other => panic!("expected NotRevolute, got {other:?}"),
    }
}

#[test]
fn joint_to_missing_link_is_invalid_robot() {
    let text = mutated("<child link=\"left_knee_link\"/>", "<child link=\"nonexistent_link\"/>");
    match from_text(&text) {
        Err(e @ SimError::InvalidRobot { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("nonexistent_link") && msg.contains("left_knee_joint"), "{msg}");
        }
        other => panic!("expected InvalidRobot, got {other:?}"),
    }
}

#[test]
fn other_invalid_robots() {
    // A joint cycle (torso hung from its own imu frame: accepted by the rapier loader, then the
    // first physics step panicked), a second root, a collision mesh and a zero-effort joint: all
    // InvalidRobot naming the culprit.
    let cases = [
        (mutated("<parent link=\"pelvis\"/>\n    <child link=\"torso_link\"/>", "<parent link=\"imu_link\"/>\n    <child link=\"torso_link\"/>"), "`torso_link` is not connected to `pelvis` (joint cycle)"),
        (mutated("<link name=\"imu_link\">", "<link name=\"stray_link\"/>\n  <link name=\"imu_link\">"), "stray_link"),
        (mutated("<collision>\n      <origin xyz=\"0 0 -0.04\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"0.14 0.31 0.09\"/>", "<collision>\n      <origin xyz=\"0 0 -0.04\" rpy=\"0 0 0\"/>\n      <geometry><mesh filename=\"pelvis.stl\"/>"), "pelvis.stl"),
        (mutated("<limit lower=\"-1.25\" upper=\"2.61\" effort=\"18\" velocity=\"20\"/>\n  </joint>\n  <link name=\"left_wrist_link\">", "<limit lower=\"-1.25\" upper=\"2.61\" effort=\"0\" velocity=\"20\"/>\n  </joint>\n  <link name=\"left_wrist_link\">"), "left_elbow_joint"),
    ];
    for (text, culprit) in cases {
        match from_text(&text) {
            Err(e @ SimError::InvalidRobot { .. }) => assert!(e.to_string().contains(culprit), "{e}"),
            other => panic!("expected InvalidRobot naming {culprit}, got {other:?}"),
        }
    }
}

#[test]
fn bad_settings_are_config_errors() {
    let m = model();
    let bad = [
        SimConfig { dt: 0.0, ..SimConfig::default() },
        SimConfig { dt: -0.01, ..SimConfig::default() },
        SimConfig { dt: f32::NAN, ..SimConfig::default() },
        SimConfig { decimation: 0, ..SimConfig::default() },
        SimConfig { solver_iterations: 0, ..SimConfig::default() },
        SimConfig { dt: 0.02, decimation: 2, ..SimConfig::default() }, // 25 Hz policy
        SimConfig { torque_limit_factor: 0.0, ..SimConfig::default() },
        SimConfig { gains: sb_sim::Gains { kp: [-1.0; h1::NUM_JOINTS], ..Default::default() }, ..SimConfig::default() },
    ];
    for cfg in &bad {
        match World::new(&m, cfg, &SceneSpec::empty()) {
            Err(e @ SimError::Config(_)) => assert!(!e.to_string().is_empty()),
            Err(e) => panic!("expected Config for {cfg:?}, got {e:?}"),
            Ok(_) => panic!("accepted {cfg:?}"),
        }
    }
    // The limits themselves are fine.
    assert!(
        World::new(&m, &SimConfig { dt: 0.005, decimation: 4, ..SimConfig::default() }, &SceneSpec::empty()).is_ok()
    );
    assert!("implicit".parse::<PdMode>().is_err());
    assert_eq!("motor".parse::<PdMode>().unwrap(), PdMode::Motor);
    assert_eq!("explicit".parse::<PdMode>().unwrap(), PdMode::Explicit);
}

#[test]
fn bad_actions_are_rejected_and_change_nothing() {
    let m = model();
    let mut w = world(&m, &SimConfig::default());
    let before = *w.joint_targets();

    let mut a = [0.1; h1::NUM_JOINTS];
    a[7] = f32::NAN;
    assert!(matches!(w.set_action(&a), Err(SimError::NonFinite { index: 7, .. })));
    a[7] = f32::INFINITY;
    let e = w.set_action(&a).unwrap_err();
    assert!(matches!(e, SimError::NonFinite { index: 7, .. }) && e.to_string().contains("index 7"), "{e}");
    assert!(matches!(w.set_action(&[0.0; 18]), Err(SimError::Length { expected: 19, got: 18, .. })));
    assert!(matches!(w.set_action(&[0.0; 20]), Err(SimError::Length { expected: 19, got: 20, .. })));
    assert!(matches!(w.set_joint_targets(&a), Err(SimError::NonFinite { index: 7, .. })));
    assert!(matches!(w.set_joint_targets(&[]), Err(SimError::Length { expected: 19, got: 0, .. })));
    assert_eq!(*w.joint_targets(), before, "a rejected action must not change the targets");
}

#[test]
fn batch_errors() {
    let m = model();
    let cfg = SimConfig::default();
    let scene = SceneSpec::empty();
    let n = 4;
    let mut sim = BatchSim::new(&m, &cfg, &scene, n, Some(2)).unwrap();

    // A NaN in env 3's action: error, and no world stepped.
    let mut actions = vec![0.0; n * h1::NUM_JOINTS];
    actions[3 * h1::NUM_JOINTS + 5] = f32::NAN;
    let states: Vec<_> = sim.worlds().iter().map(|w| (w.base(), w.joints())).collect();
    match sim.step_control(&actions) {
        Err(SimError::NonFinite { index, .. }) => assert_eq!(index, 3 * h1::NUM_JOINTS + 5),
        other => panic!("expected NonFinite, got {other:?}"),
    }
    for (i, w) in sim.worlds().iter().enumerate() {
        assert_eq!(w.time(), 0.0, "env {i} was stepped");
        assert_eq!((w.base(), w.joints()), states[i], "env {i} changed");
    }
    // Wrong length.
    assert!(matches!(
        sim.step_control(&actions[..n * h1::NUM_JOINTS - 1]),
        Err(SimError::Length { expected, got, .. }) if expected == n * h1::NUM_JOINTS && got == expected - 1
    ));
    assert!(sim.worlds().iter().all(|w| w.time() == 0.0));
    // A good step still works afterwards.
    actions[3 * h1::NUM_JOINTS + 5] = 0.0;
    sim.step_control(&actions).unwrap();
    assert!(sim.worlds().iter().all(|w| w.time() > 0.0));

    // Env indices.
    assert!(matches!(sim.world(99), Err(SimError::EnvIndex { index: 99, num_envs: 4 })));
    assert!(matches!(sim.world(4), Err(SimError::EnvIndex { index: 4, .. })));
    assert!(sim.world(3).is_ok());
    assert!(matches!(sim.world_mut(99), Err(SimError::EnvIndex { .. })));
    let init = sim.world(0).unwrap().default_init_state();
    let e = sim.reset(99, &init).unwrap_err();
    assert!(matches!(e, SimError::EnvIndex { .. }) && e.to_string().contains("99"), "{e}");

    // Construction.
    assert!(matches!(BatchSim::new(&m, &cfg, &scene, 0, None), Err(SimError::Config(_))));
    assert!(matches!(BatchSim::new(&m, &cfg, &scene, 2, Some(0)), Err(SimError::Config(_))));
    let bad_cfg = SimConfig { dt: 0.0, ..SimConfig::default() };
    assert!(matches!(BatchSim::new(&m, &bad_cfg, &scene, 2, Some(1)), Err(SimError::Config(_))));
}

#[test]
fn scene_names() {
    assert!(sb_sim::envs::scene_by_name("nope").is_none());
    assert!(sb_sim::envs::scene_by_name("").is_none());
    for name in sb_sim::envs::scenes().into_iter().map(|s| s.name).collect::<Vec<_>>() {
        assert_eq!(sb_sim::envs::scene_by_name(&name).map(|s| s.name), Some(name.clone()));
    }
    // Every task's scene, found through the env registry; skills share `empty`.
    assert_eq!(
        sb_sim::envs::scenes().into_iter().map(|s| s.name).collect::<Vec<_>>(),
        ["empty", "far_reach", "box_push", "button_press"]
    );
    let m = model();
    let w = World::new(&m, &SimConfig::default(), &sb_sim::envs::scene_by_name("box_push").unwrap()).unwrap();
    assert!(matches!(w.object_index("nope"), Err(SimError::UnknownLink(_))));
    assert_eq!(w.object_index("box").unwrap(), 1);
}

#[test]
fn bad_scene_objects_are_config_errors() {
    let m = model();
    let mut scene = sb_sim::envs::scene_by_name("box_push").unwrap();
    scene.objects[1].kind = sb_sim::scene::ObjectKind::Dynamic { mass: 0.0 };
    assert!(matches!(World::new(&m, &SimConfig::default(), &scene), Err(SimError::Config(_))));
    let mut scene = sb_sim::envs::scene_by_name("box_push").unwrap();
    scene.objects[0].shape = sb_sim::scene::Shape::Sphere { radius: -1.0 };
    match World::new(&m, &SimConfig::default(), &scene) {
        Err(e @ SimError::Config(_)) => assert!(e.to_string().contains("table"), "{e}"),
        other => panic!("expected Config, got {:?}", other.err()),
    }
}
