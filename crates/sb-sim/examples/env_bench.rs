//! Raw Rust throughput of a skill env (policy steps/s with zero actions), the baseline for the
//! Python binding's overhead.
//!
//!     cargo run --release --example env_bench -- [env] [num_envs] [threads] [seconds]

use std::time::Instant;

use sb_sim::envs::{EnvConfig, EnvKind, OwnedBuffers, VecEnv};
use sb_sim::{default_urdf_path, RobotModel};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let skill = EnvKind::from_name(a.get(1).map_or("h1_reaching", |s| s)).expect("env name");
    let n: usize = a.get(2).map_or(64, |s| s.parse().unwrap());
    let threads: usize = a.get(3).map_or(2, |s| s.parse().unwrap());
    let seconds: f64 = a.get(4).map_or(3.0, |s| s.parse().unwrap());
    let model = RobotModel::load(default_urdf_path()).unwrap();
    let mut env = VecEnv::new(&model, skill, &EnvConfig::for_env(skill), n, 0, Some(threads)).unwrap();
    let nt = skill.rewards().len();
    let mut bufs = OwnedBuffers::for_env(&env);
    let mut b = bufs.view();
    env.reset(&mut b).unwrap();
    let actions = vec![0.0f32; n * 19];
    let (mut steps, mut reward, mut dones) = (0usize, 0.0f64, 0.0f64);
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        env.step(&actions, &mut b).unwrap();
        steps += n;
        reward += b.rewards.iter().map(|&x| x as f64).sum::<f64>();
        dones += b.dones.iter().map(|&x| x as f64).sum::<f64>();
    }
    let el = start.elapsed().as_secs_f64();
    println!(
        "{} × {n} envs, {threads} threads: {:.0} env steps/s; mean reward {:.4}/step, {:.0} episodes ended",
        skill.name(),
        steps as f64 / el,
        reward / steps as f64,
        dones
    );
    let names = env.reward_names();
    for (k, name) in names.iter().enumerate() {
        let m: f32 = (0..n).map(|i| b.terms[i * nt + k]).sum::<f32>() / n as f32;
        println!("  {name:>22}: {m:+.5}");
    }
}
