//! sb-sim: the Unitree H1 humanoid on rapier3d reduced-coordinate multibodies.
//!
//! - [`robot`]: H1 facts and the URDF model,
//! - [`config`]: every simulator setting in one place,
//! - [`scene`]: tables, boxes and target markers,
//! - [`world`]: one world with PD control,
//! - [`batch`]: many independent worlds stepped in parallel ([`workers`]: on which threads),
//! - [`resources`]: memory and thread limits, checked before a batch is built,
//! - [`state`]: plain-data snapshots.

pub mod batch;
pub mod config;
pub mod envs;
pub mod error;
pub mod math;
pub mod resources;
pub mod robot;
pub mod scene;
pub mod state;
pub mod workers;
pub mod world;

pub use batch::BatchSim;
pub use config::{Gains, PdMode, SimConfig};
pub use error::{Result, SimError};
pub use rapier3d::math::{Pose, Rotation, Vector};
pub use robot::{h1, RobotModel};
pub use scene::SceneSpec;
pub use world::World;

/// The `assets/` folder (robot, shipped policies): `SKILLBLENDER_ASSETS` if set, else the one
/// found above the running executable (a binary inside a checkout, wherever it was built), else
/// the checkout this crate was compiled in.
pub fn assets_dir() -> std::path::PathBuf {
    if let Some(dir) = std::env::var_os("SKILLBLENDER_ASSETS") {
        return dir.into();
    }
    let found = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.ancestors().map(|a| a.join("assets")).find(|a| a.join("h1/h1.urdf").is_file()));
    found.unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets"))
}

/// Path of the shipped H1 URDF.
pub fn default_urdf_path() -> std::path::PathBuf {
    assets_dir().join("h1/h1.urdf")
}
