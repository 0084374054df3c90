//! Batched worlds: bit-identical results whatever the thread count, and per-env independence.

use sb_sim::{h1, BatchSim, SceneSpec, SimConfig};

use crate::common::{model, XorShift};

const ENVS: usize = 8;
const STEPS: usize = 100;

/// Every float of every world's state, as bits.
fn snapshot(sim: &BatchSim) -> Vec<u32> {
    let mut bits = vec![];
    for w in sim.worlds() {
        let b = w.base();
        let j = w.joints();
        let r = b.rotation;
        bits.extend(b.position.to_array().iter().map(|v| v.to_bits()));
        bits.extend([r.x, r.y, r.z, r.w].iter().map(|v| v.to_bits()));
        bits.extend(b.linvel_world.to_array().iter().map(|v| v.to_bits()));
        bits.extend(b.angvel_world.to_array().iter().map(|v| v.to_bits()));
        bits.extend(j.q.iter().chain(&j.qd).chain(&j.tau).map(|v| v.to_bits()));
    }
    bits
}

/// 100 policy steps of per-env pseudo-random actions (amplitude 0.5); the state after every step.
fn run(threads: usize) -> Vec<Vec<u32>> {
    let m = model();
    let mut sim = BatchSim::new(&m, &SimConfig::default(), &SceneSpec::empty(), ENVS, Some(threads)).unwrap();
    assert_eq!(sim.num_envs(), ENVS);
    assert_eq!(sim.num_threads(), threads);
    let mut rngs: Vec<XorShift> = (0..ENVS as u64).map(|i| XorShift::new(1000 + i)).collect();
    let mut trajectory = Vec::with_capacity(STEPS);
    for _ in 0..STEPS {
        let actions: Vec<f32> = rngs.iter_mut().flat_map(|r| r.action(0.5)).collect();
        sim.step_control(&actions).unwrap();
        trajectory.push(snapshot(&sim));
    }
    for w in sim.worlds() {
        assert!((w.time() - STEPS as f64 * 0.02).abs() < 1e-6, "time {}", w.time());
    }
    trajectory
}

fn first_difference(a: &[Vec<u32>], b: &[Vec<u32>]) -> Option<(usize, usize)> {
    a.iter().zip(b).enumerate().find_map(|(s, (x, y))| x.iter().zip(y).position(|(p, q)| p != q).map(|i| (s, i)))
}

#[test]
fn batch_is_bit_identical_across_thread_counts_and_runs() {
    let one = run(1);
    let two = run(2);
    let two_again = run(2);
    assert_eq!(first_difference(&one, &two), None, "1 vs 2 threads differ at (step, value index)");
    assert_eq!(first_difference(&two, &two_again), None, "two 2-thread runs differ at (step, value index)");
    assert!(one == two && two == two_again);

    // Not vacuous: the envs received different actions and ended in different states, and moved.
    let per_env = one[STEPS - 1].len() / ENVS;
    let last = &one[STEPS - 1];
    for e in 1..ENVS {
        assert_ne!(last[..per_env], last[e * per_env..(e + 1) * per_env], "env {e} equals env 0");
    }
    assert_ne!(one[0], one[STEPS - 1]);
}

#[test]
fn batch_worlds_match_single_worlds() {
    // Each batched world is exactly the world it would be on its own.
    let m = model();
    let cfg = SimConfig::default();
    let mut sim = BatchSim::new(&m, &cfg, &SceneSpec::empty(), 3, Some(2)).unwrap();
    let mut single: Vec<sb_sim::World> =
        (0..3).map(|_| sb_sim::World::new(&m, &cfg, &SceneSpec::empty()).unwrap()).collect();
    let mut rngs: Vec<XorShift> = (0..3).map(XorShift::new).collect();
    for _ in 0..30 {
        let actions: Vec<[f32; h1::NUM_JOINTS]> = rngs.iter_mut().map(|r| r.action(0.5)).collect();
        sim.step_control(&actions.concat()).unwrap();
        for (w, a) in single.iter_mut().zip(&actions) {
            w.set_action(a).unwrap();
            w.step_control();
        }
    }
    for (i, w) in single.iter().enumerate() {
        let b = sim.world(i).unwrap();
        assert_eq!(b.base(), w.base(), "env {i} base");
        assert_eq!(b.joints(), w.joints(), "env {i} joints");
    }
}

#[test]
fn par_for_each_visits_every_env_once_with_its_index() {
    let m = model();
    let mut sim = BatchSim::new(&m, &SimConfig::default(), &SceneSpec::empty(), 5, Some(2)).unwrap();
    sim.par_for_each(|i, w| {
        let mut init = w.default_init_state();
        init.base_position.x = i as f32;
        w.reset(&init);
    });
    for i in 0..5 {
        assert_eq!(sim.world(i).unwrap().base().position.x, i as f32);
    }
    // reset through the batch
    let mut init = sim.world(2).unwrap().default_init_state();
    init.base_position.y = 0.5;
    sim.reset(2, &init).unwrap();
    assert_eq!(sim.world(2).unwrap().base().position.y, 0.5);
    assert_eq!(sim.world(1).unwrap().base().position.y, 0.0);
}

/// The thread ids `par_for_each` ran on, for a batch of `worlds` on `threads`.
fn threads_used(worlds: usize, threads: usize) -> (usize, Vec<std::thread::ThreadId>) {
    let mut sim = BatchSim::new(&model(), &SimConfig::default(), &SceneSpec::empty(), worlds, Some(threads)).unwrap();
    let ids = std::sync::Mutex::new(vec![]);
    sim.par_for_each(|_, _| ids.lock().unwrap().push(std::thread::current().id()));
    (sim.num_threads(), ids.into_inner().unwrap())
}

#[test]
fn a_batch_with_nothing_to_parallelise_runs_on_the_callers_thread() {
    // One thread, or one world: a hand-off to a pool worker would only add two thread wake-ups
    // per step (about a whole physics step on an idle VM).
    let me = std::thread::current().id();
    for (worlds, threads) in [(4, 1), (1, 2)] {
        let (n, ids) = threads_used(worlds, threads);
        assert_eq!(n, 1, "{worlds} worlds on {threads} threads");
        assert_eq!(ids.len(), worlds);
        assert!(ids.iter().all(|&id| id == me), "{worlds} worlds on {threads} threads left the caller's thread");
    }
    // Two threads for several worlds: a pool, never the caller's thread.
    let (n, ids) = threads_used(8, 2);
    assert_eq!(n, 2);
    assert!(ids.iter().all(|&id| id != me));
    // More threads than worlds start only as many as there are worlds.
    assert_eq!(threads_used(2, 4).0, 2);
}
