//! BoxPush's script: a side-step on walking when the push lies far to the side, then the push on
//! reaching (the hand on the far side of the cube goes behind it and drives it to its goal), run
//! as the mirror image for pushes to the left. Its tuning constants live here, with why.

use sb_sim::envs::tasks::TABLE_NEAR_EDGE_X;
use sb_sim::{Rotation, Vector};

#[cfg(doc)]
use crate::mirror::EpisodeMirror;

use super::{vec3, walking_goal, Approach, SETTLE_STEPS, WALK_MIN_SPEED, WALK_VY, WALK_YAW_GAIN};

/// BoxPush: the pushing hand's centre stops this far behind the cube's centre (m): the cube's
/// half-width plus the hand's.
const PUSH_CONTACT: f32 = 0.06;
/// Approach point behind the cube, and the lift that takes a hand over it when it starts on the
/// wrong side (m).
const PUSH_APPROACH: f32 = 0.10;
const PUSH_LIFT: f32 = 0.10;
/// The hand counts as behind the cube (ready to push) within these distances (m).
const PUSH_BEHIND: f32 = 0.03;
const PUSH_ALIGNED: f32 = 0.05;
/// Largest hand displacement asked for in one step (m): about what the reaching skill was trained
/// to cover in a fraction of a second.
const PUSH_MAX_STEP: f32 = 0.25;
/// The pushing hand's target sits this far beyond the push line, away from the robot (m): a
/// standing hand sweeps in an arc about its shoulder and drags the cube towards the robot, off the
/// table's near edge, where the cube starts 0–0.1 m from it. The bias fades as the cube comes
/// within `PUSH_X_BIAS_FADE` of its goal's x, and turns the other way past it (with a fixed bias,
/// cubes slid 0.1–0.3 m past their goals in x).
const PUSH_X_BIAS: f32 = 0.04;
const PUSH_X_BIAS_FADE: f32 = 0.05;
/// The other hand keeps at least this far from the cube, sideways (m): the pushed cube comes its
/// way and, caught, gets pulled off the table.
const PUSH_KEEP_AWAY: f32 = 0.30;
/// A push starts with the pelvis in line with its midpoint, sideways. Farther than
/// `PUSH_STEP_MIN` from there, every joint goes on walking for a side-step first (speed
/// `PUSH_WALK_GAIN` × distance, within [`WALK_MIN_SPEED`, `WALK_VY`]); it ends `PUSH_STEP_STOP`
/// short (the robot's momentum carries it ≈ 0.1 m further) or after `PUSH_STEP_MAX` steps, then
/// walking stands still for `SETTLE_STEPS` before the push. Chosen in `research/bench/box_push_compose.py`
/// (docs/scripted-blenders.md).
const PUSH_STEP_MIN: f32 = 0.20;
const PUSH_STEP_STOP: f32 = 0.12;
const PUSH_STEP_MAX: u32 = 60;
const PUSH_WALK_GAIN: f32 = 1.5;
/// A push to the left (+y, the right hand's) runs as the mirror image of a push to the right: the
/// script and both skills see the mirrored observation ([`EpisodeMirror`]), and the joints get
/// the mirrored action. The robot and the scene are symmetric; the reaching
/// skill is not: it pushes with its left hand far better than with its right. So
/// every push is one the strong hand makes. In `research/bench/box_push_compose.py` (100 rollouts, seeds
/// 1 / 2) the mirror takes the script from 0.0669 / 0.0580 to 0.0588 / 0.0543 m; with
/// `PUSH_EDGE_MARGIN` as well, 0.0516 / 0.0493 (docs/scripted-blenders.md, "box_push").
pub(super) const PUSH_MIRROR_LEFT: bool = true;
/// A cube whose centre starts within `PUSH_EDGE_MARGIN` of the table's near edge is pushed
/// towards a goal `PUSH_EDGE_SHIFT` further forward (m). A sideways push drags the cube towards the
/// robot, and from there it falls off the edge: without this, 14 of the 84 cubes that started
/// within 2.5 cm of the edge fell (seeds 0 and 3, 200 rollouts each, mirrored pushes), 2 of the
/// 214 that started beyond 0.6 m. The script sees the cube's place from the wrists at the start,
/// which rest `REST_WRIST_X` ahead of the pelvis (±0.02 m: the reset's joint noise).
/// And while the cube is within `PUSH_EDGE_MARGIN` of the edge, the push aims `PUSH_EDGE_GAIN` ×
/// the missing distance further forward still. The script knows the cube's x as where it
/// started plus how far it has moved, which cube − goal gives (the goal stays put).
const PUSH_EDGE_MARGIN: f32 = 0.05;
const PUSH_EDGE_SHIFT: f32 = 0.05;
const PUSH_EDGE_GAIN: f32 = 2.0;
const REST_WRIST_X: f32 = 0.297;

