//! sb-eval: fast rollouts of a frozen policy with the paper's metrics.
//!
//!     sb-eval --skill h1_walking --command 1,0 --rollouts 20 --seed 0 --threads 2 --json metrics.json
//!     sb-eval --skill h1_reaching --policy assets/policies/h1_reaching
//!     sb-eval --task far_reach --rollouts 20 --mcap far_reach.mcap
//!     sb-eval --task box_push --policy scripted

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use clap::Parser;
use sb_blend::eval::{evaluate, Controller, EvalSpec, Metrics, StepView};
use sb_blend::mcap_log::{part_path, Layout, McapLog};
use sb_sim::envs::{EnvKind, Skill};
use sb_sim::{default_urdf_path, RobotModel};

#[derive(Parser)]
#[command(
    about = "Evaluate a frozen SkillBlender policy: rollouts in parallel, the paper's metrics as a table and JSON.",
    long_about = "Evaluate a frozen SkillBlender policy with the protocol of the official evaluation: no \
observation noise, no friction randomisation, no pushes; the action delay, action noise and base-mass \
randomisation stay on; deterministic actions. Skills run 24 s (walking) or 8 s (the others) per rollout; \
far_reach 25 s with a new target every 5 s (accuracy read at each switch); box_push 2.5 s (accuracy: the \
cube's distance to its goal at the end). Falls are episodes ended early: the report names what ended each \
(the `terminate_on` link and what it touched: the ground, an object, or the robot itself, as the official \
termination counts self-contact too) and the root height then."
)]
struct Args {
    /// Skill env: h1_walking, h1_reaching, h1_squatting, h1_stepping.
    #[arg(long)]
    skill: Option<String>,
    /// High-level task env, e.g. far_reach (a blender over frozen skills); an unknown name lists them all.
    #[arg(long)]
    task: Option<String>,
    /// Policy directory (policy.json + policy.safetensors); default: assets/policies/<skill or task>.
    /// With --task, `scripted` runs the task's hand-written blender over the skills in
    /// --skills-dir instead (deterministic, no learning: the ceiling check of the skills).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Where `--policy scripted` finds its skills, one directory per skill (default: assets/policies).
    #[arg(long)]
    skills_dir: Option<PathBuf>,
    /// Number of rollouts (one env each, run in parallel).
    #[arg(long, default_value_t = 20)]
    rollouts: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Walking command vx,vy in m/s (heading held at 0); default: the training distribution.
    #[arg(long, value_delimiter = ',')]
    command: Option<Vec<f32>>,
    /// Walking: `grid` runs the command-grid protocol instead: every rollout walks through commands
    /// of the grid vx ∈ {−0.5, 0, 0.5, 1, 1.5} × vy ∈ {−0.5, 0, 0.5} m/s × ωz ∈ {−1, 0, 1} rad/s,
    /// each held 2–4 s; reports |v − cmd| per component (from 1 s after each change) of the
    /// instantaneous base velocity and of its means over 0.64-s gait cycles (without the sway of
    /// stepping), drift at the zero command, per-command errors (JSON; `python -m
    /// skillblender.evaluate_skill … --plot` draws them) and falls.
    #[arg(long, value_parser = ["grid"])]
    commands: Option<String>,
    /// Write an MCAP log of rollout 0's episode here (Foxglove: 3D robot, reward terms, torque; docs/foxglove.md).
    #[arg(long)]
    mcap: Option<PathBuf>,
    /// With --mcap: log every rollout, side by side on a grid of floor tiles 4 m apart, rollout k
    /// under the topics /rollout_k/… and the frames rollout_k/….
    #[arg(long, requires = "mcap")]
    mcap_all: bool,
    /// Write a video of rollout 0's episode here (.mp4 or .gif): its states replayed in MuJoCo's
    /// offscreen renderer by `python3 -m skillblender.render --replay` (the package's `render`
    /// extra; `SKILLBLENDER_PYTHON` names another interpreter).
    #[arg(long)]
    video: Option<PathBuf>,
    /// Write the metrics as JSON here (`"partial": true` if interrupted: the rollouts that had ended).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Robot file.
    #[arg(long)]
    urdf: Option<PathBuf>,
}

