//! Heap allocations per steady-state env step, and where they come from: a counting global
//! allocator around the system one. With `--sites N` it also captures a backtrace at each
//! allocation of a few steps and prints the N most frequent call sites.
//!
//!     cargo run --release --example alloc_probe -- [env] [num_envs] [--sites N]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use sb_sim::envs::{EnvConfig, EnvKind, OwnedBuffers, VecEnv};
use sb_sim::{default_urdf_path, RobotModel};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);
static TRACE: AtomicBool = AtomicBool::new(false);
static SITES: Mutex<Option<HashMap<String, usize>>> = Mutex::new(None);
thread_local!(static INSIDE: Cell<bool> = const { Cell::new(false) });

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(l.size(), Ordering::Relaxed);
        if TRACE.load(Ordering::Relaxed) && !INSIDE.with(|c| c.replace(true)) {
            let bt = std::backtrace::Backtrace::force_capture().to_string();
            // The first two frames outside the allocator, std and nalgebra's storage plumbing.
            let site = bt
                .lines()
                .filter(|l| l.trim_start().chars().next().is_some_and(|c| c.is_ascii_digit()))
                .map(|l| l.split_once(": ").map_or(l, |x| x.1).trim().to_string())
                .filter(|f| {
                    ![
                        "alloc_probe::",
                        "alloc::",
                        "std::",
                        "core::",
                        "<alloc",
                        "<core",
                        "<T as alloc",
                        "__rust",
                        "nalgebra::base",
                        "<nalgebra::base",
                        "backtrace",
                    ]
                    .iter()
                    .any(|p| f.starts_with(p))
                })
                .take(2)
                .collect::<Vec<_>>()
                .join("  ←  ");
            *SITES.lock().unwrap().get_or_insert_with(HashMap::new).entry(site).or_default() += 1;
            INSIDE.with(|c| c.set(false));
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(n, Ordering::Relaxed);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let kind = EnvKind::from_name(a.get(1).map_or("h1_walking", |s| s)).expect("env name");
    let n: usize = a.get(2).map_or(8, |s| s.parse().expect("num_envs"));
    let sites: usize =
        a.iter().position(|x| x == "--sites").and_then(|i| a.get(i + 1)).map_or(0, |s| s.parse().unwrap());
    let model = RobotModel::load(default_urdf_path()).unwrap();
    let mut env = VecEnv::new(&model, kind, &EnvConfig::for_env(kind), n, 0, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    let mut b = bufs.view();
    env.reset(&mut b).unwrap();
    let actions = vec![0.0f32; n * 19];
    for _ in 0..200 {
        env.step(&actions, &mut b).unwrap(); // warm up: buffers reach their steady sizes
    }
    let steps = 200;
    let (a0, b0) = (ALLOCS.load(Ordering::Relaxed), BYTES.load(Ordering::Relaxed));
    for _ in 0..steps {
        env.step(&actions, &mut b).unwrap();
    }
    let (da, db) = (ALLOCS.load(Ordering::Relaxed) - a0, BYTES.load(Ordering::Relaxed) - b0);
    let per = (steps * n) as f64;
    println!(
        "{} × {n} envs: {:.1} allocations and {:.0} bytes per env step (policy step)",
        kind.name(),
        da as f64 / per,
        db as f64 / per
    );
    if sites > 0 {
        TRACE.store(true, Ordering::Relaxed);
        for _ in 0..2 {
            env.step(&actions, &mut b).unwrap();
        }
        TRACE.store(false, Ordering::Relaxed);
        let mut v: Vec<_> = SITES.lock().unwrap().take().unwrap_or_default().into_iter().collect();
        v.sort_by_key(|x| std::cmp::Reverse(x.1));
        // Which crate's code asked for the memory (the allocating frame, first of each site).
        let mut by_crate: Vec<(&str, usize)> = ["sb_sim", "rapier3d", "parry3d", "nalgebra"].map(|c| (c, 0)).to_vec();
        let mut other = 0;
        for (site, count) in &v {
            let first = site.split("  ←  ").next().unwrap_or("");
            match by_crate.iter_mut().find(|(c, _)| first.contains(&format!("{c}::"))) {
                Some((_, n)) => *n += count,
                None => other += count,
            }
        }
        let per_step = |c: usize| c as f64 / (2 * n) as f64;
        let summary: Vec<String> = by_crate.iter().map(|(c, k)| format!("{c} {:.1}", per_step(*k))).collect();
        println!("allocating code, per env step: {}, other {:.1}", summary.join(", "), per_step(other));
        for (site, count) in v.into_iter().take(sites) {
            println!("{:>8.1} / env step  {site}", count as f64 / (2 * n) as f64);
        }
    }
}