/// BoxPush: what the script's push did at a step. The reaching subgoal jumps where the mode
/// changes, so a learned blender that imitates the script learns the mode as well (a gate over
/// one subgoal per mode) and can switch as sharply (docs/scripted-blenders.md, "Imitating the BoxPush script").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PushMode {
    /// The pushing hand (0 left, 1 right) is behind the cube and drives it to its goal.
    Behind(u8),
    /// The pushing hand is level with the cube or on its goal side: it goes over it.
    Over(u8),
    /// The pushing hand makes for its approach point behind the cube.
    Approach(u8),
    /// No push: the side-step, the standstill before the push, or the cube on its goal.
    None,
}

impl PushMode {
    /// How many modes there are (hand × behind / over / approach, then none).
    pub const COUNT: usize = 7;

    /// The mode's index: 3 × hand + (0 behind, 1 over, 2 approach); `COUNT − 1` for none.
    pub fn index(self) -> u8 {
        match self {
            PushMode::Behind(h) => 3 * h,
            PushMode::Over(h) => 3 * h + 1,
            PushMode::Approach(h) => 3 * h + 2,
            PushMode::None => (Self::COUNT - 1) as u8,
        }
    }
}

/// BoxPush: what the push's aim needs from an episode's first step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct PushAim {
    /// The cube's x (m; world, the robot starting at the origin), and cube − goal in x, then.
    cube_x: f32,
    to_goal_x: f32,
    /// The goal's shift forward for a cube that starts at the edge (`PUSH_EDGE_SHIFT`).
    shift_x: f32,
}

impl PushAim {
    /// For a task observation now: how far forward of the goal the push aims, and the x bias
    /// of the pushing hand's target (m).
    pub(super) fn now(&self, obs: &[f32]) -> (f32, f32) {
        let cube_x = self.cube_x + obs[0] - self.to_goal_x;
        let to_edge = cube_x - TABLE_NEAR_EDGE_X;
        let shift = self.shift_x + PUSH_EDGE_GAIN * (PUSH_EDGE_MARGIN - to_edge).max(0.0);
        let bias = PUSH_X_BIAS * ((self.shift_x - obs[0]) / PUSH_X_BIAS_FADE).clamp(-1.0, 1.0);
        (shift, bias)
    }
}

