//! Settings study: which physics dt, substeps, PGS sweeps and PD variant give a faithful H1 at the
//! lowest cost? Every candidate runs the same four scenarios and is compared with a reference run
//! (rapier at dt 0.001 s, 8 substeps, explicit PD).
//!
//!     cargo run --release --example settings_study > docs/sim-settings-results.md

use std::time::Instant;

use sb_sim::{default_urdf_path, Gains, PdMode, RobotModel, SceneSpec, SimConfig, Vector, World};

#[derive(Clone, Copy)]
struct Candidate {
    dt: f32,
    substeps: usize,
    pgs: usize,
    pd: PdMode,
}

struct Scores {
    steps_per_s: f64,
    stand_z: f32,
    stand_drift: f32,
    stand_tilt: f32,
    stand_energy: f64,
    stood: bool,
    knee: Vec<f32>,
    elbow: Vec<f32>,
    fall_err: f32,
    box_dist: f32,
}

const SAMPLE_DT: f32 = 0.02;

fn config(c: Candidate, gains: Gains) -> SimConfig {
    SimConfig {
        dt: c.dt,
        solver_iterations: c.substeps,
        pgs_iterations: c.pgs,
        pd_mode: c.pd,
        decimation: 1,
        gains,
        ..SimConfig::default()
    }
}

fn steps(seconds: f32, dt: f32) -> usize {
    (seconds / dt).round() as usize
}

/// 10 s standing hold with the stiff gains.
fn stand(model: &RobotModel, c: Candidate) -> (f64, f32, f32, f32, f64, bool) {
    let cfg = config(c, Gains::stiff_standing());
    let mut w = World::new(model, &cfg, &SceneSpec::empty()).unwrap();
    let feet = [w.frame("left_ankle_link").unwrap(), w.frame("right_ankle_link").unwrap()];
    let start: Vec<Vector> = feet.iter().map(|f| w.frame_pose(*f).translation).collect();
    let (mut drift, mut tilt, mut energy) = (0.0f32, 0.0f32, 0.0f64);
    let n = steps(10.0, c.dt);
    let t0 = Instant::now();
    for _ in 0..n {
        w.step_physics();
        let j = w.joints();
        energy += j.tau.iter().zip(&j.qd).map(|(t, v)| (t * v).abs() as f64).sum::<f64>() * c.dt as f64;
        let b = w.base();
        tilt = tilt.max(b.rpy[0].abs().max(b.rpy[1].abs()));
        for (f, s) in feet.iter().zip(&start) {
            let p = w.frame_pose(*f).translation;
            drift = drift.max(((p - *s) * Vector::new(1.0, 1.0, 0.0)).length());
        }
    }
    let sps = n as f64 / t0.elapsed().as_secs_f64();
    let z = w.base().position.z;
    (sps, z, drift, tilt, energy, z > 0.9 && w.base().position.is_finite())
}

/// Pelvis pinned 2 m up, official gains; after 0.5 s the target of `joint` jumps by 0.5 rad.
/// Returns the joint angle sampled every 20 ms for 1 s after the jump.
fn step_response(model: &RobotModel, c: Candidate, joint: usize) -> Vec<f32> {
    let cfg = config(c, Gains::default());
    let mut w = World::new(model, &cfg, &SceneSpec::empty()).unwrap();
    w.set_base_fixed(true);
    let mut init = w.default_init_state();
    init.base_position.z = 2.0;
    w.reset(&init);
    for _ in 0..steps(0.5, c.dt) {
        w.step_physics();
    }
    let mut target = *w.joint_targets();
    target[joint] += 0.5;
    w.set_joint_targets(&target).unwrap();
    let per_sample = steps(SAMPLE_DT, c.dt);
    (0..steps(1.0, SAMPLE_DT))
        .map(|_| {
            for _ in 0..per_sample {
                w.step_physics();
            }
            w.joints().q[joint]
        })
        .collect()
}

/// Drop from 3 m for 0.5 s: pelvis drop against ½gt², mm.
fn free_fall(model: &RobotModel, c: Candidate) -> f32 {
    let cfg = config(c, Gains::stiff_standing());
    let mut w = World::new(model, &cfg, &SceneSpec::empty()).unwrap();
    let mut init = w.default_init_state();
    init.base_position.z = 3.0;
    w.reset(&init);
    let n = steps(0.5, c.dt);
    for _ in 0..n {
        w.step_physics();
    }
    let t = n as f32 * c.dt;
    let drop = 3.0 - w.base().position.z;
    (drop - 0.5 * 9.81 * t * t).abs() * 1000.0
}

