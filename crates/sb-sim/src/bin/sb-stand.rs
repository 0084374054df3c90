//! Standing demo: drops the H1 onto the floor in its default pose, holds the PD targets and prints
//! what happened (height, tilt, torques, energy, contacts, speed).

use std::time::Instant;

use clap::Parser;
use sb_sim::{default_urdf_path, Gains, PdMode, RobotModel, SimConfig, World};

#[derive(Parser)]
#[command(about = "Hold the H1 standing with PD control and report height, tilt, torque and energy.")]
struct Args {
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    seconds: f32,
    /// Use the official SkillBlender gains instead of the stiff standing gains. Without a policy
    /// the robot then sags and sits down; that is expected.
    #[arg(long)]
    spec_gains: bool,
    /// Override the physics step (s); default: the chosen setting.
    #[arg(long)]
    dt: Option<f32>,
    /// Override the solver iterations.
    #[arg(long)]
    iterations: Option<usize>,
    /// PD variant: explicit or motor.
    #[arg(long)]
    pd: Option<PdMode>,
    /// Robot file.
    #[arg(long)]
    urdf: Option<std::path::PathBuf>,
    /// Scene: empty or box_push.
    #[arg(long, default_value = "empty")]
    scene: String,
}

fn main() {
    let args = Args::parse();
    if let Err(e) = run(args) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run(args: Args) -> Result<(), Box<dyn std::error::Error>> {
    let mut cfg = SimConfig::default();
    if !args.spec_gains {
        cfg.gains = Gains::stiff_standing();
    }
    if let Some(dt) = args.dt {
        cfg.dt = dt;
        cfg.decimation = ((0.02 / dt).round() as usize).max(1);
    }
    if let Some(it) = args.iterations {
        cfg.solver_iterations = it;
    }
    if let Some(pd) = args.pd {
        cfg.pd_mode = pd;
    }
    let scene = sb_sim::envs::scene_by_name(&args.scene).ok_or_else(|| {
        format!(
            "unknown scene `{}` (known: {:?})",
            args.scene,
            sb_sim::envs::scenes().into_iter().map(|s| s.name).collect::<Vec<_>>()
        )
    })?;
    let model = RobotModel::load(args.urdf.unwrap_or_else(default_urdf_path))?;
    let mut world = World::new(&model, &cfg, &scene)?;
    println!(
        "H1: {} links, {:.2} kg; dt {} s × {} substeps, policy {:.0} Hz, PD {}",
        world.robot().bodies.len(),
        model.total_mass,
        cfg.dt,
        cfg.solver_iterations,
        1.0 / cfg.policy_dt(),
        cfg.pd_mode
    );
    let feet = [world.frame("left_ankle_link")?, world.frame("right_ankle_link")?];
    let steps = (args.seconds / cfg.dt).round() as usize;
    let (mut energy, mut max_tau, mut max_tilt) = (0.0f64, 0.0f32, 0.0f32);
    let start = Instant::now();
    println!("{:>6} {:>8} {:>8} {:>8} {:>10}", "t (s)", "z (m)", "roll", "pitch", "feet Fz (N)");
    for i in 1..=steps {
        world.step_physics();
        let j = world.joints();
        energy += j.tau.iter().zip(&j.qd).map(|(t, v)| (t * v).abs() as f64).sum::<f64>() * cfg.dt as f64;
        max_tau = j.tau.iter().fold(max_tau, |m, t| m.max(t.abs()));
        let b = world.base();
        max_tilt = max_tilt.max(b.rpy[0].abs().max(b.rpy[1].abs()));
        let t = i as f32 * cfg.dt;
        if i == 1 || (t - t.round()).abs() < cfg.dt / 2.0 {
            let fz: f32 = feet.iter().map(|f| world.link_contact(*f).force.z).sum();
            println!("{t:6.2} {:8.4} {:8.4} {:8.4} {fz:10.1}", b.position.z, b.rpy[0], b.rpy[1]);
        }
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "final height {:.4} m, max |roll|,|pitch| {:.4} rad, max |τ| {:.1} N·m, Σ|τ·q̇|dt {:.1} J",
        world.base().position.z,
        max_tilt,
        max_tau,
        energy
    );
    println!("{steps} physics steps in {wall:.3} s: {:.0} steps/s on one core", steps as f64 / wall);
    Ok(())
}
