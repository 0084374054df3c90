//! The BoxPush scene: a table, a 1 kg box and a non-colliding goal marker.

use sb_sim::{Gains, Pose, Vector, World};

use crate::common::{config, model, steps, G};

fn box_world() -> World {
    World::new(&model(), &config(Gains::stiff_standing()), &sb_sim::envs::scene_by_name("box_push").unwrap()).unwrap()
}

fn involves(pairs: &[(String, String)], name: &str) -> bool {
    pairs.iter().any(|(a, b)| a == name || b == name)
}

#[test]
fn box_rests_on_the_table_and_the_goal_never_moves_or_touches() {
    let mut w = box_world();
    let (table, cube, goal) =
        (w.object_index("table").unwrap(), w.object_index("box").unwrap(), w.object_index("goal").unwrap());
    assert_eq!(w.objects().len(), 3);
    assert!(w.objects()[goal].body.is_none(), "the goal marker must have no body");
    let goal_pose = w.object_pose(goal);
    let table_pose = w.object_pose(table);
    let dt = w.config().dt;
    for i in 0..steps(1.0, dt) {
        w.step_physics();
        let pairs = w.touching_pairs();
        assert!(!involves(&pairs, "goal"), "goal in touching pairs at step {i}: {pairs:?}");
        assert_eq!(w.object_pose(goal), goal_pose, "goal moved at step {i}");
        assert_eq!(w.object_linvel(goal), Vector::ZERO);
        assert_eq!(w.object_contact(goal).force, Vector::ZERO);
        assert_eq!(w.object_pose(table), table_pose, "table moved at step {i}");
    }
    let p = w.object_pose(cube).translation;
    assert!((p.z - 1.05).abs() < 0.01, "box at z = {} after 1 s", p.z);
    assert!((p.x - 0.6).abs() < 0.01 && p.y.abs() < 0.01, "box wandered to {p:?}");
    assert!(w.object_linvel(cube).length() < 0.01, "box still moving: {:?}", w.object_linvel(cube));
    let pairs = crate::common::normalised_pairs(&w.touching_pairs());
    assert!(pairs.contains(&("box".to_string(), "table".to_string())), "{pairs:?}");
    // Nothing but the table touches the box (the robot stands well away).
    assert_eq!(pairs.iter().filter(|(a, b)| a == "box" || b == "box").count(), 1, "{pairs:?}");

    // The table carries the box's weight.
    let on_box = w.object_contact(cube).force;
    let mass = 1.0;
    assert!((on_box.z - mass * G).abs() < 0.1 * mass * G, "contact force on the box {on_box:?}");
    assert!(on_box.x.abs() < 0.5 && on_box.y.abs() < 0.5, "{on_box:?}");
    let on_table = w.object_contact(table).force;
    assert!((on_table + on_box).length() < 1e-3, "table {on_table:?} vs box {on_box:?}");
}

#[test]
fn sliding_box_stops_by_coulomb_friction() {
    let mut w = box_world();
    let cube = w.object_index("box").unwrap();
    let dt = w.config().dt;
    for _ in 0..steps(0.5, dt) {
        w.step_physics();
    }
    let start = w.object_pose(cube).translation;
    w.set_object_velocity(cube, Vector::new(2.0, 0.0, 0.0), Vector::ZERO);
    assert_eq!(w.object_linvel(cube), Vector::new(2.0, 0.0, 0.0));
    for _ in 0..steps(0.1, dt) {
        w.step_physics();
    }
    // Friction μ = 1·1 decelerates at about μg.
    let decel = (2.0 - w.object_linvel(cube).x) / 0.1;
    assert!((0.7 * G..=1.4 * G).contains(&decel), "deceleration {decel} m/s² over the first 0.1 s");
    for _ in 0..steps(1.4, dt) {
        w.step_physics();
    }
    // A cube with μ = 1 sits exactly at the tipping threshold (μ = half-width / half-height), so
    // it may roll over onto another face while it stops; it still ends at rest on the table top.
    let end = w.object_pose(cube);
    let slid = end.translation.x - start.x;
    // v²/(2μg) = 0.204 m.
    assert!((0.15..=0.30).contains(&slid), "box slid {slid} m (Coulomb: 0.204 m)");
    assert!(w.object_linvel(cube).length() < 0.01, "box still moving: {:?}", w.object_linvel(cube));
    assert!((end.translation.z - 1.05).abs() < 0.01, "box left the table top: {:?}", end.translation);
    assert!((end.translation.y - start.y).abs() < 0.02, "sideways drift {:?}", end.translation);
    let resting = w.object_contact(cube).force.z;
    assert!((resting - G).abs() < 0.1 * G, "contact force on the stopped box {resting}");
}

#[test]
fn objects_can_be_moved() {
    let mut w = box_world();
    let (cube, goal) = (w.object_index("box").unwrap(), w.object_index("goal").unwrap());
    let target = Pose::from_translation(Vector::new(1.2, 0.3, 1.05));
    w.set_object_pose(cube, target);
    w.set_object_pose(goal, Pose::from_translation(Vector::new(1.0, -0.3, 1.05)));
    assert_eq!(w.object_pose(cube), target);
    assert_eq!(w.object_linvel(cube), Vector::ZERO);
    assert_eq!(w.object_pose(goal).translation, Vector::new(1.0, -0.3, 1.05));
    for _ in 0..steps(0.5, w.config().dt) {
        w.step_physics();
    }
    let p = w.object_pose(cube).translation;
    assert!((p - target.translation).length() < 0.01, "box at {p:?} after the move");
    assert_eq!(w.object_pose(goal).translation, Vector::new(1.0, -0.3, 1.05));
}
