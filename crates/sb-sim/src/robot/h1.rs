//! Facts about the Unitree H1 that the URDF does not carry: joint order, PD gains, default pose.
//! Values are those of the official SkillBlender configs (docs/reference.md §1.2).

/// Number of actuated joints (10 legs, 1 torso, 8 arms).
pub const NUM_JOINTS: usize = 19;

/// Actuated joints in the order used for actions, observations and gains.
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "left_hip_yaw_joint",
    "left_hip_roll_joint",
    "left_hip_pitch_joint",
    "left_knee_joint",
    "left_ankle_joint",
    "right_hip_yaw_joint",
    "right_hip_roll_joint",
    "right_hip_pitch_joint",
    "right_knee_joint",
    "right_ankle_joint",
    "torso_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
];

/// The robot's left–right mirror (the reflection about its sagittal x–z plane) in joint space:
/// joint `j` of the mirror image is `MIRROR_SIGN[j]` × joint `MIRROR_PERM[j]`. The sides swap, and
/// the joints that rotate about x or z (hip yaw and roll, torso, shoulder roll and yaw) change
/// sign. `DEFAULT_Q` is its own mirror image. skillblender/symmetry.py takes both from here.
pub const MIRROR_PERM: [usize; NUM_JOINTS] = [5, 6, 7, 8, 9, 0, 1, 2, 3, 4, 10, 15, 16, 17, 18, 11, 12, 13, 14];
pub const MIRROR_SIGN: [f32; NUM_JOINTS] = [
    -1.0, -1.0, 1.0, 1.0, 1.0, // left leg ← right leg
    -1.0, -1.0, 1.0, 1.0, 1.0,  // right leg ← left leg
    -1.0, // torso
    1.0, -1.0, -1.0, 1.0, // left arm ← right arm
    1.0, -1.0, -1.0, 1.0, // right arm ← left arm
];

/// A joint-space vector (angles, velocities, actions) in the mirror, written into `out`.
pub fn mirror_joints(x: &[f32], out: &mut [f32]) {
    for j in 0..NUM_JOINTS {
        out[j] = MIRROR_SIGN[j] * x[MIRROR_PERM[j]];
    }
}

/// Proportional gains, N·m/rad.
pub const KP: [f32; NUM_JOINTS] = [
    200.0, 200.0, 200.0, 300.0, 40.0, // left leg
    200.0, 200.0, 200.0, 300.0, 40.0,  // right leg
    300.0, // torso
    100.0, 100.0, 100.0, 100.0, // left arm
    100.0, 100.0, 100.0, 100.0, // right arm
];

/// Derivative gains, N·m·s/rad.
pub const KD: [f32; NUM_JOINTS] = [
    5.0, 5.0, 5.0, 6.0, 2.0, //
    5.0, 5.0, 5.0, 6.0, 2.0, //
    6.0, //
    2.0, 2.0, 2.0, 2.0, //
    2.0, 2.0, 2.0, 2.0,
];

/// Default (standing) joint angles, rad: slightly bent knees, flat feet.
pub const DEFAULT_Q: [f32; NUM_JOINTS] = [
    0.0, 0.0, -0.4, 0.8, -0.4, //
    0.0, 0.0, -0.4, 0.8, -0.4, //
    0.0,  //
    0.0, 0.0, 0.0, 0.0, //
    0.0, 0.0, 0.0, 0.0,
];

/// The PD torque is clipped to this fraction of the URDF effort limit.
pub const TORQUE_LIMIT_FACTOR: f32 = 0.85;

/// q_target = q_default + ACTION_SCALE · action.
pub const ACTION_SCALE: f32 = 0.25;

/// Link names the rest of the project refers to.
pub const ROOT_LINK: &str = "pelvis";
pub const TORSO_LINK: &str = "torso_link";
pub const FEET: [&str; 2] = ["left_ankle_link", "right_ankle_link"];
pub const KNEES: [&str; 2] = ["left_knee_link", "right_knee_link"];
pub const WRISTS: [&str; 2] = ["left_wrist_link", "right_wrist_link"];
/// Where the shoulder pitch and roll axes meet (near enough): the centre of the arm's reach.
pub const SHOULDERS: [&str; 2] = ["left_shoulder_roll_link", "right_shoulder_roll_link"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mirror_swaps_left_and_right_joints_and_undoes_itself() {
        for (j, name) in JOINT_NAMES.iter().enumerate() {
            let mirrored = name.replace("left", "@").replace("right", "left").replace('@', "right");
            assert_eq!(JOINT_NAMES[MIRROR_PERM[j]], mirrored, "joint {j}");
        }
        let x: Vec<f32> = (0..NUM_JOINTS).map(|j| 0.1 * j as f32 - 0.7).collect();
        let (mut once, mut twice) = ([0.0; NUM_JOINTS], [0.0; NUM_JOINTS]);
        mirror_joints(&x, &mut once);
        mirror_joints(&once, &mut twice);
        assert_eq!(twice.to_vec(), x);
        mirror_joints(&DEFAULT_Q, &mut once);
        assert_eq!(once, DEFAULT_Q, "the standing pose is its own mirror image");
    }
}
