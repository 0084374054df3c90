//! The sb-eval binary: metrics JSON, determinism per seed, and one-line errors with exit status 2.

use std::path::{Path, PathBuf};
use std::process::Command;

use safetensors::tensor::{Dtype, TensorView};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-eval-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A random (untrained) h1_reaching policy in the export format.
fn random_reaching_policy(dir: &Path) {
    let layers = [69usize, 32, 19];
    let mut s = 7u32;
    let mut r = || {
        s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        ((s >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * 0.2
    };
    let mut data: Vec<(String, Vec<usize>, Vec<u8>)> = vec![
        ("normalizer.mean".into(), vec![69], vec![0u8; 69 * 4]),
        ("normalizer.std".into(), vec![69], [1.0f32; 69].iter().flat_map(|v| v.to_le_bytes()).collect()),
    ];
    for i in 0..2 {
        let w: Vec<u8> = (0..layers[i] * layers[i + 1]).flat_map(|_| r().to_le_bytes()).collect();
        data.push((format!("mlp.{}.weight", 2 * i), vec![layers[i + 1], layers[i]], w));
        data.push((format!("mlp.{}.bias", 2 * i), vec![layers[i + 1]], vec![0u8; layers[i + 1] * 4]));
    }
    let views: Vec<(String, TensorView)> =
        data.iter().map(|(n, sh, b)| (n.clone(), TensorView::new(Dtype::F32, sh.clone(), b).unwrap())).collect();
    safetensors::serialize_to_file(views, None, &dir.join("policy.safetensors")).unwrap();
    let meta = r#"{"format": "FORMAT", "env": "h1_reaching", "obs_dim": 69, "action_dim": 19,
      "obs_layout": {"goal": [0, 6]}, "action_scale": 0.25, "policy_dt": 0.02, "layers": [69, 32, 19],
      "activation": "elu", "normalizer_eps": 0.01}"#
        .replace("FORMAT", sb_blend::policy::FORMAT);
    std::fs::write(dir.join("policy.json"), meta).unwrap();
}

fn sb_eval(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sb-eval")).args(args).output().unwrap()
}

#[test]
fn writes_metrics_and_is_deterministic_per_seed() {
    let t = tmpdir("ok");
    random_reaching_policy(&t);
    let p = t.to_str().unwrap();
    let mut runs = vec![];
    for (seed, name) in [("3", "a.json"), ("3", "b.json"), ("4", "c.json")] {
        let json = t.join(name);
        let out = sb_eval(&[
            "--skill",
            "h1_reaching",
            "--policy",
            p,
            "--rollouts",
            "3",
            "--seed",
            seed,
            "--threads",
            "2",
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stdout).contains("| falls |"));
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        for key in [
            "accuracy",
            "base_roll",
            "base_pitch",
            "root_height",
            "dof_vel",
            "dof_torque",
            "dof_energy",
            "falls",
            "env_steps",
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        let energy = v["dof_vel"].as_f64().unwrap() * v["dof_torque"].as_f64().unwrap();
        assert!((v["dof_energy"].as_f64().unwrap() - energy).abs() < 1e-9);
        v.as_object_mut().unwrap().remove("wall_s");
        runs.push(v);
    }
    assert_eq!(runs[0], runs[1], "same seed, same metrics");
    assert_ne!(runs[0], runs[2], "another seed, other rollouts");
    std::fs::remove_dir_all(&t).unwrap();
}

#[test]
fn errors_are_one_line_with_status_2() {
    let t = tmpdir("err");
    random_reaching_policy(&t);
    std::fs::create_dir_all(t.join("broken")).unwrap();
    std::fs::write(t.join("broken/policy.json"), "{").unwrap();
    std::fs::write(t.join("broken/policy.safetensors"), "x").unwrap();
    let p = t.to_str().unwrap();
    let broken = t.join("broken");
    let nan = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nan_policy");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--task", "cabinet_close"], "unknown task"),
        (vec!["--task", "h1_walking"], "unknown task"),
        (vec!["--skill", "h1_reaching", "--task", "far_reach"], "not both"),
        (vec!["--task", "far_reach", "--policy", p], "trained on h1_reaching, not far_reach"),
        (vec!["--skill", "h1_flying"], "unknown skill"),
        (vec!["--skill", "h1_reaching", "--policy", "/nonexistent"], "missing policy file"),
        (vec!["--skill", "h1_reaching", "--policy", broken.to_str().unwrap()], "corrupted sidecar"),
        (vec!["--skill", "h1_walking", "--policy", p], "trained on h1_reaching"),
        (vec!["--skill", "h1_reaching", "--policy", p, "--rollouts", "0"], "rollouts"),
        (
            vec!["--skill", "h1_reaching", "--policy", nan.to_str().unwrap()],
            "tensor mlp.0.bias holds a non-finite value",
        ),
        (vec!["--skill", "h1_reaching", "--policy", p, "--rollouts", "10000000"], "not enough memory"),
        (vec!["--skill", "h1_reaching", "--policy", p, "--threads", "10000"], "threads = 10000 is more than"),
    ];
    for (args, needle) in cases {
        let out = sb_eval(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && !err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    // An unwritable --json is found before the evaluation: no table, no rollouts run.
    let out = sb_eval(&["--skill", "h1_reaching", "--policy", p, "--json", "/nonexistent/m.json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write /nonexistent/m.json") && !err.contains("%"), "{err}");
    assert!(out.stdout.is_empty(), "evaluated before failing: {}", String::from_utf8_lossy(&out.stdout));
    // Bad output paths are found before the evaluation too: a folder, or two outputs in one file.
    let json = t.join("m.json");
    let (j, states, video) = (json.to_str().unwrap(), t.join("v.states.json"), t.join("v.mp4"));
    let (states, video) = (states.to_str().unwrap(), video.to_str().unwrap());
    for (args, needle) in [
        (vec!["--json", p], "--json"),
        (vec!["--mcap", p], "--mcap"),
        (vec!["--json", j, "--mcap", j], "--json and --mcap name the same file"),
        (vec!["--json", states, "--video", video], "--json and --video's states name the same file"),
    ] {
        let out = sb_eval(&[&["--skill", "h1_reaching", "--policy", p][..], &args].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && err.trim().lines().count() == 1, "{args:?}: {err}");
        assert!(out.stdout.is_empty() && !json.exists(), "{args:?}: evaluated before failing");
    }
    // clap's own errors read like every other.
    let out = sb_eval(&["--skill", "h1_reaching", "--rollouts", "x"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("sb-eval: error:") && err.trim().lines().count() == 1, "{err}");
    assert_eq!(sb_eval(&["--help"]).status.code(), Some(0));
    // A policy whose input width does not fit the env.
    let meta = std::fs::read_to_string(t.join("policy.json")).unwrap();
    std::fs::write(t.join("policy.json"), meta.replace("\"h1_reaching\"", "\"h1_squatting\"")).unwrap();
    let out = sb_eval(&["--skill", "h1_squatting", "--policy", p, "--rollouts", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("takes 69 observations") && !err.contains("simulator setting"), "{err}");
    std::fs::remove_dir_all(&t).unwrap();
}

#[test]
fn command_grid_reports_every_component_and_is_deterministic() {
    let t = tmpdir("grid");
    let mut runs = vec![];
    for k in 0..2 {
        let json = t.join(format!("grid{k}.json"));
        let out = sb_eval(&[
            "--skill",
            "h1_walking",
            "--commands",
            "grid",
            "--rollouts",
            "6",
            "--seed",
            "3",
            "--threads",
            "1",
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        runs.push(m);
    }
    let c = &runs[0]["commands"];
    assert_eq!(c["cells"].as_array().unwrap().len(), 45);
    for key in ["vx_error", "vy_error", "yaw_rate_error", "zero_command_drift", "zero_command_speed"] {
        let v = c[key].as_f64().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
    }
    // A mean over a gait cycle is never further from the command than its samples on average
    // (|mean(v) − c| ≤ mean|v − c|), up to the cycle means starting a cycle later in each hold.
    for axis in ["vx_error", "vy_error", "yaw_rate_error"] {
        let (step, cycle) = (c[axis].as_f64().unwrap(), c[format!("{axis}_cycle_mean")].as_f64().unwrap());
        assert!(cycle.is_finite() && cycle <= step + 0.02, "{axis}: cycle means {cycle}, steps {step}");
    }
    // Per command, the bias |mean(v) − c| is never more than the mean error mean|v − c| (same samples).
    for cell in c["cells"].as_array().unwrap().iter().filter(|x| x["samples"].as_u64().unwrap() > 0) {
        for (k, axis) in ["vx_error", "vy_error", "yaw_rate_error"].iter().enumerate() {
            let bias = (cell["velocity_mean"][k].as_f64().unwrap() - cell["command"][k].as_f64().unwrap()).abs();
            assert!(bias <= cell[axis].as_f64().unwrap() + 1e-6, "{cell}: {axis}");
        }
    }
    // A net displacement is never longer than the path: drift ≤ mean speed (up to sampling).
    let (drift, speed) = (c["zero_command_drift"].as_f64().unwrap(), c["zero_command_speed"].as_f64().unwrap());
    assert!(drift <= speed + 0.01, "drift {drift} > speed {speed}");
    let cell_falls: u64 = c["cells"].as_array().unwrap().iter().map(|x| x["falls"].as_u64().unwrap()).sum();
    assert_eq!(cell_falls, runs[0]["falls"].as_u64().unwrap());
    let ended: u64 = runs[0]["terminations"].as_array().unwrap().iter().map(|x| x["rollouts"].as_u64().unwrap()).sum();
    assert_eq!(ended, cell_falls, "every fall has its cause");
    // Six 24-s rollouts switching every 2–4 s visit many grid commands.
    let visited = c["cells"].as_array().unwrap().iter().filter(|x| x["samples"].as_u64().unwrap() > 0).count();
    assert!(visited >= 20, "{visited} commands visited");
    assert_eq!(runs[0]["commands"], runs[1]["commands"]);
    assert_eq!(runs[0]["accuracy"], runs[1]["accuracy"]);
}

#[test]
fn command_grid_is_refused_outside_walking() {
    let out = sb_eval(&["--skill", "h1_reaching", "--commands", "grid", "--rollouts", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("applies to h1_walking") && err.lines().count() == 1, "{err}");
}

#[test]
fn scripted_blenders_run_every_task_deterministically_and_log_their_weights() {
    let t = tmpdir("scripted");
    for task in ["far_reach", "box_push"] {
        let mut runs = vec![];
        for k in 0..2 {
            let json = t.join(format!("{task}{k}.json"));
            let mcap = t.join(format!("{task}{k}.mcap"));
            let out = sb_eval(&[
                "--task",
                task,
                "--policy",
                "scripted",
                "--rollouts",
                "2",
                "--seed",
                "1",
                "--threads",
                "2",
                "--json",
                json.to_str().unwrap(),
                "--mcap",
                mcap.to_str().unwrap(),
            ]);
            assert!(out.status.success(), "{task}: {}", String::from_utf8_lossy(&out.stderr));
            let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
            let acc = m["accuracy"].as_f64().unwrap();
            assert!(acc.is_finite() && acc >= 0.0, "{task}: accuracy {acc}");
            // BoxPush reports what leaving the cube alone scores: (|Δx| + |Δy|) / 3 with the goal
            // U[0, 0.1] ahead and U[−0.5, 0.5] sideways of the cube, so within (0, 0.2] m.
            match m.get("accuracy_untouched").and_then(|u| u.as_f64()) {
                Some(u) => assert!(task == "box_push" && u > 0.0 && u <= 0.2, "{task}: untouched {u}"),
                None => assert_eq!(task, "far_reach"),
            }
            m.as_object_mut().unwrap().remove("wall_s");
            runs.push(m);
            // The log carries the blend (weights and subgoals), as for a learned blender.
            let bytes = std::fs::read(&mcap).unwrap();
            assert!(bytes.windows(b"/blend".len()).any(|w| w == b"/blend"), "{task}: no blend channel");
        }
        assert_eq!(runs[0], runs[1], "{task}: the script is deterministic");
    }
    std::fs::remove_dir_all(&t).unwrap();
}

#[test]
fn scripted_is_refused_for_skills_and_needs_real_skills() {
    let t = tmpdir("scripted_err");
    std::fs::create_dir_all(t.join("h1_walking")).unwrap();
    random_reaching_policy(&t.join("h1_walking"));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--skill", "h1_reaching", "--policy", "scripted"], "applies to tasks"),
        (vec!["--task", "far_reach", "--skills-dir", "/tmp"], "goes with --policy scripted"),
        (vec!["--task", "far_reach", "--policy", "scripted", "--skills-dir", "/nonexistent"], "missing policy file"),
        (
            vec!["--task", "far_reach", "--policy", "scripted", "--skills-dir", t.to_str().unwrap()],
            "not an h1_walking skill policy",
        ),
    ];
    for (args, needle) in cases {
        let out = sb_eval(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && err.trim().lines().count() == 1, "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&t).unwrap();
}

#[test]
fn reaching_reports_its_error_by_region_of_the_target_space() {
    let t = tmpdir("regions");
    let json = t.join("m.json");
    let out = sb_eval(&[
        "--skill",
        "h1_reaching",
        "--rollouts",
        "4",
        "--seed",
        "2",
        "--threads",
        "2",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let regions = m["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 7);
    // "all targets" holds both hands of every switch, and its mean is the accuracy.
    let all = &regions[0];
    assert_eq!(all["samples"].as_u64().unwrap(), 2 * m["accuracy_samples"].as_u64().unwrap());
    assert!((all["error"].as_f64().unwrap() - m["accuracy"].as_f64().unwrap()).abs() < 1e-9);
    let parts: u64 = regions[1..].iter().map(|r| r["samples"].as_u64().unwrap()).sum();
    assert!(parts > 0 && regions.iter().all(|r| r["samples"].as_u64().unwrap() <= all["samples"].as_u64().unwrap()));
    assert!(String::from_utf8_lossy(&out.stdout).contains("| reaching, high, z > +0.50 m (FarReach) |"));
    // Other envs have no regions.
    let out = sb_eval(&["--skill", "h1_walking", "--rollouts", "1", "--json", json.to_str().unwrap()]);
    assert!(out.status.success());
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(m.get("regions").is_none());
    std::fs::remove_dir_all(&t).unwrap();
}