/// A 1 kg box pushed at 2 m/s along the BoxPush table (μ = 1): distance slid in 1 s.
fn box_slide(model: &RobotModel, c: Candidate) -> f32 {
    let cfg = config(c, Gains::stiff_standing());
    let mut w = World::new(model, &cfg, &sb_sim::envs::scene_by_name("box_push").expect("the BoxPush scene")).unwrap();
    let b = w.object_index("box").unwrap();
    let start = Vector::new(0.7, -0.5, 1.05);
    w.set_object_pose(b, sb_sim::Pose::from_translation(start));
    for _ in 0..steps(0.2, c.dt) {
        w.step_physics(); // settle on the table
    }
    let x0 = w.object_pose(b).translation.x;
    w.set_object_velocity(b, Vector::new(2.0, 0.0, 0.0), Vector::ZERO);
    for _ in 0..steps(1.0, c.dt) {
        w.step_physics();
    }
    w.object_pose(b).translation.x - x0
}

fn run(model: &RobotModel, c: Candidate) -> Scores {
    let (steps_per_s, stand_z, stand_drift, stand_tilt, stand_energy, stood) = stand(model, c);
    Scores {
        steps_per_s,
        stand_z,
        stand_drift,
        stand_tilt,
        stand_energy,
        stood,
        knee: step_response(model, c, 3),
        elbow: step_response(model, c, 14),
        fall_err: free_fall(model, c),
        box_dist: box_slide(model, c),
    }
}

fn rms(a: &[f32], b: &[f32]) -> f32 {
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>() / a.len() as f32).sqrt()
}

fn main() {
    let model = RobotModel::load(default_urdf_path()).expect("shipped URDF");
    let reference = Candidate { dt: 0.001, substeps: 8, pgs: 1, pd: PdMode::Explicit };
    let r = run(&model, reference);
    let mut candidates = vec![];
    for pd in [PdMode::Explicit, PdMode::Motor] {
        for (dt, substeps) in
            [(0.005, 1), (0.005, 2), (0.005, 4), (0.01, 1), (0.01, 2), (0.02, 1), (0.02, 2), (0.02, 4)]
        {
            for pgs in [1, 4] {
                candidates.push(Candidate { dt, substeps, pgs, pd });
            }
        }
    }
    println!(
        "Reference: rapier dt 0.001 s, 8 substeps, explicit PD: standing z {:.4} m, drift {:.1} mm, \
              tilt {:.1} mrad, energy {:.1} J; free-fall error {:.2} mm; box slid {:.1} mm (Coulomb: {:.1} mm).\n",
        r.stand_z,
        r.stand_drift * 1e3,
        r.stand_tilt * 1e3,
        r.stand_energy,
        r.fall_err,
        r.box_dist * 1e3,
        2.0f32 * 2.0 / (2.0 * 9.81) * 1e3
    );
    println!("| dt (s) | substeps | PGS | PD | physics steps/s | policy steps/s (50 Hz) | stands | Δz stand (mm) | foot drift (mm) | max tilt (mrad) | energy 10 s (J) | knee RMS (mrad) | elbow RMS (mrad) | free fall (mm) | box slide Δ (mm) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for c in candidates {
        let s = run(&model, c);
        let decimation = (0.02 / c.dt).round() as f64;
        println!(
            "| {} | {} | {} | {} | {:.0} | {:.0} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {:.1} |",
            c.dt, c.substeps, c.pgs, c.pd, s.steps_per_s, s.steps_per_s / decimation,
            if s.stood { "yes" } else { "**no**" },
            (s.stand_z - r.stand_z).abs() * 1e3, s.stand_drift * 1e3, s.stand_tilt * 1e3, s.stand_energy,
            rms(&s.knee, &r.knee) * 1e3, rms(&s.elbow, &r.elbow) * 1e3, s.fall_err,
            (s.box_dist - r.box_dist).abs() * 1e3,
        );
    }
}
