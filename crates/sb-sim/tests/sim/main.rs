//! Integration tests of sb-sim, by topic. They form a single test binary on purpose: under
//! `cargo test --release` every test binary costs a fat-LTO link (about 30 s each on 2 cores).
//!
//! - [`model`]: joint names and order, masses, limits, torque limits, link frames;
//! - [`physics`]: contacts at rest, free fall, standing;
//! - [`control`]: PD control (explicit and motor), torque clipping, action mapping;
//! - [`batch`]: bit-identical batched worlds whatever the thread count;
//! - [`reset`]: resets land where asked and behave like fresh worlds;
//! - [`env`]: `Env`/`VecEnv` buffer contracts, determinism, held goals, autoreset, hand-over starts;
//! - [`errors`]: every user mistake is a `SimError`, never a panic;
//! - [`scene`]: the BoxPush table, box and goal marker.

mod common;

mod batch;
mod control;
mod env;
mod errors;
mod model;
mod physics;
mod reset;
mod scene;
