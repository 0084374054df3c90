//! Where a batch's per-world work runs: a dedicated rayon pool, or the caller's own thread.
//!
//! With one thread, or one world, nothing can run in parallel, and handing each step to a pool
//! worker costs two thread wake-ups (the worker's, then the caller's). On a VM whose other cores
//! are idle that measured about as long as the H1's whole physics step (`sim_bench`, one world,
//! one thread: 5.9k steps/s through a one-thread pool, 9.9k with the other core kept busy), so
//! such a batch runs inline instead. Each world's arithmetic is the same either way: results stay
//! bit-identical across thread counts.

use rayon::prelude::*;

use crate::error::{Result, SimError};

pub struct Workers {
    /// `None`: run on the caller's thread.
    pool: Option<rayon::ThreadPool>,
}

impl Workers {
    /// Workers for `items` independent worlds or envs; `threads = None` uses every core. More
    /// threads than items would idle, so at most `items` are started.
    pub fn new(threads: Option<usize>, items: usize) -> Result<Self> {
        if threads == Some(0) {
            return Err(SimError::Config("threads must be ≥ 1".into()));
        }
        if let Some(t) = threads {
            crate::resources::check_threads(t)?;
        }
        let wanted = threads.unwrap_or_else(crate::resources::cores).min(items.max(1));
        if wanted == 1 {
            return Ok(Self { pool: None });
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(wanted)
            .thread_name(|i| format!("sb-sim-{i}"))
            .build()
            .map_err(|e| SimError::Config(format!("cannot start the thread pool: {e}")))?;
        Ok(Self { pool: Some(pool) })
    }

    /// Threads the work runs on (1 when inline).
    pub fn num_threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// The pool to run parallel iterators in, or `None` to iterate on the caller's thread.
    pub fn pool(&self) -> Option<&rayon::ThreadPool> {
        self.pool.as_ref()
    }

    /// `f(i, item)` for every item.
    pub fn for_each<T: Send>(&self, items: &mut [T], f: impl Fn(usize, &mut T) + Sync + Send) {
        match &self.pool {
            Some(pool) => pool.install(|| items.par_iter_mut().enumerate().for_each(|(i, t)| f(i, t))),
            None => items.iter_mut().enumerate().for_each(|(i, t)| f(i, t)),
        }
    }

    /// `[f(0), …, f(n − 1)]`, or the first error.
    pub fn build<T: Send>(&self, n: usize, f: impl Fn(usize) -> Result<T> + Sync + Send) -> Result<Vec<T>> {
        match &self.pool {
            Some(pool) => pool.install(|| (0..n).into_par_iter().map(f).collect()),
            None => (0..n).map(f).collect(),
        }
    }
}
