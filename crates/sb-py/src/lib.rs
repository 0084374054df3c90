//! `skillblender._native`: the batched skill env for Python. Output arrays are numpy views of
//! buffers owned here and overwritten in place by every `reset`/`step` (zero-copy); stepping
//! releases the GIL.

use std::collections::HashMap;
use std::path::PathBuf;

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyError, PyMemoryError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sb_blend::eval::{evaluate as evaluate_policy, Controller, EvalSpec};
use sb_sim::envs::{self, Buffers, EnvConfig, EnvKind};
use sb_sim::scene::{ObjectKind, Shape};
use sb_sim::{h1, RobotModel, SimError};

fn to_py(e: SimError) -> PyErr {
    match e {
        SimError::Io { .. } => PyOSError::new_err(e.to_string()),
        SimError::Memory(_) => PyMemoryError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Links whose world poses `state()` reports.
const STATE_LINKS: [&str; 8] = [
    "left_wrist_link",
    "right_wrist_link",
    "left_ankle_link",
    "right_ankle_link",
    "left_knee_link",
    "right_knee_link",
    "torso_link",
    "pelvis",
];

#[pyclass(module = "skillblender._native")]
struct VecEnv {
    inner: envs::VecEnv,
    obs: Array2<f32>,
    privileged: Array2<f32>,
    rewards: Array1<f32>,
    dones: Array1<f32>,
    time_outs: Array1<f32>,
    terms: Array2<f32>,
    /// Wall time spent inside the Rust step, summed over calls; everything else a Python step
    /// costs (argument checks, GIL release and reacquire, the wrapper) is the binding's overhead,
    /// measured in the same process by bench/env_python_vs_rust.py.
    step_seconds: f64,
}

impl VecEnv {
    /// The env and its output buffers, borrowed apart.
    fn split(&mut self) -> (&mut envs::VecEnv, Buffers<'_>) {
        let b = Buffers {
            obs: self.obs.as_slice_mut().unwrap(),
            privileged: self.privileged.as_slice_mut().unwrap(),
            rewards: self.rewards.as_slice_mut().unwrap(),
            dones: self.dones.as_slice_mut().unwrap(),
            time_outs: self.time_outs.as_slice_mut().unwrap(),
            terms: self.terms.as_slice_mut().unwrap(),
        };
        (&mut self.inner, b)
    }
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (name, num_envs, urdf, seed=0, threads=None, overrides=None))]
    fn new(
        py: Python<'_>,
        name: &str,
        num_envs: usize,
        urdf: PathBuf,
        seed: u64,
        threads: Option<usize>,
        overrides: Option<HashMap<String, f64>>,
    ) -> PyResult<Self> {
        let kind = EnvKind::from_name(name).ok_or_else(|| {
            PyKeyError::new_err(format!("unknown env `{name}` (known: {})", envs::list_envs().join(", ")))
        })?;
        let mut cfg = EnvConfig::for_env(kind);
        let overrides = overrides.unwrap_or_default();
        cfg.apply(overrides.iter().map(|(k, v)| (k.as_str(), *v))).map_err(to_py)?;
        let model = RobotModel::load(&urdf).map_err(to_py)?;
        let inner = py.detach(|| envs::VecEnv::new(&model, kind, &cfg, num_envs, seed, threads)).map_err(to_py)?;
        let n = inner.num_envs();
        let nt = inner.reward_names().len();
        let mut env = Self {
            obs: Array2::zeros((n, inner.num_obs())),
            privileged: Array2::zeros((n, inner.num_privileged_obs())),
            rewards: Array1::zeros(n),
            dones: Array1::zeros(n),
            time_outs: Array1::zeros(n),
            terms: Array2::zeros((n, nt)),
            step_seconds: 0.0,
            inner,
        };
        let (inner, mut b) = env.split();
        inner.observe(&mut b).map_err(to_py)?;
        Ok(env)
    }

    /// The skills a task blends, in blend order (empty for a skill env).
    #[getter]
    fn task_skills(&self) -> Vec<&'static str> {
        self.inner.kind().task().map_or(vec![], |t| t.skills().to_vec())
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }
    #[getter]
    fn num_obs(&self) -> usize {
        self.inner.num_obs()
    }
    #[getter]
    fn num_privileged_obs(&self) -> usize {
        self.inner.num_privileged_obs()
    }
    #[getter]
    fn num_actions(&self) -> usize {
        self.inner.num_actions()
    }
    #[getter]
    fn max_episode_length(&self) -> u32 {
        self.inner.max_episode_steps()
    }
    #[getter]
    fn name(&self) -> &'static str {
        self.inner.kind().name()
    }
    #[getter]
    fn joint_names(&self) -> Vec<&'static str> {
        h1::JOINT_NAMES.to_vec()
    }
    #[getter]
    fn reward_names(&self) -> Vec<&'static str> {
        self.inner.reward_names()
    }
    /// Name → (start, stop) of each block of the actor observation.
    #[getter]
    fn obs_layout(&self) -> Vec<(&'static str, usize, usize)> {
        self.inner.obs_layout().into_iter().map(|(n, r)| (n, r.start, r.end)).collect()
    }

    /// (meaning, scale) of the goal block: block = scale ⊙ the quantity `meaning` names.
    #[getter]
    fn goal_encoding(&self) -> (&'static str, Vec<f32>) {
        let e = self.inner.goal_encoding();
        (e.meaning, e.scale.to_vec())
    }

    // Views of the output buffers: the same memory for the env's whole life.
    #[getter]
    fn obs<'py>(slf: Bound<'py, Self>) -> Bound<'py, PyArray2<f32>> {
        view(slf, |e| &e.obs)
    }
    #[getter]
    fn privileged_obs<'py>(slf: Bound<'py, Self>) -> Bound<'py, PyArray2<f32>> {
        view(slf, |e| &e.privileged)
    }
    #[getter]
    fn rewards<'py>(slf: Bound<'py, Self>) -> Bound<'py, PyArray1<f32>> {
        view(slf, |e| &e.rewards)
    }
    #[getter]
    fn dones<'py>(slf: Bound<'py, Self>) -> Bound<'py, PyArray1<f32>> {
        view(slf, |e| &e.dones)
    }
    #[getter]
    fn time_outs<'py>(slf: Bound<'py, Self>) -> Bound<'py, PyArray1<f32>> {
        view(slf, |e| &e.time_outs)
    }
    /// num_envs × num_terms, the dt-scaled value of every reward term at the last step.
    #[getter]
    fn reward_terms<'py>(slf: Bound<'py, Self>) -> Bound<'py, PyArray2<f32>> {
        view(slf, |e| &e.terms)
    }

    /// Resets every env and writes the first observations into the buffers.
    fn reset(&mut self, py: Python<'_>) -> PyResult<()> {
        let (inner, mut b) = self.split();
        py.detach(|| inner.reset(&mut b)).map_err(to_py)
    }

    /// One policy step. `actions`: float32, C-contiguous, shape (num_envs, num_actions); read in
    /// place. NaN or inf raises ValueError naming the env, and nothing is stepped.
    /// `paused` (bool per env, optional): those envs are not stepped (their observation stays;
    /// reward, done and time-out 0), for gymnasium's next-step autoreset.
    #[pyo3(signature = (actions, paused=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        paused: Option<PyReadonlyArray1<'_, bool>>,
    ) -> PyResult<()> {
        let shape = actions.shape();
        let want = [self.inner.num_envs(), self.inner.num_actions()];
        if shape != want {
            return Err(PyValueError::new_err(format!("actions must have shape {want:?}, got {shape:?}")));
        }
        let a = actions.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?;
        let paused = match &paused {
            Some(p) => Some(p.as_slice().map_err(|_| PyValueError::new_err("paused must be C-contiguous"))?),
            None => None,
        };
        let (inner, mut b) = self.split();
        let (r, seconds) = py.detach(|| {
            let t = std::time::Instant::now();
            let r = match paused {
                Some(p) => inner.step_except(a, &mut b, p),
                None => inner.step(a, &mut b),
            };
            (r, t.elapsed().as_secs_f64())
        });
        self.step_seconds += seconds;
        r.map_err(to_py)
    }

    /// Seconds spent inside the Rust step so far (all calls), for overhead measurements.
    #[getter]
    fn step_seconds(&self) -> f64 {
        self.step_seconds
    }

    /// Raw goals (num_envs × goal_dim): walking (vx, vy, ωz); reaching and far_reach both wrist
    /// targets; squatting the pelvis height; stepping both foot xy targets; box_push the cube's
    /// goal, position and velocity. World (env-local) frame.
    fn goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let c = self.inner.kind().goal_dim();
        let a = Array2::from_shape_vec((self.inner.num_envs(), c), self.inner.goals())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// The actor observation that ended each env's last episode (num_envs × num_obs, a copy;
    /// noise-free), written by the step that ended it.
    fn final_obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let a = Array2::from_shape_vec((self.inner.num_envs(), self.inner.num_obs()), self.inner.final_obs().to_vec())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// Holds the caller's goals (num_envs × goal_dim, the units of `goals()`) instead of
    /// sampling, until `release_goals()`. Skills only.
    fn set_goals(&mut self, goals: PyReadonlyArray2<'_, f32>) -> PyResult<()> {
        let c = self.inner.kind().goal_dim();
        let n = self.inner.num_envs();
        if goals.shape() != [n, c] {
            return Err(PyValueError::new_err(format!(
                "goals must have shape ({n}, {c}) for {}, got {:?}",
                self.inner.kind().name(),
                goals.shape()
            )));
        }
        let g = goals.as_slice().map_err(|_| PyValueError::new_err("goals must be contiguous"))?;
        self.inner.set_goals(g).map_err(to_py)
    }

    fn release_goals(&mut self) {
        self.inner.release_goals();
    }

    fn episode_lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.inner.episode_lengths().into_pyarray(py)
    }

    fn set_episode_lengths(&mut self, lengths: PyReadonlyArray1<'_, u32>) -> PyResult<()> {
        let l = lengths.as_slice().map_err(|_| PyValueError::new_err("lengths must be contiguous"))?;
        self.inner.set_episode_lengths(l).map_err(to_py)
    }

    /// Simulator state of every env (copies, for analysis): base pose and velocities, joints,
    /// link poses, foot contacts, time.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let envs = self.inner.envs();
        let n = envs.len();
        let nj = h1::NUM_JOINTS;
        let nl = STATE_LINKS.len();
        let v3 = |f: &dyn Fn(&sb_sim::World) -> [f32; 3]| {
            let mut a = Array2::<f32>::zeros((n, 3));
            for (i, e) in envs.iter().enumerate() {
                a.row_mut(i).as_slice_mut().unwrap().copy_from_slice(&f(e.world()));
            }
            a
        };
        let d = PyDict::new(py);
        d.set_item("base_pos", v3(&|w| w.base().position.to_array()).into_pyarray(py))?;
        d.set_item("base_lin_vel_world", v3(&|w| w.base().linvel_world.to_array()).into_pyarray(py))?;
        d.set_item("base_ang_vel_world", v3(&|w| w.base().angvel_world.to_array()).into_pyarray(py))?;
        d.set_item("base_lin_vel_body", v3(&|w| w.base().linvel_body.to_array()).into_pyarray(py))?;
        d.set_item("base_ang_vel_body", v3(&|w| w.base().angvel_body.to_array()).into_pyarray(py))?;
        d.set_item("projected_gravity", v3(&|w| w.base().projected_gravity.to_array()).into_pyarray(py))?;
        d.set_item("rpy", v3(&|w| w.base().rpy).into_pyarray(py))?;
        let mut quat = Array2::<f32>::zeros((n, 4));
        let (mut q, mut qd, mut tau) = (Array2::<f32>::zeros((n, nj)), Array2::zeros((n, nj)), Array2::zeros((n, nj)));
        let (mut lp, mut lq) = (Array3::<f32>::zeros((n, nl, 3)), Array3::<f32>::zeros((n, nl, 4)));
        let (mut ff, mut fc, mut time) =
            (Array3::<f32>::zeros((n, 2, 3)), Array2::<f32>::zeros((n, 2)), Array1::<f64>::zeros(n));
        for (i, e) in envs.iter().enumerate() {
            let w = e.world();
            let r = w.base().rotation;
            quat.row_mut(i).as_slice_mut().unwrap().copy_from_slice(&[r.x, r.y, r.z, r.w]);
            let j = w.joints();
            q.row_mut(i).as_slice_mut().unwrap().copy_from_slice(&j.q);
            qd.row_mut(i).as_slice_mut().unwrap().copy_from_slice(&j.qd);
            tau.row_mut(i).as_slice_mut().unwrap().copy_from_slice(&j.tau);
            for (l, name) in STATE_LINKS.iter().enumerate() {
                let p = w.link_pose(name).map_err(to_py)?;
                for a in 0..3 {
                    lp[[i, l, a]] = p.translation[a];
                }
                for (a, v) in [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w].into_iter().enumerate() {
                    lq[[i, l, a]] = v;
                }
            }
            for (f, name) in h1::FEET.iter().enumerate() {
                let force = w.link_contact(w.frame(name).map_err(to_py)?).force;
                for a in 0..3 {
                    ff[[i, f, a]] = force[a];
                }
                fc[[i, f]] = (force.z > 5.0) as u8 as f32;
            }
            time[i] = w.time();
        }
        d.set_item("base_quat_xyzw", quat.into_pyarray(py))?;
        d.set_item("q", q.into_pyarray(py))?;
        d.set_item("qd", qd.into_pyarray(py))?;
        d.set_item("tau", tau.into_pyarray(py))?;
        d.set_item("link_names", STATE_LINKS.to_vec())?;
        d.set_item("link_pos", lp.into_pyarray(py))?;
        d.set_item("link_quat_xyzw", lq.into_pyarray(py))?;
        d.set_item("foot_contact_forces", ff.into_pyarray(py))?;
        d.set_item("foot_contact", fc.into_pyarray(py))?;
        d.set_item("time", time.into_pyarray(py))?;
        // Scene objects (tables, boxes, target markers): what they are, and where in each env.
        let objects = envs.first().map_or(&[][..], |e| e.world().objects());
        let k = objects.len();
        let (mut op, mut oq) = (Array3::<f32>::zeros((n, k, 3)), Array3::<f32>::zeros((n, k, 4)));
        for (i, e) in envs.iter().enumerate() {
            for o in 0..k {
                let p = e.world().object_pose(o);
                for a in 0..3 {
                    op[[i, o, a]] = p.translation[a];
                }
                for (a, v) in [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w].into_iter().enumerate() {
                    oq[[i, o, a]] = v;
                }
            }
        }
        let describe = |o: &sb_sim::world::Object| -> PyResult<Bound<'py, PyDict>> {
            let od = PyDict::new(py);
            od.set_item("name", o.spec.name.as_str())?;
            match o.spec.shape {
                Shape::Cuboid { half_extents } => od.set_item("box_half_extents", half_extents.to_array())?,
                Shape::Sphere { radius } => od.set_item("sphere_radius", radius)?,
            }
            od.set_item("marker", matches!(o.spec.kind, ObjectKind::Marker))?;
            od.set_item("rgba", o.spec.color)?;
            Ok(od)
        };
        d.set_item("objects", objects.iter().map(describe).collect::<PyResult<Vec<_>>>()?)?;
        d.set_item("object_pos", op.into_pyarray(py))?;
        d.set_item("object_quat_xyzw", oq.into_pyarray(py))?;
        Ok(d)
    }
}