impl Default for PushAim {
    /// Far from the edge, the goal not shifted: the full x bias until the cube nears its goal.
    fn default() -> Self {
        Self { cube_x: f32::INFINITY, to_goal_x: 0.0, shift_x: 0.0 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum PushPhase {
    /// Walking side-steps towards the push; steps so far.
    SideStep(u32),
    /// Walking stands still; steps so far.
    Settle(u32),
    /// Reaching pushes.
    Push,
}

/// BoxPush, at an episode's first step: where its push aims (`PUSH_EDGE_MARGIN`). Mirroring keeps
/// x, so either frame's row gives the same aim.
pub(super) fn box_push_aim(obs: &[f32]) -> PushAim {
    let cube_x = REST_WRIST_X - 0.5 * (obs[3] + obs[6]); // wrist − cube, x, both hands
    let shift_x = if cube_x - TABLE_NEAR_EDGE_X < PUSH_EDGE_MARGIN { PUSH_EDGE_SHIFT } else { 0.0 };
    PushAim { cube_x, to_goal_x: obs[0], shift_x }
}

/// BoxPush: a side-step on walking first if the push lies too far to the side (see
/// `PUSH_STEP_MIN`), then the push on reaching ([`push_reach`]). `episode_start` restarts it.
pub(super) fn box_push(
    obs: &[f32],
    yaw: f32,
    episode_start: bool,
    approach: &mut Approach,
) -> ([f32; 3], [f32; 6], f32) {
    let box_goal = vec3(&obs[0..3]);
    // The pelvis's sideways place relative to the cube, from the observation alone: the wrists'
    // midpoint (at the default pose at the start, the arms on walking and near-symmetric until
    // the push).
    let pelvis_y = 0.5 * (obs[4] + obs[7]);
    let to_go = -0.5 * box_goal.y - pelvis_y;
    if episode_start {
        approach.push = if to_go.abs() > PUSH_STEP_MIN { PushPhase::SideStep(0) } else { PushPhase::Push };
    }
    approach.push = match approach.push {
        PushPhase::SideStep(k) if to_go.abs() < PUSH_STEP_STOP || k >= PUSH_STEP_MAX => PushPhase::Settle(0),
        PushPhase::SideStep(k) => PushPhase::SideStep(k + 1),
        PushPhase::Settle(k) if k >= SETTLE_STEPS => PushPhase::Push,
        PushPhase::Settle(k) => PushPhase::Settle(k + 1),
        PushPhase::Push => PushPhase::Push,
    };
    approach.mode = PushMode::None;
    match approach.push {
        PushPhase::SideStep(_) => {
            let speed = (PUSH_WALK_GAIN * to_go.abs()).clamp(WALK_MIN_SPEED, WALK_VY).copysign(to_go);
            let v = Rotation::from_rotation_z(-yaw) * Vector::new(0.0, speed, 0.0);
            let wz = (-WALK_YAW_GAIN * yaw).clamp(-1.0, 1.0);
            (walking_goal(v.x, v.y, wz), [0.0; 6], 0.0)
        }
        PushPhase::Settle(_) => (walking_goal(0.0, 0.0, 0.0), [0.0; 6], 0.0),
        PushPhase::Push => {
            let (shift_x, x_bias) = approach.aim.now(obs);
            let (reach, mode) = push_reach(obs, yaw, shift_x, x_bias);
            approach.mode = mode;
            (walking_goal(0.0, 0.0, 0.0), reach, 1.0)
        }
    }
}

/// BoxPush's push, the reaching subgoal: the hand on the far side of the cube from its goal goes
/// behind the cube (over it if it starts on the wrong side), then drives it to the goal; the
/// other hand stays where it is, or moves away from the cube when within `PUSH_KEEP_AWAY`. The
/// push aims at a goal `goal_shift_x` further forward (`PUSH_EDGE_MARGIN`), the hand's target
/// `x_bias` beyond the push line (`PUSH_X_BIAS`).
fn push_reach(obs: &[f32], yaw: f32, goal_shift_x: f32, x_bias: f32) -> ([f32; 6], PushMode) {
    let box_to_goal = -vec3(&obs[0..3]) + Vector::X * goal_shift_x;
    let wrist_rel = [vec3(&obs[3..6]), vec3(&obs[6..9])]; // wrist − box, world frame
    let planar = Vector::new(box_to_goal.x, box_to_goal.y, 0.0);
    let mut reach = [0.0; 6];
    if planar.length() <= 1e-3 {
        return (reach, PushMode::None);
    }
    let u = planar.normalize();
    // Pushing left (+y) takes the right hand, pushing right the left one.
    let hand = if u.y >= 0.0 { 1 } else { 0 };
    let rel = wrist_rel[hand];
    let along = rel.x * u.x + rel.y * u.y;
    let across = (Vector::new(rel.x, rel.y, 0.0) - u * along).length();
    let behind = along < -PUSH_BEHIND && across < PUSH_ALIGNED && rel.z.abs() < PUSH_ALIGNED;
    // Target of the hand relative to the cube.
    let hand_id = hand as u8;
    let (target, mode) = if behind {
        (box_to_goal - u * PUSH_CONTACT + Vector::X * x_bias, PushMode::Behind(hand_id))
    } else if along > -PUSH_BEHIND && across < PUSH_APPROACH {
        // On the goal side or level with the cube: go over it.
        (-u * PUSH_APPROACH + Vector::Z * PUSH_LIFT, PushMode::Over(hand_id))
    } else {
        (-u * PUSH_APPROACH, PushMode::Approach(hand_id))
    };
    let mut step = rel - target; // wrist − target, world frame
    if step.length() > PUSH_MAX_STEP {
        step = step.normalize() * PUSH_MAX_STEP;
    }
    let to_heading = Rotation::from_rotation_z(-yaw);
    reach[3 * hand..3 * hand + 3].copy_from_slice(&(to_heading * step).to_array());
    let other = 1 - hand;
    let d = Vector::new(wrist_rel[other].x, wrist_rel[other].y, 0.0);
    if d.length() < PUSH_KEEP_AWAY {
        // wrist − target = −(the way out, sized to the missing distance).
        let away = d.normalize_or_zero() * (PUSH_KEEP_AWAY - d.length());
        reach[3 * other..3 * other + 3].copy_from_slice(&(to_heading * -away).to_array());
    }
    (reach, mode)
}

#[cfg(test)]
mod tests {
    use sb_sim::h1;

    use super::super::*;
    use super::*;

    #[test]
    fn box_push_goes_behind_the_cube_then_pushes_it_to_its_goal() {
        // Goal 0.3 m to the left (+y) of the cube: the right hand pushes.
        let mut obs = vec![0.0; 12];
        obs[0..3].copy_from_slice(&[0.0, -0.3, 0.0]);
        obs[3..6].copy_from_slice(&[-0.3, 0.32, 0.05]); // left wrist − box: out of the way
        obs[6..9].copy_from_slice(&[-0.3, -0.2, 0.05]); // right wrist − box: behind-right, not aligned
        let (reach, mode) = push_reach(&obs, 0.0, 0.0, PUSH_X_BIAS);
        assert_eq!(mode, PushMode::Approach(1));
        assert_eq!(&reach[..3], &[0.0; 3]); // the left hand stays
                                            // Approach: towards (0, −0.10, 0) relative to the cube, so wrist − target = (−0.3, −0.1, 0.05).
        assert!((reach[3] + 0.25 * 0.3 / (0.3f32.powi(2) + 0.01 + 0.0025).sqrt()).abs() < 1e-4, "{reach:?}");
        // Behind and aligned: push to the goal.
        obs[6..9].copy_from_slice(&[0.0, -0.07, 0.0]);
        let (reach, mode) = push_reach(&obs, 0.0, 0.0, PUSH_X_BIAS);
        assert_eq!((mode, mode.index()), (PushMode::Behind(1), 3));
        // target = (PUSH_X_BIAS, 0.3 − 0.06, 0): wrist − target = (−0.04, −0.31, 0), capped at 0.25.
        let expected = Vector::new(-PUSH_X_BIAS, -0.31, 0.0).normalize() * PUSH_MAX_STEP;
        assert!((reach[3] - expected.x).abs() < 1e-5 && (reach[4] - expected.y).abs() < 1e-5, "{reach:?}");
        // The left hand 0.1 m beside the cube moves away, to PUSH_KEEP_AWAY: wrist − target = (0, −0.2, 0).
        obs[3..6].copy_from_slice(&[0.0, 0.1, 0.0]);
        let (reach, _) = push_reach(&obs, 0.0, 0.0, PUSH_X_BIAS);
        assert!(reach[0].abs() < 1e-6 && (reach[1] + (PUSH_KEEP_AWAY - 0.1)).abs() < 1e-6, "{reach:?}");
        // The right hand level with the cube, on the goal's side of it: over the cube.
        obs[6..9].copy_from_slice(&[0.0, 0.02, 0.0]);
        assert_eq!(push_reach(&obs, 0.0, 0.0, PUSH_X_BIAS).1, PushMode::Over(1));
        // At the goal: nothing to do.
        obs[0..3].copy_from_slice(&[0.0, 0.0, 0.0]);
        assert_eq!(push_reach(&obs, 0.0, 0.0, PUSH_X_BIAS), ([0.0; 6], PushMode::None));
    }

    /// The cube straight ahead of the pelvis (wrists at ±0.2 m), its goal 0.6 m to the left: the
    /// push's midpoint is 0.3 m to the left, beyond PUSH_STEP_MIN.
    fn far_push_obs() -> Vec<f32> {
        let mut obs = vec![0.0; 12];
        obs[0..3].copy_from_slice(&[0.0, -0.6, 0.0]);
        obs[3..6].copy_from_slice(&[-0.3, 0.2, 0.0]);
        obs[6..9].copy_from_slice(&[-0.3, -0.2, 0.0]);
        obs
    }

    #[test]
    fn box_push_side_steps_to_a_far_push_then_settles_and_pushes() {
        let mut approach = Approach::default();
        let mut obs = far_push_obs();
        let (walk, reach, w) = box_push(&obs, 0.0, true, &mut approach);
        // Every joint on walking, side-stepping left at the top speed (0.3 m × 1.5/s = 0.45 m/s).
        assert_eq!((w, reach, approach.mode), (0.0, [0.0; 6], PushMode::None));
        assert!(walk[0].abs() < 1e-6 && (walk[1] - 2.0 * 0.45).abs() < 1e-5 && walk[2] == 0.0, "{walk:?}");
        // A turned robot turns back while stepping, and the step stays sideways in the world.
        let (walk, _, _) = box_push(&obs, 0.2, false, &mut approach);
        assert!(walk[2] < -0.2 && walk[0] > 0.0, "{walk:?}");
        // Arrived within PUSH_STEP_STOP: walking stands still, then reaching pushes.
        for h in 0..2 {
            obs[3 * h + 4] += 0.2; // wrist − cube: the pelvis is 0.2 m to the left now
        }
        for step in 0..=SETTLE_STEPS {
            let (walk, _, w) = box_push(&obs, 0.0, false, &mut approach);
            assert_eq!((walk, w), ([0.0; 3], 0.0), "settling, step {step}");
        }
        let (walk, reach, w) = box_push(&obs, 0.0, false, &mut approach);
        assert_eq!((walk, w), ([0.0; 3], 1.0));
        assert_eq!((reach, approach.mode), push_reach(&obs, 0.0, 0.0, PUSH_X_BIAS));
        // A push whose midpoint lies near the pelvis starts at once; a new episode restarts.
        obs[0..3].copy_from_slice(&[0.0, -0.2, 0.0]);
        assert_eq!(box_push(&obs, 0.0, true, &mut approach).2, 1.0);
        obs[0..3].copy_from_slice(&[0.0, 0.6, 0.0]);
        assert_eq!(box_push(&obs, 0.0, false, &mut approach).2, 1.0, "mid-episode: no new side-step");
        assert_eq!(box_push(&obs, 0.0, true, &mut approach).2, 0.0);
    }

    fn box_push_script() -> ScriptedBlender {
        let skills = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/policies");
        ScriptedBlender::load(Task::BoxPush, &skills).expect("the shipped skills")
    }

    /// A BoxPush observation at an episode's first step: cube − goal `to_goal`, the wrists at
    /// `left` and `right` from the cube, every other value distinct and mirror-asymmetric.
    fn box_push_row(script: &ScriptedBlender, to_goal: [f32; 3], left: [f32; 3], right: [f32; 3]) -> Vec<f32> {
        let mut obs: Vec<f32> = (0..script.obs_dim()).map(|i| 0.01 * ((i * 7) % 13) as f32 - 0.06).collect();
        obs[0..3].copy_from_slice(&to_goal);
        obs[3..6].copy_from_slice(&left);
        obs[6..9].copy_from_slice(&right);
        obs[9..11].copy_from_slice(&[0.0, 1.0]); // the gait clock at an episode's start
        obs
    }

    #[test]
    fn the_mirrored_box_push_observation_swaps_the_hands_and_undoes_itself() {
        let script = box_push_script();
        let obs = box_push_row(&script, [0.01, -0.3, 0.02], [-0.3, 0.2, 0.04], [-0.28, -0.21, 0.03]);
        let (mut once, mut twice) = (vec![0.0; obs.len()], vec![0.0; obs.len()]);
        let mirror = script.mirror.as_ref().expect("BoxPush mirrors");
        mirror.mirror_obs(&obs, &mut once);
        mirror.mirror_obs(&once, &mut twice);
        assert_eq!(twice, obs);
        assert_eq!(&once[0..9], &[0.01, 0.3, 0.02, -0.28, 0.21, 0.03, -0.3, -0.2, 0.04]);
        assert_eq!(&once[9..11], &[-0.0, -1.0], "the gait clock half a cycle on");
        let q = 11; // dof_pos: the left hip yaw takes minus the right one's
        assert_eq!(once[q], -obs[q + 5]);
        let euler = script.yaw_at - 2;
        assert_eq!(&once[euler..euler + 3], &[-obs[euler], obs[euler + 1], -obs[euler + 2]]);
    }

    #[test]
    fn a_push_to_the_left_is_the_mirror_image_of_the_push_to_the_right() {
        let script = box_push_script();
        // Short pushes (no side-step: reaching drives every joint, and reaching sees no clock).
        let left = box_push_row(&script, [0.0, -0.1, 0.0], [-0.3, 0.2, 0.04], [-0.28, -0.21, 0.03]);
        let mut right = vec![0.0; left.len()];
        script.mirror.as_ref().expect("BoxPush mirrors").mirror_obs(&left, &mut right);
        right[9..11].copy_from_slice(&[0.0, 1.0]); // its own episode's start
        let (k, j, ng) = (2, h1::NUM_JOINTS, script.blender.subgoal_dim());
        let act = |row: &[f32]| {
            let script = box_push_script();
            let (mut actions, mut weights, mut subgoals) = (vec![0.0; j], vec![0.0; k * j], vec![0.0; ng]);
            script.act(row, 1, &mut actions, BlendTrace { weights: &mut weights, subgoals: &mut subgoals });
            let mirrored = script.mirror.as_ref().expect("BoxPush mirrors").mirrored()[0];
            (actions, weights, subgoals, mirrored)
        };
        let (a_left, w_left, g_left, mirrored_left) = act(&left);
        let (a_right, _, g_right, mirrored_right) = act(&right);
        assert!(mirrored_left && !mirrored_right);
        let mut mirrored = [0.0; h1::NUM_JOINTS];
        h1::mirror_joints(&a_right, &mut mirrored);
        for (jj, (a, b)) in a_left.iter().zip(&mirrored).enumerate() {
            assert!((a - b).abs() < 1e-5, "joint {jj}: {a} against {b}");
        }
        // The trace is the world's, not the mirror's: the right hand pushes, reaching has every joint.
        assert!(g_left[6..9].iter().any(|v| v.abs() > 0.01) && g_left[7] == -g_right[4], "{g_left:?}");
        assert!(w_left[j..].iter().all(|&w| w > 0.999));
    }

    #[test]
    fn box_push_episodes_aim_cubes_at_the_table_edge_further_forward() {
        let cube_x_at = |x: f32| -(x - REST_WRIST_X); // wrist − cube, x, for a cube at x
        let row = |to_goal_y: f32, cube_x: f32| {
            let mut obs = vec![0.0; 9];
            obs[1] = to_goal_y;
            obs[3] = cube_x_at(cube_x);
            obs[6] = cube_x_at(cube_x);
            obs
        };
        let shift = |obs: &[f32]| box_push_aim(obs).shift_x;
        assert_eq!((shift(&row(0.2, 0.64)), shift(&row(0.2, TABLE_NEAR_EDGE_X + 0.01))), (0.0, PUSH_EDGE_SHIFT));
        let close = |a: f32, b: f32| (a - b).abs() < 1e-5;
        // A cube far from the edge: no shift, and the x bias fades as the cube nears its goal's x,
        // turning the other way past it.
        let mut obs = row(0.2, 0.64);
        obs[0] = -0.08; // the goal 8 cm further forward
        let aim = box_push_aim(&obs);
        assert_eq!(aim.now(&obs), (0.0, PUSH_X_BIAS));
        obs[0] = -0.5 * PUSH_X_BIAS_FADE;
        assert!(close(aim.now(&obs).1, 0.5 * PUSH_X_BIAS));
        obs[0] = 0.1;
        assert_eq!(aim.now(&obs).1, -PUSH_X_BIAS);
        // A cube at the edge: shifted, and more so when it slides towards the robot.
        let mut obs = row(0.2, TABLE_NEAR_EDGE_X + 0.02);
        let aim = box_push_aim(&obs);
        assert!(close(aim.now(&obs).0, PUSH_EDGE_SHIFT + PUSH_EDGE_GAIN * (PUSH_EDGE_MARGIN - 0.02)));
        obs[0] -= 0.02; // it moved 2 cm closer to the robot (and its goal stayed put)
        assert!(close(aim.now(&obs).0, PUSH_EDGE_SHIFT + PUSH_EDGE_GAIN * PUSH_EDGE_MARGIN));
        // The shift moves the push's aim forward.
        let (plain, shifted) = (push_reach(&obs, 0.0, 0.0, 0.0).0, push_reach(&obs, 0.0, PUSH_EDGE_SHIFT, 0.0).0);
        assert!(plain != shifted, "{plain:?}");
    }

    #[test]
    fn box_push_side_step_ends_after_its_longest_walk() {
        let mut approach = Approach::default();
        let obs = far_push_obs();
        // The robot never gets there: walking gives up after PUSH_STEP_MAX steps.
        let walking: Vec<f32> =
            (0..PUSH_STEP_MAX + 2).map(|t| box_push(&obs, 0.0, t == 0, &mut approach).0[1]).collect();
        assert!(walking[..PUSH_STEP_MAX as usize].iter().all(|&v| v > 0.0), "{walking:?}");
        assert_eq!(walking[PUSH_STEP_MAX as usize + 1], 0.0);
    }
}
