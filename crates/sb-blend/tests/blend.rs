//! The Rust blend composes exactly what python/skillblender/blend.py composes (fixture written by
//! tests/data/make_fixture.py), for per-joint and scalar weights.

use std::path::{Path, PathBuf};

use sb_blend::{BlendSkill, BlendTrace, Blender, Policy, Weighting};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

#[derive(serde::Deserialize)]
struct SkillIo {
    dir: String,
    goal_dim: usize,
    low: f32,
    high: f32,
}

#[derive(serde::Deserialize)]
struct Case {
    out: Vec<Vec<f32>>,
    actions: Vec<Vec<f32>>,
    weights: Vec<Vec<Vec<f32>>>,
    subgoals: Vec<Vec<f32>>,
}

#[derive(serde::Deserialize)]
struct Io {
    task_goal_dim: usize,
    num_joints: usize,
    task_obs: Vec<Vec<f32>>,
    skills: Vec<SkillIo>,
    per_joint: Case,
    scalar: Case,
}

fn close(a: &[f32], b: impl Iterator<Item = f32>, what: &str) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= 1e-5, "{what}[{i}]: rust {x} vs python {y}");
    }
}

#[test]
fn matches_python_blend() {
    let io: Io = serde_json::from_str(&std::fs::read_to_string(data().join("blend_io.json")).unwrap()).unwrap();
    for (weighting, case) in [(Weighting::PerJoint, &io.per_joint), (Weighting::Scalar, &io.scalar)] {
        let skills = io
            .skills
            .iter()
            .map(|s| BlendSkill {
                policy: Policy::load(data().join(&s.dir)).unwrap(),
                goal_dim: s.goal_dim,
                low: s.low,
                high: s.high,
            })
            .collect();
        let b =
            Blender { skills, task_goal_dim: io.task_goal_dim, weighting, num_joints: io.num_joints, posture: None };
        let batch = case.out.len();
        assert_eq!(b.output_dim(), case.out[0].len());
        let out: Vec<f32> = case.out.iter().flatten().copied().collect();
        let obs: Vec<f32> = io.task_obs.iter().flatten().copied().collect();
        let (mut a, mut w, mut g) = (
            vec![0.0; batch * io.num_joints],
            vec![0.0; batch * 2 * io.num_joints],
            vec![0.0; batch * b.subgoal_dim()],
        );
        b.compose(&out, &obs, batch, &mut a, BlendTrace { weights: &mut w, subgoals: &mut g });
        close(&a, case.actions.iter().flatten().copied(), "actions");
        close(&w, case.weights.iter().flatten().flatten().copied(), "weights");
        close(&g, case.subgoals.iter().flatten().copied(), "subgoals");
        // Weights of every joint sum to one; subgoals respect the clamps.
        for r in 0..batch {
            for j in 0..io.num_joints {
                let s = w[r * 2 * io.num_joints + j] + w[(r * 2 + 1) * io.num_joints + j];
                assert!((s - 1.0).abs() < 1e-6);
            }
        }
        assert!(g.iter().all(|v| v.abs() <= 2.0));
    }
}