/// A numpy view of one of the env's buffers that keeps the env alive. Sound because the buffers
/// are allocated once in `new` and never reallocated; writes happen only inside `reset`/`step`.
fn view<'py, D: numpy::ndarray::Dimension>(
    slf: Bound<'py, VecEnv>,
    field: impl Fn(&VecEnv) -> &numpy::ndarray::Array<f32, D>,
) -> Bound<'py, numpy::PyArray<f32, D>> {
    let array = field(&slf.borrow()) as *const numpy::ndarray::Array<f32, D>;
    unsafe { numpy::PyArray::borrow_from_array(&*array, slf.into_any()) }
}

#[pyfunction]
fn list_envs() -> Vec<&'static str> {
    envs::list_envs()
}

/// Declares a task or a skill from its JSON text (crates/sb-sim/src/envs/declared.rs, docs/tasks.md):
/// checked whole, then known to every function here by its name, which this returns.
#[pyfunction]
fn declare_task(text: &str) -> PyResult<&'static str> {
    envs::declared::declare(text).map(|k| k.name()).map_err(to_py)
}

/// The JSON text a declared task or skill was declared with (None for a compiled env).
#[pyfunction]
fn task_declaration(name: &str) -> PyResult<Option<String>> {
    let kind = EnvKind::from_name(name).ok_or_else(|| PyKeyError::new_err(format!("unknown env `{name}`")))?;
    Ok(envs::declared::text(kind))
}

