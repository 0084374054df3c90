//! Many independent worlds stepped in parallel. Worlds share nothing, so results are
//! bit-identical whatever the thread count.

use crate::config::SimConfig;
use crate::error::{Result, SimError};
use crate::robot::h1::NUM_JOINTS;
use crate::robot::RobotModel;
use crate::scene::SceneSpec;
use crate::state::InitState;
use crate::workers::Workers;
use crate::world::World;

pub struct BatchSim {
    worlds: Vec<World>,
    workers: Workers,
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
        let workers = Workers::new(threads, num_envs)?;
        let worlds = workers.build(num_envs, |_| World::new(model, cfg, scene))?;
        Ok(Self { worlds, workers })
    }

    pub fn num_envs(&self) -> usize {
        self.worlds.len()
    }

    pub fn num_threads(&self) -> usize {
        self.workers.num_threads()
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
        self.workers.for_each(&mut self.worlds, |i, w| {
            w.set_action(&actions[i * NUM_JOINTS..(i + 1) * NUM_JOINTS]).expect("checked above");
            w.step_control();
        });
        Ok(())
    }

    /// Runs `f` on every world in parallel (env index, world).
    pub fn par_for_each<F>(&mut self, f: F)
    where
        F: Fn(usize, &mut World) + Sync + Send,
    {
        self.workers.for_each(&mut self.worlds, f);
    }
}
