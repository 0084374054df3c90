//! Shared helpers for the sb-sim integration tests.
#![allow(dead_code)]

use sb_sim::{default_urdf_path, h1, Gains, RobotModel, SceneSpec, SimConfig, World};

pub const G: f32 = 9.81;

/// The shipped H1 model.
pub fn model() -> RobotModel {
    RobotModel::load(default_urdf_path()).expect("shipped URDF loads")
}

/// The shipped URDF as text (for the mutated-URDF error tests).
pub fn urdf_text() -> String {
    std::fs::read_to_string(default_urdf_path()).expect("shipped URDF readable")
}

/// Default settings with the given gains.
pub fn config(gains: Gains) -> SimConfig {
    SimConfig { gains, ..SimConfig::default() }
}

/// A world on the empty floor.
pub fn world(model: &RobotModel, cfg: &SimConfig) -> World {
    World::new(model, cfg, &SceneSpec::empty()).expect("world builds")
}

/// Spec index of a joint by name.
pub fn joint_index(name: &str) -> usize {
    h1::JOINT_NAMES.iter().position(|n| *n == name).unwrap_or_else(|| panic!("no joint {name}"))
}

/// Seconds → number of steps of length `dt`.
pub fn steps(seconds: f32, dt: f32) -> usize {
    (seconds / dt).round() as usize
}

/// Tiny deterministic xorshift64* generator.
pub struct XorShift(u64);

impl XorShift {
    pub fn new(seed: u64) -> Self {
        // Never zero; mix the seed so nearby seeds diverge at once.
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [-1, 1).
    pub fn unit(&mut self) -> f32 {
        ((self.next_u64() >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    /// A random action with entries uniform in [-amplitude, amplitude).
    pub fn action(&mut self, amplitude: f32) -> [f32; h1::NUM_JOINTS] {
        std::array::from_fn(|_| amplitude * self.unit())
    }
}

/// Unordered, sorted form of a list of touching pairs, for comparisons.
pub fn normalised_pairs(pairs: &[(String, String)]) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> =
        pairs.iter().map(|(a, b)| if a <= b { (a.clone(), b.clone()) } else { (b.clone(), a.clone()) }).collect();
    v.sort();
    v
}
