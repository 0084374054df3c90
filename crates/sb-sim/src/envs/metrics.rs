//! The accuracy `sb-eval` reports per env (the paper's metrics): what is measured, and when.
//! Each env's spec names its [`Metric`] (`EvalProtocol::metric`); the evaluator reads it.

use crate::{Result, SimError, World};

/// An error of the robot (or the scene) against the env's raw goal (the units of
/// `VecEnv::goals`), m.
pub type GoalError = fn(&World, &[f32]) -> Result<f64>;

pub enum Metric {
    /// |vx − cmd| (m/s) every step after the first second: the forward-walking protocol.
    ForwardSpeed { describe: &'static str },
    /// `error` read at each goal switch, against the target being replaced.
    AtGoalSwitches { error: GoalError, describe: &'static str },
    /// `error` after the episode's last step.
    AtEnd { error: GoalError, describe: &'static str },
}

impl Metric {
    /// One line saying what the number is, with its unit.
    pub fn describe(&self) -> &'static str {
        match self {
            Metric::ForwardSpeed { describe }
            | Metric::AtGoalSwitches { describe, .. }
            | Metric::AtEnd { describe, .. } => describe,
        }
    }
}

/// Mean absolute difference, per axis.
pub fn mean_abs(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs() as f64).sum::<f64>() / a.len() as f64
}

/// Both wrists against the two targets (reaching, FarReach).
pub fn wrist_error(w: &World, goal: &[f32]) -> Result<f64> {
    let (l, r) = (w.link_pose("left_wrist_link")?.translation, w.link_pose("right_wrist_link")?.translation);
    Ok(mean_abs(&[l.x, l.y, l.z, r.x, r.y, r.z], goal))
}

/// The left wrist against the target (a declared one-hand task).
pub fn left_wrist_error(w: &World, goal: &[f32]) -> Result<f64> {
    Ok(mean_abs(&w.link_pose("left_wrist_link")?.translation.to_array(), &goal[..3]))
}

/// The right wrist against the target (a declared one-hand task).
pub fn right_wrist_error(w: &World, goal: &[f32]) -> Result<f64> {
    Ok(mean_abs(&w.link_pose("right_wrist_link")?.translation.to_array(), &goal[..3]))
}

/// Pelvis height against the target height (squatting).
pub fn base_height_error(w: &World, goal: &[f32]) -> Result<f64> {
    Ok((w.base().position.z - goal[0]).abs() as f64)
}

/// Both feet (ankle links), horizontally, against their targets (stepping).
pub fn foot_error(w: &World, goal: &[f32]) -> Result<f64> {
    let (l, r) = (w.link_pose("left_ankle_link")?.translation, w.link_pose("right_ankle_link")?.translation);
    Ok(mean_abs(&[l.x, l.y, r.x, r.y], goal))
}

/// The scene's movable object (the cube) against its goal, the first three entries of BoxPush's
/// raw goal.
pub fn box_error(w: &World, goal: &[f32]) -> Result<f64> {
    let cube = w.movable_object().ok_or_else(|| SimError::Config("the scene has no movable object".into()))?;
    Ok(mean_abs(&w.object_pose(cube).translation.to_array(), &goal[..3]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::EnvKind;
    use crate::{default_urdf_path, RobotModel, SceneSpec, SimConfig};

    #[test]
    fn errors_are_zero_on_target_and_the_mean_per_axis_offset_off_it() {
        let model = RobotModel::load(default_urdf_path()).unwrap();
        let w = World::new(&model, &SimConfig::default(), &SceneSpec::empty()).unwrap();
        let p = |n: &str| w.link_pose(n).unwrap().translation;
        let (l, r) = (p("left_wrist_link"), p("right_wrist_link"));
        let mut goal = [l.x, l.y, l.z, r.x, r.y, r.z];
        assert_eq!(wrist_error(&w, &goal).unwrap(), 0.0);
        goal[0] += 0.3; // one axis of six off by 0.3 m
        assert!((wrist_error(&w, &goal).unwrap() - 0.05).abs() < 1e-6);
        let z = w.base().position.z;
        assert!((base_height_error(&w, &[z - 0.2]).unwrap() - 0.2).abs() < 1e-6);
        assert!(box_error(&w, &[0.0; 9]).is_err(), "no cube in the empty scene: an error, not a panic");
    }

    #[test]
    fn every_env_describes_its_metric_with_a_unit() {
        for kind in EnvKind::all() {
            let d = kind.spec().eval.metric.describe();
            assert!(d.contains("(m)") || d.contains("(m/s)"), "{}: {d}", kind.name());
        }
    }
}
