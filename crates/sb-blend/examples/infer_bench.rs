//! Rust inference timing of an exported policy at given batch sizes, one JSON line per batch:
//! the Rust half of `bench/inference.py` (which times torch on the same weights in the same run).
//!
//!     cargo run --release -p sb-blend --example infer_bench -- POLICY_DIR THREADS REPEATS BATCH...

use std::time::Instant;

use sb_blend::Policy;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        eprintln!("usage: infer_bench POLICY_DIR THREADS REPEATS BATCH...");
        std::process::exit(2);
    }
    let policy = Policy::load(&a[1]).unwrap_or_else(|e| {
        eprintln!("infer_bench: {e}");
        std::process::exit(2)
    });
    let threads: usize = a[2].parse().expect("threads");
    let repeats: usize = a[3].parse().expect("repeats");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let (d, o) = (policy.meta.obs_dim, policy.meta.action_dim);
    for batch in a[4..].iter().map(|b| b.parse::<usize>().expect("batch")) {
        let obs: Vec<f32> = (0..batch * d).map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0).collect();
        let mut out = vec![0.0f32; batch * o];
        // Calls per repeat: about 0.2 s of work, at least 3.
        let once = {
            let t = Instant::now();
            pool.install(|| policy.act(&obs, batch, &mut out));
            t.elapsed().as_secs_f64()
        };
        let calls = ((0.2 / once.max(1e-7)) as usize).clamp(3, 200_000);
        let mut us = vec![];
        for _ in 0..repeats {
            let t = Instant::now();
            pool.install(|| {
                for _ in 0..calls {
                    policy.act(&obs, batch, &mut out);
                }
            });
            us.push(t.elapsed().as_secs_f64() / calls as f64 * 1e6);
        }
        println!(
            "{{\"batch\": {batch}, \"threads\": {threads}, \"us_per_call\": {us:?}, \"checksum\": {}}}",
            out.iter().sum::<f32>()
        );
    }
}