fn main() -> ExitCode {
    // Ctrl-C or `kill` (SIGTERM) stops the rollouts at the next step; the log is finished and the
    // metrics of the rollouts that had ended are written, marked partial.
    let stop = Arc::new(AtomicUsize::new(0));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize) {
            eprintln!("sb-eval: error: cannot install the signal handler: {e}");
            return ExitCode::from(2);
        }
    }
    let args = match Args::try_parse() {
        Ok(args) => args,
        Err(e) if !e.use_stderr() => {
            let _ = e.print(); // --help, --version
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's own message, on one line like every other error: what it says before its
            // usage block, joined, then a hint.
            let text = e.to_string();
            let said: Vec<&str> = text
                .lines()
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .map(|l| l.trim().trim_start_matches("error: "))
                .filter(|l| !l.is_empty())
                .collect();
            eprintln!("sb-eval: error: {} (sb-eval --help lists the options)", said.join(" "));
            return ExitCode::from(2);
        }
    };
    match run(args, &stop) {
        // Interrupted: 128 + the signal, as a shell reports a process killed by it.
        Ok(()) => match stop.load(Ordering::Relaxed) {
            0 => ExitCode::SUCCESS,
            sig => ExitCode::from(128 + sig as u8),
        },
        Err(e) => {
            eprintln!("sb-eval: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// A file written whole or not at all: `<path>.part`, created up front (so an unwritable path
/// fails before the evaluation), renamed to `<path>` once complete, removed if never completed.
struct PendingFile {
    path: PathBuf,
    part: PathBuf,
    file: Option<File>,
}

impl PendingFile {
    fn create(path: &Path) -> Result<Self, String> {
        let part = part_path(path);
        let file = File::create(&part).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(Self { path: path.to_path_buf(), part, file: Some(file) })
    }

    fn commit(mut self, text: &str) -> Result<(), String> {
        let mut file = self.file.take().expect("committed once");
        let done = file
            .write_all(text.as_bytes())
            .and_then(|_| file.sync_all())
            .and_then(|_| std::fs::rename(&self.part, &self.path))
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()));
        if done.is_err() {
            let _ = std::fs::remove_file(&self.part);
        }
        done
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.part);
        }
    }
}

fn run(args: Args, stop: &Arc<AtomicUsize>) -> Result<(), String> {
    if let Some(dir) = &args.policy {
        // A policy of a declared task carries its declaration (task.json): no SKILLBLENDER_TASKS needed.
        sb_sim::envs::declared::declare_beside(dir).map_err(|e| e.to_string())?;
    }
    let (name, kind) = env_of(&args)?;
    let name = name.to_owned();
    let (command, command_grid) = check_args(&args, kind)?;
    check_outputs(&args)?;
    let controller = Controller::load(kind, args.policy.as_deref(), args.skills_dir.as_deref())?;
    let model = RobotModel::load(args.urdf.unwrap_or_else(default_urdf_path)).map_err(|e| e.to_string())?;
    let json = args.json.as_deref().map(PendingFile::create).transpose()?;
    let spec = EvalSpec {
        env: kind,
        rollouts: args.rollouts,
        seed: args.seed,
        threads: args.threads,
        command,
        command_grid,
        stop: Some(Arc::clone(stop)),
        observed: if args.mcap_all { args.rollouts } else { 1 },
    };
    let mut last = 0;
    let mut progress = |done: usize, total: usize| {
        let pct = done * 100 / total;
        if pct >= last + 10 || done == total {
            last = pct;
            eprint!("\r{name}: {pct:3}% ({done}/{total} steps × {} rollouts)", args.rollouts);
            let _ = std::io::stderr().flush();
        }
    };
    let layout = if args.mcap_all { Layout::Grid(args.rollouts) } else { Layout::Single };
    let mut log = args.mcap.as_deref().map(|p| McapLog::create(p, &model, layout)).transpose()?;
    let mut frames: Vec<serde_json::Value> = vec![];
    let mut scene = serde_json::Value::Null;
    let mut observer = |v: &StepView| -> Result<(), String> {
        // Video: rollout 0's state every other policy step (25 fps).
        if args.video.is_some() && v.rollout == 0 && v.active && v.step.is_multiple_of(2) {
            if v.step == 0 {
                scene = describe_objects(v.world);
            }
            frames.push(video_frame(v.world));
        }
        match log.as_mut() {
            Some(log) => log_step(log, v),
            None => Ok(()),
        }
    };
    let m = evaluate(&model, &controller, &spec, &mut progress, &mut observer).map_err(|e| e.to_string())?;
    if let Some(log) = log.take() {
        log.finish()?;
    }
    eprintln!();
    if m.partial {
        eprintln!(
            "sb-eval: interrupted after {} steps: {} of {} rollouts had ended; the metrics cover those (partial)",
            m.env_steps / args.rollouts,
            m.rollouts,
            args.rollouts
        );
    }
    print_table(&m);
    // The metrics first: a video that fails to encode must not lose them.
    if let Some(json) = json {
        json.commit(&(serde_json::to_string_pretty(&m).map_err(|e| e.to_string())? + "\n"))?;
    }
    if let Some(video) = &args.video {
        let fps = 0.5 / controller_dt();
        write_video(video, scene, frames, fps)?;
    }
    Ok(())
}

