//! Physics cross-check against MuJoCo, our side: four short experiments on the H1 at the env's
//! settings, printed as one JSON object of time series sampled every policy step (0.02 s).
//! `bench/physics_crosscheck.py` runs the same experiments in MuJoCo on the same URDF and compares.
//!
//! - `standing`: stiff standing gains (`Gains::stiff_standing`), 3 s: pelvis height and tilt.
//! - `free_fall`: released at 3 m, default gains holding the default pose, 0.4 s: pelvis height.
//! - `pd_step`: pelvis pinned at 2 m, default gains, left knee and left elbow targets +0.4 rad at
//!   t = 0, 1.5 s: both joint angles.
//! - `passive_fall`: all gains zero, released from standing, 1.5 s: pelvis height.
//!
//!     cargo run --release --example crosscheck

use sb_sim::{default_urdf_path, h1, Gains, RobotModel, SceneSpec, SimConfig, World};

fn series(name: &str, v: &[f32]) -> String {
    let body: Vec<String> = v.iter().map(|x| format!("{x:.5}")).collect();
    format!("\"{name}\":[{}]", body.join(","))
}

fn joint(name: &str) -> usize {
    h1::JOINT_NAMES.iter().position(|n| *n == name).expect("H1 joint")
}

/// Runs `seconds` of physics, recording `probe` after every policy step.
fn record<const N: usize>(
    w: &mut World,
    cfg: &SimConfig,
    seconds: f32,
    probe: impl Fn(&World) -> [f32; N],
) -> Vec<Vec<f32>> {
    let mut out = vec![vec![]; N];
    for _ in 0..(seconds / cfg.policy_dt()).round() as usize {
        for _ in 0..cfg.decimation {
            w.step_physics();
        }
        for (o, x) in out.iter_mut().zip(probe(w)) {
            o.push(x);
        }
    }
    out
}

fn main() {
    let model = RobotModel::load(default_urdf_path()).expect("shipped URDF");
    let scene = SceneSpec::empty();
    let mut parts = vec![];

    let cfg = SimConfig { gains: Gains::stiff_standing(), ..SimConfig::default() };
    let mut w = World::new(&model, &cfg, &scene).expect("world");
    w.reset(&w.default_init_state());
    let z0 = w.base().position.z;
    let s = record(&mut w, &cfg, 3.0, |w| {
        let b = w.base();
        [b.position.z, b.rpy[0].hypot(b.rpy[1])]
    });
    parts.push(format!("\"standing\":{{\"z0\":{z0:.5},{},{}}}", series("z", &s[0]), series("tilt", &s[1])));

    let cfg = SimConfig::default();
    let mut w = World::new(&model, &cfg, &scene).expect("world");
    let mut init = w.default_init_state();
    init.base_position.z = 3.0;
    w.reset(&init);
    let s = record(&mut w, &cfg, 0.4, |w| [w.base().position.z]);
    parts.push(format!("\"free_fall\":{{\"z0\":3.0,{}}}", series("z", &s[0])));

    let mut w = World::new(&model, &cfg, &scene).expect("world");
    w.set_base_fixed(true);
    let mut init = w.default_init_state();
    init.base_position.z = 2.0;
    w.reset(&init);
    let (knee, elbow) = (joint("left_knee_joint"), joint("left_elbow_joint"));
    let mut target = *w.joint_targets();
    let q0 = [target[knee], target[elbow]];
    target[knee] += 0.4;
    target[elbow] += 0.4;
    w.set_joint_targets(&target).expect("targets");
    let s = record(&mut w, &cfg, 1.5, |w| {
        let q = w.joints().q;
        [q[knee], q[elbow]]
    });
    parts.push(format!(
        "\"pd_step\":{{\"q0\":[{:.5},{:.5}],\"step\":0.4,{},{}}}",
        q0[0],
        q0[1],
        series("knee", &s[0]),
        series("elbow", &s[1])
    ));

    let zero = Gains { kp: [0.0; h1::NUM_JOINTS], kd: [0.0; h1::NUM_JOINTS], ..Gains::default() };
    let cfg = SimConfig { gains: zero, ..SimConfig::default() };
    let mut w = World::new(&model, &cfg, &scene).expect("world");
    w.reset(&w.default_init_state());
    let z0 = w.base().position.z;
    let s = record(&mut w, &cfg, 1.5, |w| [w.base().position.z]);
    parts.push(format!("\"passive_fall\":{{\"z0\":{z0:.5},{}}}", series("z", &s[0])));

    let c = SimConfig::default();
    println!(
        "{{\"dt\":{},\"substeps\":{},\"policy_dt\":{},\"armature\":{},\"joint_damping\":{},{}}}",
        c.dt,
        c.solver_iterations,
        c.policy_dt(),
        c.armature,
        c.joint_damping,
        parts.join(",")
    );
}