/// The facts of one env that Python needs without building it (one place: the Rust spec):
/// `kind` ("skill" or "task"), `goal_dim`, `episode_s`, `goal_period_s`, `action_scale`,
/// `policy_dt`, and `subgoal_clamp` (skills: the range a blender's subgoal is clamped to) or
/// `skills` (tasks: the skills its blender composes, in order).
#[pyfunction]
fn env_spec<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let kind = EnvKind::from_name(name).ok_or_else(|| {
        PyKeyError::new_err(format!("unknown env `{name}` (known: {})", envs::list_envs().join(", ")))
    })?;
    let cfg = EnvConfig::for_env(kind);
    let d = PyDict::new(py);
    d.set_item("name", kind.name())?;
    d.set_item("goal_dim", kind.goal_dim())?;
    d.set_item("episode_s", kind.episode_s())?;
    d.set_item("goal_period_s", kind.goal_period_s())?;
    d.set_item("action_scale", cfg.sim.action_scale)?;
    d.set_item("policy_dt", cfg.sim.policy_dt())?;
    match kind {
        EnvKind::Skill(s) => {
            d.set_item("kind", "skill")?;
            d.set_item("subgoal_clamp", s.subgoal_clamp())?;
            d.set_item("declared", matches!(s, envs::Skill::Declared(_)))?;
        }
        EnvKind::Task(t) => {
            d.set_item("kind", "task")?;
            d.set_item("skills", t.skills().to_vec())?;
            d.set_item("goal_passthrough", t.goal_passthrough())?;
            d.set_item("describe", t.spec().describe)?;
            d.set_item("mirror", t.spec().mirror)?;
            d.set_item("gated_skill", t.spec().gated_skill)?;
            d.set_item("declared", matches!(t, envs::Task::Declared(_)))?;
        }
    }
    Ok(d)
}