/// The env `--skill` or `--task` names.
fn env_of(args: &Args) -> Result<(&str, EnvKind), String> {
    match (&args.skill, &args.task) {
        (Some(_), Some(_)) => Err("pass either --skill or --task, not both".into()),
        (None, None) => Err("pass --skill <name> or --task <name>".into()),
        (Some(s), None) => Ok((
            s.as_str(),
            Skill::from_name(s)
                .map(EnvKind::Skill)
                .ok_or_else(|| format!("unknown skill `{s}` (known: {})", names(false)))?,
        )),
        (None, Some(t)) => Ok((
            t.as_str(),
            EnvKind::from_name(t)
                .filter(|k| k.task().is_some())
                .ok_or_else(|| format!("unknown task `{t}` (known: {})", names(true)))?,
        )),
    }
}

/// The flags that depend on the env, checked before anything loads: (`--command`, `--commands`).
fn check_args(args: &Args, kind: EnvKind) -> Result<(Option<[f32; 2]>, bool), String> {
    let walking = kind == EnvKind::Skill(Skill::Walking);
    let command = match &args.command {
        None => None,
        Some(c) if walking && (c.len() == 2 || c.len() == 3) && c.iter().all(|v| v.is_finite()) => Some([c[0], c[1]]),
        Some(_) if !walking => return Err("--command applies to h1_walking only".into()),
        Some(c) => return Err(format!("--command takes vx,vy (got {c:?})")),
    };
    let command_grid = args.commands.is_some();
    if command_grid && (!walking || command.is_some()) {
        return Err("--commands grid applies to h1_walking, without --command".into());
    }
    if let Some(v) = &args.video {
        let ext = v.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        if ext != "mp4" && ext != "gif" {
            return Err(format!("--video writes .mp4 or .gif, not {}", v.display()));
        }
    }
    if args.rollouts == 0 {
        return Err("--rollouts must be ≥ 1".into());
    }
    if args.skills_dir.is_some() && args.policy.as_deref() != Some(Path::new("scripted")) {
        return Err("--skills-dir goes with --policy scripted".into());
    }
    if kind.task().is_none() && args.policy.as_deref() == Some(Path::new("scripted")) {
        return Err("--policy scripted applies to tasks (--task)".into());
    }
    Ok((command, command_grid))
}

/// One step of an observed rollout into the MCAP log: its scene at the start, transforms, the
/// blend, and the metrics' per-step values.
fn log_step(log: &mut McapLog, v: &StepView) -> Result<(), String> {
    if !v.active || !log.logs(v.rollout) {
        return Ok(()); // the rollout ended: the log holds exactly its episode
    }
    let i = v.rollout;
    if v.step == 0 {
        log.write_scene(i, v.world, v.time)?;
    }
    log.write_transforms(i, v.world, v.time)?;
    if let Some(b) = &v.blend {
        log.write_blend(i, v.time, b)?;
    }
    let j = v.world.joints();
    let b = v.world.base();
    let mut values: Vec<(&str, f64)> = vec![];
    if v.step > 0 {
        // Rewards belong to a step: the state at t = 0 has none.
        values.extend(v.reward_names.iter().zip(v.terms).map(|(n, t)| (*n, *t as f64)));
        values.push(("reward", v.reward as f64));
    }
    values.push(("torque_abs_mean", j.tau.iter().map(|t| t.abs() as f64).sum::<f64>() / j.tau.len() as f64));
    values.push(("power", j.tau.iter().zip(&j.qd).map(|(t, q)| (t * q).abs() as f64).sum()));
    values.push(("root_height", b.position.z as f64));
    values.push(("roll", b.rpy[0] as f64));
    values.push(("pitch", b.rpy[1] as f64));
    if let Some(e) = v.task_error {
        values.push(("task_error", e));
    }
    log.write_metrics(i, v.time, &values)
}

