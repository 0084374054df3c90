//! The one place where simulator settings live. `SimConfig::default()` holds the values chosen by
//! the settings study (docs/sim-settings.md); everything else derives from it.

use crate::error::{Result, SimError};
use crate::robot::h1;

/// How joint torques reach the physics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PdMode {
    /// τ = Kp(q* − q) − Kd·q̇ computed by us before every physics step from the current state,
    /// clipped, applied as equal and opposite body torques. Torques are known exactly; needs a
    /// small dt for the light ankle and arm links.
    Explicit,
    /// rapier `ForceBased` joint motors: the same PD law solved implicitly inside every substep,
    /// bounded by the torque limit. Stable at larger dt; the reported torque is the PD law
    /// re-evaluated at the end-of-step state and clipped.
    Motor,
}

impl std::str::FromStr for PdMode {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "explicit" => Ok(Self::Explicit),
            "motor" => Ok(Self::Motor),
            _ => Err(SimError::Config(format!("unknown PD mode `{s}` (expected explicit or motor)"))),
        }
    }
}

impl std::fmt::Display for PdMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Explicit => "explicit",
            Self::Motor => "motor",
        })
    }
}

/// PD gains and default pose per actuated joint (spec order).
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    pub kp: [f32; h1::NUM_JOINTS],
    pub kd: [f32; h1::NUM_JOINTS],
    pub default_q: [f32; h1::NUM_JOINTS],
}

impl Default for Gains {
    /// The official SkillBlender gains.
    fn default() -> Self {
        Self { kp: h1::KP, kd: h1::KD, default_q: h1::DEFAULT_Q }
    }
}

impl Gains {
    /// A stiffer posture that holds the robot up without a policy (legs and torso Kp 1000,
    /// feet flat with the centre of mass over mid-foot). Used by tests and the standing demo.
    pub fn stiff_standing() -> Self {
        let mut g = Self::default();
        for i in 0..11 {
            g.kp[i] = 1000.0;
        }
        for leg in [0, 5] {
            g.default_q[leg + 2] = -0.25;
            g.default_q[leg + 3] = 0.8;
            g.default_q[leg + 4] = -0.55;
        }
        g
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Physics step, s.
    pub dt: f32,
    /// rapier TGS substeps per physics step.
    pub solver_iterations: usize,
    /// PGS sweeps inside each substep (cheap: they reuse the substep's multibody mass matrix).
    pub pgs_iterations: usize,
    /// Physics steps per policy step.
    pub decimation: usize,
    pub pd_mode: PdMode,
    pub gains: Gains,
    /// |τ| ≤ factor · URDF effort.
    pub torque_limit_factor: f32,
    pub action_scale: f32,
    /// Implicit rotor inertia added to every actuated joint, kg·m².
    pub armature: f32,
    /// Implicit viscous joint damping, N·m·s/rad (on top of Kd).
    pub joint_damping: f32,
    /// Coulomb friction coefficient of robot, ground and scene colliders (combined by product).
    pub friction: f32,
    /// Contacts between non-adjacent links of the robot.
    pub self_collisions: bool,
    /// Velocity-product (Coriolis, centrifugal, gyroscopic) forces integrated semi-implicitly
    /// (rapier's default) instead of explicitly (MuJoCo's `Euler`/`implicitfast`). Explicit by
    /// default: the step then builds and factorizes only the mass matrix (1.1–1.3× the physics
    /// throughput), and the shipped policies and the MuJoCo cross-check read the same either way
    /// (docs/rapier-patch.md).
    pub implicit_coriolis: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            // Chosen by the settings study (docs/sim-settings.md): 50 Hz physics = policy rate, two
            // TGS substeps, four PGS sweeps per substep, implicit PD motors.
            dt: 0.02,
            solver_iterations: 2,
            pgs_iterations: 4,
            decimation: 1,
            pd_mode: PdMode::Motor,
            gains: Gains::default(),
            torque_limit_factor: h1::TORQUE_LIMIT_FACTOR,
            action_scale: h1::ACTION_SCALE,
            armature: 0.1,
            joint_damping: 1.0,
            friction: 1.0,
            self_collisions: true,
            implicit_coriolis: false,
        }
    }
}

impl SimConfig {
    /// Policy step, s.
    pub fn policy_dt(&self) -> f32 {
        self.dt * self.decimation as f32
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(SimError::Config(m));
        if !(self.dt > 0.0 && self.dt <= 0.05) {
            return bad(format!("dt must be in (0, 0.05] s, got {}", self.dt));
        }
        if self.solver_iterations == 0 || self.pgs_iterations == 0 || self.decimation == 0 {
            return bad("solver_iterations, pgs_iterations and decimation must be ≥ 1".into());
        }
        if self.policy_dt() > 0.02 + 1e-6 {
            return bad(format!("policy rate must stay ≥ 50 Hz, dt·decimation = {}", self.policy_dt()));
        }
        if !(self.torque_limit_factor > 0.0) || !(self.armature >= 0.0) || !(self.joint_damping >= 0.0) {
            return bad("torque_limit_factor > 0, armature ≥ 0 and joint_damping ≥ 0 required".into());
        }
        let finite = self.gains.kp.iter().chain(&self.gains.kd).chain(&self.gains.default_q);
        if finite.clone().any(|v| !v.is_finite()) || self.gains.kp.iter().chain(&self.gains.kd).any(|v| *v < 0.0) {
            return bad("gains must be finite and non-negative".into());
        }
        Ok(())
    }
}
