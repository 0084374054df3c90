//! Small rotation helpers shared by state readers and rewards.

use rapier3d::math::{Rotation, Vector};

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut w = (a + std::f32::consts::PI).rem_euclid(two_pi) - std::f32::consts::PI;
    if w <= -std::f32::consts::PI {
        w += two_pi;
    }
    w
}

/// Roll, pitch, yaw (x-y-z extrinsic, as IsaacGym's `get_euler_xyz`), each wrapped to (−π, π].
pub fn roll_pitch_yaw(q: Rotation) -> [f32; 3] {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [wrap_angle(roll), wrap_angle(pitch), wrap_angle(yaw)]
}

/// Gravity direction seen from the body frame (unit vector, (0, 0, −1) when upright).
pub fn projected_gravity(q: Rotation) -> Vector {
    q.inverse() * Vector::new(0.0, 0.0, -1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        let q = Rotation::from_euler(rapier3d::glamx::EulerRot::ZYX, 0.3, -0.2, 0.1);
        let [r, p, y] = roll_pitch_yaw(q);
        assert!((r - 0.1).abs() < 1e-5 && (p + 0.2).abs() < 1e-5 && (y - 0.3).abs() < 1e-5);
    }

    #[test]
    fn wrap() {
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-6);
    }
}