/// Every output path, checked before any rollout runs: none is a folder, and no two name the
/// same file (the video's recorded states included), so no evaluation is lost to a bad path.
fn check_outputs(args: &Args) -> Result<(), String> {
    let states = args.video.as_deref().map(|v| v.with_extension("states.json"));
    let outputs: Vec<(&str, &Path)> = [
        ("--json", args.json.as_deref()),
        ("--mcap", args.mcap.as_deref()),
        ("--video", args.video.as_deref()),
        ("--video's states", states.as_deref()),
    ]
    .into_iter()
    .filter_map(|(flag, p)| p.map(|p| (flag, p)))
    .collect();
    for (flag, p) in &outputs {
        if p.is_dir() {
            return Err(format!("{flag} {} is a folder: name a file", p.display()));
        }
    }
    let same = |a: &Path, b: &Path| std::path::absolute(a).ok() == std::path::absolute(b).ok();
    for (i, (flag, p)) in outputs.iter().enumerate() {
        if let Some((other, _)) = outputs[i + 1..].iter().find(|(_, q)| same(p, q)) {
            return Err(format!("{flag} and {other} name the same file, {}", p.display()));
        }
    }
    Ok(())
}

fn controller_dt() -> f64 {
    sb_sim::SimConfig::default().policy_dt() as f64
}

/// The scene's objects as `skillblender.render.Renderer` takes them (`VecEnv.state()["objects"]`).
fn describe_objects(w: &sb_sim::World) -> serde_json::Value {
    use sb_sim::scene::{ObjectKind, Shape};
    let objects: Vec<serde_json::Value> = w
        .objects()
        .iter()
        .map(|o| {
            let mut d = serde_json::json!({
                "name": o.spec.name,
                "marker": matches!(o.spec.kind, ObjectKind::Marker),
                "rgba": o.spec.color,
            });
            match o.spec.shape {
                Shape::Cuboid { half_extents } => d["box_half_extents"] = serde_json::json!(half_extents.to_array()),
                Shape::Sphere { radius } => d["sphere_radius"] = serde_json::json!(radius),
            }
            d
        })
        .collect();
    serde_json::Value::Array(objects)
}

/// One replay frame: base pose, joint angles, object poses.
fn video_frame(w: &sb_sim::World) -> serde_json::Value {
    let b = w.base();
    let r = b.rotation;
    let (pos, quat): (Vec<[f32; 3]>, Vec<[f32; 4]>) = (0..w.objects().len())
        .map(|k| {
            let p = w.object_pose(k);
            (p.translation.to_array(), [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w])
        })
        .unzip();
    serde_json::json!({
        "base_pos": b.position.to_array(),
        "base_quat_xyzw": [r.x, r.y, r.z, r.w],
        "q": w.joints().q,
        "object_pos": pos,
        "object_quat_xyzw": quat,
    })
}

/// Writes the recorded states next to `video` and has the Python renderer encode them.
fn write_video(
    video: &Path,
    objects: serde_json::Value,
    frames: Vec<serde_json::Value>,
    fps: f64,
) -> Result<(), String> {
    let states = video.with_extension("states.json");
    let record = serde_json::json!({
        "joint_names": sb_sim::h1::JOINT_NAMES,
        "objects": objects,
        "fps": fps,
        "frames": frames,
    });
    std::fs::write(&states, record.to_string()).map_err(|e| format!("cannot write {}: {e}", states.display()))?;
    let python = std::env::var("SKILLBLENDER_PYTHON").unwrap_or_else(|_| "python3".into());
    let mut child = std::process::Command::new(&python)
        .args(["-m", "skillblender.render", "--replay"])
        .arg(&states)
        .arg("--out")
        .arg(video)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run `{python} -m skillblender.render` for --video: {e}"))?;
    // The renderer's progress reports (`rendering: 40% (…)`, one per tenth) are relayed as they
    // come; anything else it says is the error message, if it fails.
    let mut said = String::new();
    if let Some(stderr) = child.stderr.take() {
        for chunk in std::io::BufRead::split(std::io::BufReader::new(stderr), b'\r') {
            let chunk = String::from_utf8_lossy(&chunk.unwrap_or_default()).into_owned();
            for line in chunk.split('\n').map(str::trim).filter(|l| !l.is_empty()) {
                match line.strip_prefix("rendering: ") {
                    Some(progress) => eprint!("\rsb-eval: rendering the video: {progress}"),
                    None => said += &format!("{} ", line.trim_start_matches("render: error: ")),
                }
            }
        }
        eprintln!();
    }
    let status = child.wait().map_err(|e| format!("--video: the renderer did not finish: {e}"))?;
    if !status.success() {
        return Err(format!(
            "--video: `{python} -m skillblender.render` failed (the states are kept in {}): {}",
            states.display(),
            said.trim()
        ));
    }
    let _ = std::fs::remove_file(&states);
    eprintln!("sb-eval: video of rollout 0 written to {}", video.display());
    Ok(())
}