/// Runs the evaluation protocol of `sb-eval` (one implementation, in sb-blend) on a frozen policy
/// and returns its metrics as JSON. `policy`: a policy directory, or `scripted` for a task's
/// scripted blender over the skills in `skills_dir`. Releases the GIL while the rollouts run.
#[pyfunction]
#[pyo3(signature = (env, urdf, policy, rollouts=20, seed=0, threads=None, command=None, command_grid=false, skills_dir=None))]
#[allow(clippy::too_many_arguments)] // mirrors sb-eval's flags, one keyword each
fn evaluate(
    py: Python<'_>,
    env: &str,
    urdf: PathBuf,
    policy: PathBuf,
    rollouts: usize,
    seed: u64,
    threads: Option<usize>,
    command: Option<[f32; 2]>,
    command_grid: bool,
    skills_dir: Option<PathBuf>,
) -> PyResult<String> {
    envs::declared::declare_beside(&policy).map_err(to_py)?; // a declared task's policy carries its task.json
    let kind = EnvKind::from_name(env)
        .ok_or_else(|| PyKeyError::new_err(format!("unknown env `{env}` (known: {})", envs::list_envs().join(", "))))?;
    if rollouts == 0 {
        return Err(PyValueError::new_err("rollouts must be ≥ 1"));
    }
    if command.is_some_and(|c| !c.iter().all(|v| v.is_finite())) {
        return Err(PyValueError::new_err("command must be finite"));
    }
    let controller = Controller::load(kind, Some(&policy), skills_dir.as_deref()).map_err(PyValueError::new_err)?;
    let model = RobotModel::load(&urdf).map_err(to_py)?;
    let spec = EvalSpec { env: kind, rollouts, seed, threads, command, command_grid, stop: None, observed: 0 };
    let metrics =
        py.detach(|| evaluate_policy(&model, &controller, &spec, &mut |_, _| {}, &mut |_| Ok(()))).map_err(to_py)?;
    serde_json::to_string(&metrics).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A task's scripted blender (`sb-eval --policy scripted`) for Python: blended actions with the
/// weights and subgoals behind them, e.g. as a teacher for a learned blender. It keeps per-row
/// state (each row is one rollout, in the same row at every call).
#[pyclass(module = "skillblender._native")]
struct ScriptedBlender {
    inner: sb_blend::ScriptedBlender,
}

#[pymethods]
impl ScriptedBlender {
    #[new]
    fn new(task: &str, skills_dir: PathBuf) -> PyResult<Self> {
        let Some(EnvKind::Task(t)) = EnvKind::from_name(task) else {
            return Err(PyKeyError::new_err(format!("unknown task `{task}`")));
        };
        let inner =
            sb_blend::ScriptedBlender::load(t, &skills_dir).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { inner })
    }

    #[getter]
    fn skill_names(&self) -> Vec<String> {
        self.inner.skill_names.clone()
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// For task observations (batch × obs_dim): the blended actions (batch × 19), the per-joint
    /// weights (batch × skills × 19) and the subgoals (batch × Σ goal widths). `frame="seen"`
    /// leaves all three in the frame the script saw (mirrored for an episode it runs in the
    /// mirror; the observations are still the world's): labels for a blender that runs in the
    /// same mirror.
    #[pyo3(signature = (obs, frame="world"))]
    fn act<'py>(&self, py: Python<'py>, obs: PyReadonlyArray2<'py, f32>, frame: &str) -> PyResult<BlendOutput<'py>> {
        blend_act_in(py, obs, &self.inner, frame)
    }

    /// BoxPush: each row's push mode at the last `act` (uint8, one per row; `push_mode_count`
    /// of them): 3 × hand (0 left, 1 right) + (0 behind the cube, 1 over it, 2 approaching), or
    /// `push_mode_count − 1` for no push. In the frame the script saw: a label for a learned
    /// blender's gate (docs/scripted-blenders.md, "Imitating the BoxPush script").
    fn push_modes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        PyArray1::from_vec(py, self.inner.push_modes())
    }

    #[classattr]
    fn push_mode_count() -> usize {
        sb_blend::scripted::PushMode::COUNT
    }
}

