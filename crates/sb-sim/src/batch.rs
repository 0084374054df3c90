//! Many independent worlds stepped in parallel. Worlds share nothing, so results are
//! bit-identical whatever the thread count.

use rayon::prelude::*;

use crate::config::SimConfig;
use crate::error::{Result, SimError};
use crate::robot::h1::NUM_JOINTS;
use crate::robot::RobotModel;
use crate::scene::SceneSpec;
use crate::state::InitState;
use crate::world::World;

pub struct BatchSim {
    worlds: Vec<World>,
    pool: rayon::ThreadPool,
}

impl BatchSim {
    /// `threads = None` uses every core.
    pub fn new(
        model: &RobotModel,
        cfg: &SimConfig,
        scene: &SceneSpec,
        num_envs: usize,
        threads: Option<usize>,
    ) -> Result<Self> {
        if num_envs == 0 {
            return Err(SimError::Config("num_envs must be ≥ 1".into()));
        }
        crate::resources::check_memory(&format!("{num_envs} worlds"), num_envs, crate::resources::ENV_BYTES)?;
        let pool = thread_pool(threads)?;
        let worlds = pool.install(|| {
            (0..num_envs).into_par_iter().map(|_| World::new(model, cfg, scene)).collect::<Result<Vec<_>>>()
        })?;
        Ok(Self { worlds, pool })
    }

    pub fn num_envs(&self) -> usize {
        self.worlds.len()
    }

    pub fn num_threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    pub fn world(&self, i: usize) -> Result<&World> {
        let n = self.worlds.len();
        self.worlds.get(i).ok_or(SimError::EnvIndex { index: i, num_envs: n })
    }

    pub fn world_mut(&mut self, i: usize) -> Result<&mut World> {
        let n = self.worlds.len();
        self.worlds.get_mut(i).ok_or(SimError::EnvIndex { index: i, num_envs: n })
    }

    pub fn worlds(&self) -> &[World] {
        &self.worlds
    }

    pub fn reset(&mut self, i: usize, init: &InitState) -> Result<()> {
        self.world_mut(i)?.reset(init);
        Ok(())
    }

    /// One policy step for every world. `actions` is row-major (num_envs × 19). Checked before
    /// anything moves: a bad action steps nothing.
    pub fn step_control(&mut self, actions: &[f32]) -> Result<()> {
        let expected = self.worlds.len() * NUM_JOINTS;
        if actions.len() != expected {
            return Err(SimError::Length { what: "actions", expected, got: actions.len() });
        }
        if let Some(index) = actions.iter().position(|a| !a.is_finite()) {
            return Err(SimError::NonFinite { what: "actions", index });
        }
        self.pool.install(|| {
            self.worlds.par_iter_mut().zip(actions.par_chunks(NUM_JOINTS)).for_each(|(w, a)| {
                w.set_action(a).expect("checked above");
                w.step_control();
            })
        });
        Ok(())
    }

    /// Runs `f` on every world in parallel (env index, world).
    pub fn par_for_each<F>(&mut self, f: F)
    where
        F: Fn(usize, &mut World) + Sync + Send,
    {
        self.pool.install(|| self.worlds.par_iter_mut().enumerate().for_each(|(i, w)| f(i, w)));
    }
}

/// A dedicated pool, so several simulators (or a caller's own rayon work) never fight over the
/// global one.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    if threads == Some(0) {
        return Err(SimError::Config("threads must be ≥ 1".into()));
    }
    if let Some(t) = threads {
        crate::resources::check_threads(t)?;
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .thread_name(|i| format!("sb-sim-{i}"))
        .build()
        .map_err(|e| SimError::Config(format!("cannot start the thread pool: {e}")))
}
