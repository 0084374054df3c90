//! Throughput of the batched simulator: physics and policy steps/s for 1, 8, 64 worlds on 1 and 2
//! threads at the chosen settings. Prints one JSON record per line (median, min, max of repeats).
//! Driven side by side with MuJoCo by `bench/sim_vs_mujoco.py`.
//!
//!     cargo run --release --example sim_bench -- [--repeats 5] [--seconds 1.5]
//!         [--worlds 1,8,64] [--threads 1,2] [--scene empty|box_push] [--implicit-coriolis]

use std::time::Instant;

use sb_sim::{default_urdf_path, h1::NUM_JOINTS, BatchSim, RobotModel, SimConfig};

fn arg(name: &str, default: f64) -> f64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).map_or(default, |v| v.parse().unwrap())
}

fn list(name: &str, default: &[usize]) -> Vec<usize> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map_or(default.to_vec(), |v| v.split(',').map(|x| x.parse().unwrap()).collect())
}

fn main() {
    let repeats = arg("--repeats", 5.0) as usize;
    let seconds = arg("--seconds", 1.5);
    let args: Vec<String> = std::env::args().collect();
    let scene_name = args.iter().position(|a| a == "--scene").and_then(|i| args.get(i + 1)).map_or("empty", |s| s);
    let scene = sb_sim::envs::scene_by_name(scene_name).expect("scene name");
    let model = RobotModel::load(default_urdf_path()).expect("shipped URDF");
    // Stock rapier (a `--cfg stock_rapier` build) always integrates them implicitly.
    let implicit_coriolis = cfg!(stock_rapier) || args.iter().any(|a| a == "--implicit-coriolis");
    let cfg = SimConfig { implicit_coriolis, ..SimConfig::default() };
    // Same protocol as the MuJoCo side: hold the default pose, reset every simulated second.
    let episode = (1.0 / cfg.policy_dt()).round() as usize;
    for threads in list("--threads", &[1, 2]) {
        for worlds in list("--worlds", &[1, 8, 64]) {
            let mut sim = BatchSim::new(&model, &cfg, &scene, worlds, Some(threads)).unwrap();
            let actions = vec![0.0f32; worlds * NUM_JOINTS];
            let mut rates = vec![];
            for _ in 0..repeats {
                let (mut n, t0) = (0usize, Instant::now());
                while t0.elapsed().as_secs_f64() < seconds {
                    for _ in 0..episode {
                        sim.step_control(&actions).unwrap();
                    }
                    n += episode;
                    sim.par_for_each(|_, w| w.reset(&w.default_init_state()));
                }
                rates.push((n * worlds) as f64 / t0.elapsed().as_secs_f64());
            }
            rates.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let d = cfg.decimation as f64;
            println!(
                "{{\"engine\":\"rapier\",\"scene\":\"{scene_name}\",\"implicit_coriolis\":{implicit_coriolis},\"dt\":{},\"threads\":{threads},\"worlds\":{worlds},\"policy_steps_per_s_median\":{:.1},\"policy_min\":{:.1},\"policy_max\":{:.1},\"steps_per_s_median\":{:.1},\"min\":{:.1},\"max\":{:.1}}}",
                cfg.dt, rates[repeats / 2], rates[0], rates[repeats - 1],
                rates[repeats / 2] * d, rates[0] * d, rates[repeats - 1] * d
            );
        }
    }
}