/// A blender with its outputs in the frame it saw (its `act_as_seen`: a mirrored episode's stay
/// mirrored).
struct AsSeen<'a, B>(&'a B);

/// A blender's (actions, weights, subgoals) as numpy arrays.
type BlendOutput<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, numpy::PyArray3<f32>>, Bound<'py, PyArray2<f32>>);

/// A Rust blender that Python calls: the script or an exported blender.
trait Blends: Sync {
    fn obs_dim(&self) -> usize;
    fn blender(&self) -> &sb_blend::Blender;
    fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: sb_blend::BlendTrace);
}

/// Both blenders have these as inherent methods (which a call inside the impl resolves to).
macro_rules! impl_blends {
    ($($t:ty),*) => {$(
        impl Blends for $t {
            fn obs_dim(&self) -> usize {
                self.obs_dim()
            }
            fn blender(&self) -> &sb_blend::Blender {
                &self.blender
            }
            fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: sb_blend::BlendTrace) {
                self.act(obs, batch, actions, trace)
            }
        }
        impl Blends for AsSeen<'_, $t> {
            fn obs_dim(&self) -> usize {
                self.0.obs_dim()
            }
            fn blender(&self) -> &sb_blend::Blender {
                &self.0.blender
            }
            fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32], trace: sb_blend::BlendTrace) {
                self.0.act_as_seen(obs, batch, actions, trace)
            }
        }
    )*};
}
impl_blends!(sb_blend::ScriptedBlender, sb_blend::BlendedPolicy);

