//! Runs an exported policy on observations from stdin and writes its actions to stdout, both as
//! raw little-endian f32 rows: the Rust side of the torch parity test on the shipped skills
//! (tests/test_rust_inference.py).
//!
//!     act POLICY_DIR BATCH THREADS < obs.f32 > actions.f32

use std::io::{Read, Write};

use sb_blend::Policy;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let fail = |msg: String| -> ! {
        eprintln!("act: {msg}");
        std::process::exit(2)
    };
    if a.len() != 4 {
        fail("usage: act POLICY_DIR BATCH THREADS < obs.f32 > actions.f32".into());
    }
    let policy = Policy::load(&a[1]).unwrap_or_else(|e| fail(e.to_string()));
    let batch: usize = a[2].parse().unwrap_or_else(|_| fail(format!("BATCH {:?} is not a count", a[2])));
    let threads: usize = a[3].parse().unwrap_or_else(|_| fail(format!("THREADS {:?} is not a count", a[3])));
    let mut bytes = vec![];
    std::io::stdin().read_to_end(&mut bytes).unwrap_or_else(|e| fail(e.to_string()));
    let obs: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    if obs.len() != batch * policy.meta.obs_dim || bytes.len() % 4 != 0 {
        fail(format!("expected {batch} × {} f32 observations, got {} bytes", policy.meta.obs_dim, bytes.len()));
    }
    let mut out = vec![0.0f32; batch * policy.meta.action_dim];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap_or_else(|e| fail(e.to_string()));
    pool.install(|| policy.act(&obs, batch, &mut out));
    let raw: Vec<u8> = out.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::io::stdout().write_all(&raw).unwrap_or_else(|e| fail(e.to_string()));
}