fn names(tasks: bool) -> String {
    EnvKind::all().into_iter().filter(|k| k.task().is_some() == tasks).map(|k| k.name()).collect::<Vec<_>>().join(", ")
}

/// The table's accuracy row (its description may hold `|`, which a markdown cell must escape).
fn accuracy_row(m: &Metrics) -> String {
    let metric = m.accuracy_metric.replace('|', "\\|");
    if m.accuracy_samples == 0 {
        return format!("| accuracy: {metric} | none: every rollout ended before its first reading |");
    }
    format!("| accuracy: {metric} | {:.4} ± {:.4} (n = {}) |", m.accuracy, m.accuracy_std, m.accuracy_samples)
}

fn print_table(m: &Metrics) {
    let partial = if m.partial { ", partial: interrupted" } else { "" };
    println!("| {} ({} rollouts × {} s{partial}) | value |", m.env, m.rollouts, m.episode_s);
    println!("|---|---|");
    println!("{}", accuracy_row(m));
    if let Some(u) = m.accuracy_untouched {
        println!("| for scale: the same after the first control step (what doing nothing scores) | {u:.4} |");
    }
    println!("| mean \\|roll\\| (rad) | {:.4} |", m.base_roll);
    println!("| mean \\|pitch\\| (rad) | {:.4} |", m.base_pitch);
    println!("| root height (m) | {:.4} |", m.root_height);
    println!("| mean \\|q̇\\| (rad/s) | {:.4} |", m.dof_vel);
    println!("| mean \\|τ\\| (N·m) | {:.4} |", m.dof_torque);
    println!("| energy = mean\\|q̇\\| × mean\\|τ\\| | {:.4} |", m.dof_energy);
    if let Some(c) = &m.commands {
        println!(
            "| command grid: mean \\|vx − cmd\\| / \\|vy − cmd\\| (m/s) | {:.4} / {:.4} |",
            c.vx_error, c.vy_error
        );
        println!("| command grid: mean \\|ωz − cmd\\| (rad/s) | {:.4} |", c.yaw_rate_error);
        println!(
            "| command grid, {:.2}-s gait-cycle means: \\|vx − cmd\\| / \\|vy − cmd\\| (m/s), \\|ωz − cmd\\| (rad/s) | {:.4} / {:.4}, {:.4} |",
            c.cycle_s, c.vx_error_cycle_mean, c.vy_error_cycle_mean, c.yaw_rate_error_cycle_mean
        );
        println!(
            "| command grid: zero command: net drift / mean planar speed (m/s) | {:.4} / {:.4} |",
            c.zero_command_drift, c.zero_command_speed
        );
        let worst = c
            .cells
            .iter()
            .filter(|x| x.samples > 0)
            .max_by(|a, b| (a.vx_error + a.vy_error).total_cmp(&(b.vx_error + b.vy_error)));
        if let Some(w) = worst {
            println!(
                "| worst command {:?}: \\|vx − cmd\\|, \\|vy − cmd\\|, \\|ωz − cmd\\| | {:.3}, {:.3}, {:.3} |",
                w.command, w.vx_error, w.vy_error, w.yaw_rate_error
            );
        }
    }
    for r in m.regions.iter().flatten() {
        println!("| reaching, {} | {:.4} m (n = {}) |", r.region, r.error, r.samples);
    }
    println!("| falls | {} / {} |", m.falls, m.rollouts);
    for t in &m.terminations {
        let what = if t.self_contact {
            "self-contact "
        } else if t.cause.contains('↔') {
            "contact "
        } else {
            ""
        };
        println!("| ended by {what}{} | {} rollouts (root at {:.2} m) |", t.cause, t.rollouts, t.base_height);
    }
    println!(
        "| env steps, wall time | {}, {:.2} s ({:.0} env steps/s incl. inference) |",
        m.env_steps,
        m.wall_s,
        m.env_steps as f64 / m.wall_s
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_accuracy_row_escapes_pipes_and_says_when_nothing_was_read() {
        let mut m = Metrics { accuracy_metric: "mean |box − goal| (m)".into(), ..Metrics::default() };
        m.accuracy = f64::NAN;
        let row = accuracy_row(&m);
        assert!(row.contains("mean \\|box − goal\\| (m)") && row.contains("none: every rollout ended"), "{row}");
        assert!(!row.contains("NaN"));
        (m.accuracy, m.accuracy_std, m.accuracy_samples) = (0.0123, 0.004, 7);
        assert!(accuracy_row(&m).ends_with("| 0.0123 ± 0.0040 (n = 7) |"));
    }
}