/// `blend_act` with the outputs in `frame`: "world", or "seen" (`AsSeen`).
fn blend_act_in<'py, B: Blends>(
    py: Python<'py>,
    obs: PyReadonlyArray2<'py, f32>,
    b: &B,
    frame: &str,
) -> PyResult<BlendOutput<'py>>
where
    for<'a> AsSeen<'a, B>: Blends,
{
    match frame {
        "world" => blend_act(py, obs, b),
        "seen" => blend_act(py, obs, &AsSeen(b)),
        _ => Err(PyValueError::new_err(format!("frame must be \"world\" or \"seen\", got {frame:?}"))),
    }
}

/// One call of a Rust blender on a checked batch of task observations, the GIL released.
fn blend_act<'py>(py: Python<'py>, obs: PyReadonlyArray2<'py, f32>, b: &impl Blends) -> PyResult<BlendOutput<'py>> {
    let (obs_dim, blender) = (b.obs_dim(), b.blender());
    let (batch, dim) = (obs.shape()[0], obs.shape()[1]);
    if dim != obs_dim {
        return Err(PyValueError::new_err(format!("obs has {dim} columns, the task observes {obs_dim}")));
    }
    let x = obs.as_slice().map_err(|_| PyValueError::new_err("obs must be C-contiguous"))?.to_vec();
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("obs row {} is not finite", i / dim)));
    }
    let (k, j, ng) = (blender.skills.len(), blender.num_joints, blender.subgoal_dim());
    let mut actions = vec![0.0; batch * j];
    let mut weights = vec![0.0; batch * k * j];
    let mut subgoals = vec![0.0; batch * ng];
    py.detach(|| {
        b.act(&x, batch, &mut actions, sb_blend::BlendTrace { weights: &mut weights, subgoals: &mut subgoals })
    });
    let shape_err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
    Ok((
        Array2::from_shape_vec((batch, j), actions).map_err(shape_err)?.into_pyarray(py),
        Array3::from_shape_vec((batch, k, j), weights).map_err(shape_err)?.into_pyarray(py),
        Array2::from_shape_vec((batch, ng), subgoals).map_err(shape_err)?.into_pyarray(py),
    ))
}

/// An exported blender through sb-eval's Rust inference (crates/sb-blend/src/blend.rs): with its
/// mirror, memory and hold, if it has them, so it keeps per-row state (each row is one rollout, in
/// the same row at every call).
#[pyclass(module = "skillblender._native")]
struct BlendedPolicy {
    inner: sb_blend::BlendedPolicy,
}

#[pymethods]
impl BlendedPolicy {
    #[new]
    fn new(policy_dir: PathBuf) -> PyResult<Self> {
        let inner = sb_blend::BlendedPolicy::load(&policy_dir).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { inner })
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// For task observations (batch × obs_dim): the blended actions (batch × 19), the per-joint
    /// weights (batch × skills × 19) and the subgoals (batch × Σ goal widths), in the world's frame;
    /// `frame="seen"` leaves them in the frame the blender saw (mirrored for an episode it runs in
    /// its mirror): the weights and subgoals a skill trained inside this blend reads.
    #[pyo3(signature = (obs, frame="world"))]
    fn act<'py>(&self, py: Python<'py>, obs: PyReadonlyArray2<'py, f32>, frame: &str) -> PyResult<BlendOutput<'py>> {
        blend_act_in(py, obs, &self.inner, frame)
    }
}

/// Episodes run in the mirror (crates/sb-blend/src/mirror.rs): each row (one rollout, in the
/// same row at every call) decides at its episode's first step whether the controller sees the
/// mirror image of its world, and keeps the decision for the episode.
#[pyclass(module = "skillblender._native")]
struct EpisodeMirror {
    inner: sb_blend::EpisodeMirror,
}

