//! Loading exported policies: parity with torch on a fixture, the shipped skills, and every error.

use std::path::{Path, PathBuf};

use sb_blend::{Policy, PolicyError};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

#[derive(serde::Deserialize)]
struct Io {
    obs: Vec<Vec<f32>>,
    actions: Vec<Vec<f32>>,
}

#[test]
fn matches_torch_on_the_fixture_at_every_batch_size() {
    let p = Policy::load(data().join("tiny_policy")).unwrap();
    let io: Io = serde_json::from_str(&std::fs::read_to_string(data().join("tiny_io.json")).unwrap()).unwrap();
    let (d, a) = (p.meta.obs_dim, p.meta.action_dim);
    for batch in [1, 7, 16, 40] {
        let obs: Vec<f32> = io.obs[..batch].iter().flatten().copied().collect();
        let mut out = vec![0.0; batch * a];
        p.act(&obs, batch, &mut out);
        for r in 0..batch {
            for k in 0..a {
                let (got, want) = (out[r * a + k], io.actions[r][k]);
                assert!((got - want).abs() <= 1e-5, "batch {batch} row {r} action {k}: {got} vs torch {want}");
            }
        }
        assert_eq!(obs.len(), batch * d);
    }
}

#[test]
fn shipped_policies_load_and_run() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/policies");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
        if !entry.path().join("policy.json").is_file() {
            continue;
        }
        let p = Policy::load(entry.path()).unwrap();
        let mut out = vec![0.0; 19];
        if p.meta.blend.is_some() {
            // A task blender: its network feeds the frozen skills it carries.
            let b = sb_blend::BlendedPolicy::load(entry.path()).unwrap();
            let (k, ng) = (b.blender.skills.len(), b.blender.subgoal_dim());
            let gated = b.gate.as_ref().map_or(0, |g| g.extra_dim());
            let per_skill = match b.blender.weighting {
                sb_blend::Weighting::PerJoint => 19,
                sb_blend::Weighting::Scalar => 1, // one weight per skill (the Tables' scalar row)
            };
            // An ExBody-style blender also sets the torso and arm targets itself (the Tables' row).
            let posture = b.blender.posture.as_ref().map_or(0, |p| p.joints.len());
            assert_eq!(p.meta.action_dim, ng + k * per_skill + gated + posture, "{}", entry.path().display());
            let (mut w, mut g) = (vec![0.0; k * 19], vec![0.0; ng]);
            // It acts on the task observation; any memory it reads it keeps itself.
            b.act(&vec![0.0; b.obs_dim()], 1, &mut out, sb_blend::BlendTrace { weights: &mut w, subgoals: &mut g });
            assert!(w.iter().all(|x| (0.0..=1.0).contains(x)));
        } else {
            assert_eq!(p.meta.action_dim, 19);
            p.act(&vec![0.0; p.meta.obs_dim], 1, &mut out);
        }
        assert!(out.iter().all(|x| x.is_finite()), "{}", entry.path().display());
        n += 1;
    }
    assert!(n >= 4, "expected the shipped skills and blenders, found {n}");
    eprintln!("{n} shipped policies checked");
}

fn copy_fixture(tmp: &Path) -> PathBuf {
    let d = tmp.join("p");
    std::fs::create_dir_all(&d).unwrap();
    for f in ["policy.json", "policy.safetensors"] {
        std::fs::copy(data().join("tiny_policy").join(f), d.join(f)).unwrap();
    }
    d
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-blend-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn errors_name_the_problem() {
    let t = tmpdir("errors");
    let e = Policy::load(t.join("nowhere")).unwrap_err();
    assert!(matches!(e, PolicyError::Missing(_)) && e.to_string().contains("policy.json"), "{e}");

    let d = copy_fixture(&t);
    std::fs::write(d.join("policy.safetensors"), b"\x08\x00\x00\x00\x00\x00\x00\x00garbage").unwrap();
    let e = Policy::load(&d).unwrap_err();
    assert!(matches!(e, PolicyError::Weights { .. }) && e.to_string().contains("corrupted weights"), "{e}");

    let d = copy_fixture(&t);
    std::fs::write(d.join("policy.json"), "{not json").unwrap();
    let e = Policy::load(&d).unwrap_err();
    assert!(e.to_string().contains("corrupted sidecar"), "{e}");

    let d = copy_fixture(&t);
    let meta = std::fs::read_to_string(d.join("policy.json")).unwrap();
    std::fs::write(
        d.join("policy.json"),
        meta.replace("\"layers\": [\n    12,\n    32", "\"layers\": [\n    12,\n    31"),
    )
    .unwrap();
    let e = Policy::load(&d).unwrap_err();
    assert!(e.to_string().contains("shape"), "{e}");

    let d = copy_fixture(&t);
    std::fs::write(d.join("policy.json"), meta.replace(sb_blend::policy::FORMAT, "other/9")).unwrap();
    assert!(Policy::load(&d).unwrap_err().to_string().contains("format"));

    let d = copy_fixture(&t);
    std::fs::write(d.join("policy.json"), meta.replace("\"obs_dim\": 12", "\"obs_dim\": 13")).unwrap();
    assert!(Policy::load(&d).unwrap_err().to_string().contains("do not match"));
    std::fs::remove_dir_all(&t).unwrap();
}

#[test]
fn refuses_non_finite_weights_naming_the_tensor() {
    // The fixture's first-layer biases are partly NaN (make_fixture.py); tests/test_bad_policy.py
    // loads the same files with the Python loader.
    let e = Policy::load(data().join("nan_policy")).unwrap_err().to_string();
    assert!(e.contains("tensor mlp.0.bias holds a non-finite value (NaN at index 0)"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn refuses_a_blender_with_feedback_in_one_line() {
    // `blend.feedback: true` marked a blender that read its own previous output: no longer
    // supported, so refused rather than run without it (`false`, or no key, loads).
    let t = tmpdir("feedback");
    let d = copy_fixture(&t);
    let meta = std::fs::read_to_string(d.join("policy.json")).unwrap();
    let blend = |on: bool| {
        format!(
            "{{\n  \"blend\": {{\"skills\": [], \"weighting\": \"per_joint\", \"task_goal_dim\": 0, \
             \"num_joints\": 5, \"feedback\": {on}}},"
        )
    };
    std::fs::write(d.join("policy.json"), meta.replacen('{', &blend(true), 1)).unwrap();
    let e = Policy::load(&d).unwrap_err().to_string();
    assert!(e.contains("blend.feedback") && e.contains("no longer supported"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    std::fs::write(d.join("policy.json"), meta.replacen('{', &blend(false), 1)).unwrap();
    assert!(Policy::load(&d).is_ok());
    std::fs::remove_dir_all(&t).unwrap();
}