#[pymethods]
impl EpisodeMirror {
    #[new]
    fn new(task: &str, rule: &str) -> PyResult<Self> {
        let Some(EnvKind::Task(t)) = EnvKind::from_name(task) else {
            return Err(PyKeyError::new_err(format!("unknown task `{task}`")));
        };
        let Some(r) = sb_blend::MirrorRule::from_name(rule) else {
            let known: Vec<&str> = sb_blend::MirrorRule::ALL.iter().map(|r| r.name()).collect();
            return Err(PyValueError::new_err(format!("unknown mirror `{rule}` (known: {})", known.join(", "))));
        };
        Ok(Self { inner: sb_blend::EpisodeMirror::new(r, t).map_err(PyValueError::new_err)? })
    }

    #[getter]
    fn rule(&self) -> &'static str {
        self.inner.rule.name()
    }

    /// Per row: its episode runs in the mirror (as of the last `observe`).
    #[getter]
    fn mirrored(&self) -> Vec<bool> {
        self.inner.mirrored()
    }

    /// Task observations (batch × obs_dim) → what the controller sees (a new array): decides for
    /// the rows at an episode's first step, mirrors the mirrored rows.
    fn observe<'py>(&self, py: Python<'py>, obs: PyReadonlyArray2<'py, f32>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (batch, dim) = (obs.shape()[0], obs.shape()[1]);
        if dim != self.inner.obs_dim() {
            return Err(PyValueError::new_err(format!(
                "obs has {dim} columns, the task observes {}",
                self.inner.obs_dim()
            )));
        }
        let x = obs.as_slice().map_err(|_| PyValueError::new_err("obs must be C-contiguous"))?;
        let mut seen = vec![0.0; x.len()];
        self.inner.observe(x, batch, &mut seen);
        Array2::from_shape_vec((batch, dim), seen)
            .map_err(|e| PyValueError::new_err(e.to_string()))
            .map(|a| a.into_pyarray(py))
    }

    /// Joint actions the controller gave (batch × 19, in what it saw) → the world's (a new array).
    fn restore<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (batch, j) = (actions.shape()[0], actions.shape()[1]);
        let observed = self.inner.mirrored().len();
        if j != sb_sim::h1::NUM_JOINTS || batch != observed {
            return Err(PyValueError::new_err(format!(
                "actions must be {observed} × {}, one row per observed row; got {batch} × {j}",
                sb_sim::h1::NUM_JOINTS
            )));
        }
        let mut a = actions.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?.to_vec();
        self.inner.restore(&mut a, batch, None);
        Array2::from_shape_vec((batch, j), a)
            .map_err(|e| PyValueError::new_err(e.to_string()))
            .map(|a| a.into_pyarray(py))
    }
}

/// The frozen skills of a blend, composed in Rust (crates/sb-blend/src/blend.rs): what a
/// training env needs when PPO's actions are the blender's outputs (`rsl.BlendingEnv`), where no
/// gradient flows through the skills. Same arithmetic as `skillblender.blend.blend_torch`
/// (parity: tests/test_blend_in_rust.py).
#[pyclass(module = "skillblender._native")]
struct SkillBlend {
    inner: sb_blend::Blender,
}

#[pymethods]
impl SkillBlend {
    /// `skills`: exported skill policy folders, in blend order; each folder's `env` names the skill
    /// (its goal width and subgoal clamp come from the skill's spec). `weighting`: "per_joint" or
    /// "scalar". `posture` (joints, low, high): those joints' targets are the output's last
    /// values, offsets from the default pose in [low, high] (an ExBody-style upper body,
    /// sb_blend::blend::Posture).
    #[new]
    #[pyo3(signature = (skills, task_goal_dim, weighting="per_joint", posture=None))]
    fn new(
        skills: Vec<PathBuf>,
        task_goal_dim: usize,
        weighting: &str,
        posture: Option<(Vec<usize>, Vec<f32>, Vec<f32>)>,
    ) -> PyResult<Self> {
        let weighting = match weighting {
            "per_joint" => sb_blend::Weighting::PerJoint,
            "scalar" => sb_blend::Weighting::Scalar,
            w => return Err(PyValueError::new_err(format!("weighting must be per_joint or scalar, got {w:?}"))),
        };
        if skills.is_empty() {
            return Err(PyValueError::new_err("a blend needs at least one skill"));
        }
        let mut out = vec![];
        for dir in &skills {
            let policy = sb_blend::Policy::load(dir).map_err(|e| PyValueError::new_err(e.to_string()))?;
            let Some(EnvKind::Skill(skill)) = EnvKind::from_name(&policy.meta.env) else {
                return Err(PyValueError::new_err(format!(
                    "{}: not a skill policy (env {})",
                    dir.display(),
                    policy.meta.env
                )));
            };
            if policy.meta.action_dim != h1::NUM_JOINTS || policy.meta.obs_dim < skill.goal_dim() {
                return Err(PyValueError::new_err(format!("{}: does not fit a blend", dir.display())));
            }
            let (low, high) = skill.subgoal_clamp();
            out.push(sb_blend::BlendSkill { policy, goal_dim: skill.goal_dim(), low, high });
        }
        let posture = posture
            .map(|(joints, low, high)| {
                let action_scale = sb_sim::SimConfig::default().action_scale;
                sb_blend::blend::Posture { joints, low, high, action_scale }.checked(h1::NUM_JOINTS)
            })
            .transpose()
            .map_err(PyValueError::new_err)?;
        Ok(Self {
            inner: sb_blend::Blender { skills: out, task_goal_dim, weighting, num_joints: h1::NUM_JOINTS, posture },
        })
    }

    /// Width of the blender output it composes ([subgoals | logits]).
    #[getter]
    fn output_dim(&self) -> usize {
        self.inner.output_dim()
    }

    /// Blender outputs (batch × output_dim) and task observations (batch × obs_dim) → blended
    /// joint actions (batch × 19), the GIL released. Non-finite outputs are refused.
    fn compose<'py>(
        &self,
        py: Python<'py>,
        out: PyReadonlyArray2<'py, f32>,
        task_obs: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (batch, od) = (out.shape()[0], out.shape()[1]);
        if od != self.inner.output_dim() || task_obs.shape()[0] != batch {
            return Err(PyValueError::new_err(format!(
                "outputs must be batch × {}, with one task observation per row; got {batch} × {od} and {} rows",
                self.inner.output_dim(),
                task_obs.shape()[0]
            )));
        }
        let need = self.inner.task_goal_dim
            + self.inner.skills.iter().map(|s| s.policy.meta.obs_dim - s.goal_dim).max().unwrap_or(0);
        if task_obs.shape()[1] < need {
            return Err(PyValueError::new_err(format!("task observations need at least {need} columns")));
        }
        let o = out.as_slice().map_err(|_| PyValueError::new_err("outputs must be C-contiguous"))?;
        if o.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("blender outputs are not finite"));
        }
        let x = task_obs.as_slice().map_err(|_| PyValueError::new_err("task observations must be C-contiguous"))?;
        let (k, j, ng) = (self.inner.skills.len(), self.inner.num_joints, self.inner.subgoal_dim());
        let mut actions = vec![0.0; batch * j];
        let (mut weights, mut subgoals) = (vec![0.0; batch * k * j], vec![0.0; batch * ng]);
        let blender = &self.inner;
        py.detach(|| {
            blender.compose(
                o,
                x,
                batch,
                &mut actions,
                sb_blend::BlendTrace { weights: &mut weights, subgoals: &mut subgoals },
            )
        });
        Array2::from_shape_vec((batch, j), actions)
            .map_err(|e| PyValueError::new_err(e.to_string()))
            .map(|a| a.into_pyarray(py))
    }
}

/// Checks an exported policy folder by the Rust loader's rules (`sb_blend::Policy::load`, and
/// `BlendedPolicy::load` for a blender): what `skillblender.export.load_policy` accepts, so both
/// loaders accept the same files. Raises ValueError with the reason.
#[pyfunction]
fn check_policy(dir: PathBuf) -> PyResult<()> {
    let policy = sb_blend::Policy::load(&dir).map_err(|e| PyValueError::new_err(e.to_string()))?;
    if policy.meta.blend.is_some() {
        sb_blend::BlendedPolicy::load(&dir).map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    Ok(())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<VecEnv>()?;
    m.add_class::<ScriptedBlender>()?;
    m.add_class::<BlendedPolicy>()?;
    m.add_class::<EpisodeMirror>()?;
    m.add_class::<SkillBlend>()?;
    m.add_function(wrap_pyfunction!(check_policy, m)?)?;
    m.add_function(wrap_pyfunction!(list_envs, m)?)?;
    m.add_function(wrap_pyfunction!(declare_task, m)?)?;
    m.add_function(wrap_pyfunction!(task_declaration, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(env_spec, m)?)?;
    m.add("POLICY_DT", sb_sim::SimConfig::default().policy_dt())?;
    // The H1's left–right mirror in joint space (skillblender/symmetry.py).
    m.add("H1_MIRROR_PERM", sb_sim::h1::MIRROR_PERM.to_vec())?;
    // The torso and arm joints with the ranges the env moves them in (rad, as offsets from the
    // default pose): an ExBody-style blender's posture (skillblender/configs.py).
    let q0 = sb_sim::SimConfig::default().gains.default_q;
    let upper: Vec<_> =
        sb_sim::envs::env::UPPER_BODY_RANGES.iter().map(|&(j, lo, hi)| (j, lo - q0[j], hi - q0[j])).collect();
    m.add("H1_UPPER_BODY", upper)?;
    m.add("H1_MIRROR_SIGN", sb_sim::h1::MIRROR_SIGN.to_vec())?;
    // The policy format tag, Rust's definition (Python's `export.FORMAT` is checked against it).
    m.add("POLICY_FORMAT", sb_blend::policy::FORMAT)?;
    Ok(())
}
