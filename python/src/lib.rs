//! `cpt_arena._core`: the Python module's native part, on the crate's own library.
//!
//! Everything here is a thin layer: the trials, batches and episodes are the crate's
//! ([`Setup::run`], [`run_batch`], [`Setup::episode`]), so a trial run from Python is the same
//! pure function of (inputs, seed) as the binary's, and writes the same rows. The Python package
//! (`python/cpt_arena/`) adds the defaults (the shipped files), the `Controller` base class and
//! the Gymnasium environment.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use cpt_arena::arena::{Arena, Boundary, ValidArena};
use cpt_arena::controller::external::StateLabels;
use cpt_arena::controller::{Controller, ControllerFailure, ControllerSetup, Motion, Observation};
use cpt_arena::experiment::batch::{BatchOptions, Experiment, Shard, read_rows, run_batch};
use cpt_arena::experiment::rebuild::{OdourCache, RebuildError};
use cpt_arena::experiment::{BodySpec, ControllerKind, OdourInput, Setup};
use cpt_arena::gp::GpModel;
use cpt_arena::motion::{BodyVelocity, Rot2};
use cpt_arena::robot::ValidRobot;
use cpt_arena::trial::{Body, Episode, Pause, PointAgent, TrajectoryRow, TrialResult};
use cpt_arena::util::InputFile;
use rand_chacha::ChaCha8Rng;

pyo3::create_exception!(
    _core,
    Error,
    pyo3::exceptions::PyException,
    "An input cpt-arena cannot use (a file, a field, a flag), with the file and field named."
);

/// One line naming the error and its causes, as the binary prints it.
fn message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let more = s.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        source = s.source();
    }
    text
}

fn err(e: impl std::error::Error + 'static) -> PyErr {
    Error::new_err(message(&e))
}

fn bad(text: impl Into<String>) -> PyErr {
    Error::new_err(text.into())
}

/// The state labels Python controllers give, kept for the life of the process (at most 64).
fn labels() -> &'static StateLabels {
    static LABELS: OnceLock<StateLabels> = OnceLock::new();
    LABELS.get_or_init(StateLabels::default)
}

// ---------------------------------------------------------------------------------------------
// Loaded files.

/// An arena file, loaded and validated.
#[pyclass(module = "cpt_arena._core", frozen)]
struct ArenaFile {
    arena: ValidArena,
    path: PathBuf,
}

#[pymethods]
impl ArenaFile {
    /// The file it was loaded from.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }
    /// The arena's name.
    #[getter]
    fn name(&self) -> String {
        self.arena.name.clone()
    }
    /// The field's bounds (x_min, x_max, y_min, y_max), m.
    #[getter]
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let f = &self.arena.field;
        (f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m)
    }
    /// The source's position (x, y), m.
    #[getter]
    fn source(&self) -> (f64, f64) {
        (self.arena.source.x_m, self.arena.source.y_m)
    }
    /// The success radius, m.
    #[getter]
    fn success_radius_m(&self) -> f64 {
        self.arena.success_radius_m
    }
    /// The start poses (x m, y m, heading rad).
    #[getter]
    fn starts(&self) -> Vec<(f64, f64, f64)> {
        self.arena
            .starts
            .iter()
            .map(|p| (p.x_m, p.y_m, p.heading_rad))
            .collect()
    }
    /// The fan's mean wind (speed m/s, direction rad: where it blows to).
    #[getter]
    fn wind(&self) -> (f64, f64) {
        (self.arena.wind.speed_mps, self.arena.wind.direction_rad)
    }
    /// The time limit of a trial, s.
    #[getter]
    fn time_limit_s(&self) -> f64 {
        self.arena.time_limit_s
    }
    /// The clocks: physics, plume, sensor and control steps, s.
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.arena.steps;
        let d = PyDict::new(py);
        d.set_item("physics_s", s.physics_s)?;
        d.set_item("plume_s", s.plume_s)?;
        d.set_item("sensor_s", s.sensor_s)?;
        d.set_item("control_s", s.control_s)?;
        Ok(d)
    }
    /// The number of obstacles.
    #[getter]
    fn obstacles(&self) -> usize {
        self.arena.obstacles.len()
    }
    fn __repr__(&self) -> String {
        let a = &self.arena;
        let f = &a.field;
        format!(
            "Arena({:?}: {:.3} x {:.3} m, {} field, source at ({:.3}, {:.3}) m within {:.3} m, \
             {} start pose(s), wind {:.2} m/s toward {:.1} deg, {} obstacle(s), limit {} s, \
             control every {} s, from {})",
            a.name,
            f.x_max_m - f.x_min_m,
            f.y_max_m - f.y_min_m,
            if f.boundary == Boundary::Open {
                "open"
            } else {
                "walled"
            },
            a.source.x_m,
            a.source.y_m,
            a.success_radius_m,
            a.starts.len(),
            a.wind.speed_mps,
            a.wind.direction_rad.to_degrees(),
            a.obstacles.len(),
            a.time_limit_s,
            a.steps.control_s,
            self.path.display()
        )
    }
}

/// Loads and validates an arena file (TOML).
#[pyfunction]
fn load_arena(path: PathBuf) -> PyResult<ArenaFile> {
    let arena = ValidArena::load(&path).map_err(err)?;
    Ok(ArenaFile { arena, path })
}

/// A robot (URDF with its TOML beside it), loaded and validated.
#[pyclass(module = "cpt_arena._core", frozen)]
struct RobotFile {
    robot: ValidRobot,
    path: PathBuf,
}

#[pymethods]
impl RobotFile {
    /// The file it was loaded from.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }
    /// The URDF file.
    #[getter]
    fn urdf(&self) -> String {
        self.robot.urdf_path.display().to_string()
    }
    /// The parameter (TOML) file.
    #[getter]
    fn toml(&self) -> String {
        self.robot.params_path.display().to_string()
    }
    /// The fastest speed straight ahead, m/s.
    #[getter]
    fn max_forward_speed_mps(&self) -> f64 {
        self.robot.max_forward_speed_mps()
    }
    /// The fastest speed in every direction of the plane, m/s.
    #[getter]
    fn max_omnidirectional_speed_mps(&self) -> f64 {
        self.robot.max_omnidirectional_speed_mps()
    }
    /// The displacement scale in the robot file (robot metres per moth metre).
    #[getter]
    fn displacement_scale(&self) -> f64 {
        self.robot.params.displacement_scale
    }
    /// The sensor's sample period, s.
    #[getter]
    fn sample_period_s(&self) -> f64 {
        self.robot.params.sensor.sample_period_s
    }
    fn __repr__(&self) -> String {
        let r = &self.robot;
        format!(
            "Robot({} wheels, top speed {:.3} m/s ahead and {:.3} m/s in every direction, \
             displacement scale {}, sensor every {} s with a {}-bit ADC, from {} and {})",
            r.geometry.wheels.len(),
            r.max_forward_speed_mps(),
            r.max_omnidirectional_speed_mps(),
            r.params.displacement_scale,
            r.params.sensor.sample_period_s,
            r.params.sensor.adc_bits,
            r.urdf_path.display(),
            r.params_path.display()
        )
    }
}

/// Loads and validates a robot: its URDF (with the TOML beside it) or its TOML.
#[pyfunction]
fn load_robot(path: PathBuf) -> PyResult<RobotFile> {
    let robot = ValidRobot::load(&path).map_err(err)?;
    Ok(RobotFile { robot, path })
}

/// A Gaussian-process model file, loaded and checked.
#[pyclass(module = "cpt_arena._core", frozen)]
struct ModelFile {
    model: GpModel,
    path: PathBuf,
}

#[pymethods]
impl ModelFile {
    /// The file it was loaded from.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }
    /// Inputs per row (sensor samples).
    #[getter]
    fn input_dim(&self) -> usize {
        self.model.input_dim()
    }
    /// Training rows.
    #[getter]
    fn n_train(&self) -> usize {
        self.model.n_train()
    }
    /// The kernel's hyperparameters: constant, length scales (V), noise level.
    #[getter]
    fn kernel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let k = self.model.kernel();
        let d = PyDict::new(py);
        d.set_item("constant", k.constant)?;
        d.set_item("length_scales", k.length_scales.clone())?;
        d.set_item("noise_level", k.noise_level)?;
        Ok(d)
    }
    /// The log marginal likelihood of the training rows.
    #[getter]
    fn log_marginal_likelihood(&self) -> f64 {
        self.model.log_marginal_likelihood()
    }
    /// The predicted (dx, dy) mean and standard deviation for one input row (V, newest first),
    /// m over the moth's 0.2 s window, wind frame.
    fn predict(&self, x: Vec<f64>) -> PyResult<((f64, f64), (f64, f64))> {
        let p = self.model.predict(&x).map_err(err)?;
        Ok(((p.mean[0], p.mean[1]), (p.std[0], p.std[1])))
    }
    fn __repr__(&self) -> String {
        let k = self.model.kernel();
        format!(
            "Model({} inputs, {} training rows, constant {:.4}, length scale(s) {:?} V, noise {:.4}, \
             log marginal likelihood {:.2}, from {})",
            self.model.input_dim(),
            self.model.n_train(),
            k.constant,
            k.length_scales,
            k.noise_level,
            self.model.log_marginal_likelihood(),
            self.path.display()
        )
    }
}

/// Loads and checks a GP model file (JSON).
#[pyfunction]
fn load_model(path: PathBuf) -> PyResult<ModelFile> {
    let model = GpModel::load(&path).map_err(err)?;
    Ok(ModelFile { model, path })
}

// ---------------------------------------------------------------------------------------------
// Controllers written in Python.

/// What a controller is told before a trial, as Python sees it.
#[pyclass(module = "cpt_arena._core", name = "ControllerSetup", frozen)]
#[derive(Clone)]
struct PySetup {
    setup: ControllerSetup,
}

#[pymethods]
impl PySetup {
    /// Time between ticks, s.
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.setup.control_period_s
    }
    /// Time between sensor samples, s.
    #[getter]
    fn sensor_period_s(&self) -> f64 {
        self.setup.sensor_period_s
    }
    /// Upwind in the body frame at the start, rad (counter-clockwise from the body's forward
    /// axis).
    #[getter]
    fn upwind_body_rad(&self) -> f64 {
        self.setup.upwind_body_rad
    }
    /// Body metres per moth metre.
    #[getter]
    fn displacement_scale(&self) -> f64 {
        self.setup.displacement_scale
    }
    /// A wind-frame vector (x downwind, y to the left of downwind, as the body was placed)
    /// turned into the body frame, exactly as the simulator turns an external program's
    /// `"frame": "wind"` command.
    fn wind_to_body(&self, x: f64, y: f64) -> (f64, f64) {
        let [bx, by] = self.setup.wind_to_body([x, y]);
        (bx, by)
    }
    fn __repr__(&self) -> String {
        format!(
            "ControllerSetup(control every {} s, samples every {} s, upwind at {:.4} rad in the body frame, scale {})",
            self.setup.control_period_s,
            self.setup.sensor_period_s,
            self.setup.upwind_body_rad,
            self.setup.displacement_scale
        )
    }
}

/// A Python object with `tick(t_s, volts) -> (vx, vy, wz)` (and optionally `reset(setup)`), as
/// a controller of the simulator. An exception in either ends the trial as `controller_error`;
/// a KeyboardInterrupt stops the run and is raised again once it has stopped.
struct PyController {
    object: Py<PyAny>,
    name: String,
    /// An exception `reset` raised, reported at the first tick.
    reset_failure: Option<String>,
    interrupt: Arc<Interrupt>,
}

/// A KeyboardInterrupt caught in a Python controller, and the flag it raises.
#[derive(Default)]
struct Interrupt {
    flag: AtomicBool,
    error: Mutex<Option<PyErr>>,
}

impl Interrupt {
    fn raise(&self, e: PyErr) {
        self.flag.store(true, Ordering::SeqCst);
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        slot.get_or_insert(e);
    }
    fn take(&self) -> Option<PyErr> {
        self.error.lock().unwrap_or_else(|p| p.into_inner()).take()
    }
}

/// `Type: message` and the traceback of a Python exception.
fn describe(py: Python<'_>, e: &PyErr) -> (String, Option<String>) {
    let kind = e
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".into());
    let reason = format!("{kind}: {}", e.value(py));
    let trace = e.traceback(py).and_then(|t| t.format().ok());
    (reason, trace)
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, setup: &ControllerSetup, _rng: ChaCha8Rng) {
        self.reset_failure = None;
        Python::attach(|py| {
            let object = self.object.bind(py);
            if !object.hasattr("reset").unwrap_or(false) {
                return;
            }
            let arg = PySetup {
                setup: setup.clone(),
            };
            if let Err(e) = object.call_method1("reset", (arg,)) {
                if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                    self.interrupt.raise(e);
                    self.reset_failure = Some("interrupted".into());
                } else {
                    self.reset_failure = Some(format!("in reset: {}", describe(py, &e).0));
                }
            }
        });
    }

    fn tick(&mut self, obs: &Observation<'_>) -> Motion {
        self.try_tick(obs)
            .unwrap_or_else(|_| Motion::stop("python"))
    }

    fn try_tick(&mut self, obs: &Observation<'_>) -> Result<Motion, ControllerFailure> {
        if let Some(reason) = &self.reset_failure {
            return Err(ControllerFailure {
                t_s: obs.t_s,
                reason: reason.clone(),
                stderr: None,
            });
        }
        Python::attach(|py| {
            let volts = PyArray1::from_slice(py, obs.samples_v);
            let fail = |reason: String, trace: Option<String>| ControllerFailure {
                t_s: obs.t_s,
                reason,
                stderr: trace,
            };
            let answer = match self.object.bind(py).call_method1("tick", (obs.t_s, volts)) {
                Ok(answer) => answer,
                Err(e) => {
                    if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                        self.interrupt.raise(e);
                        return Err(fail("interrupted".into(), None));
                    }
                    let (reason, trace) = describe(py, &e);
                    return Err(fail(reason, trace));
                }
            };
            let parsed: PyResult<(f64, f64, f64, Option<String>)> = answer
                .extract::<(f64, f64, f64, String)>()
                .map(|(a, b, c, s)| (a, b, c, Some(s)))
                .or_else(|_| {
                    answer
                        .extract::<(f64, f64, f64)>()
                        .map(|(a, b, c)| (a, b, c, None))
                });
            match parsed {
                Ok((vx, vy, wz, state)) => {
                    let state = state.map_or("python", |s| labels().intern(&s, "python"));
                    Ok(Motion::new(
                        BodyVelocity {
                            vx_mps: vx,
                            vy_mps: vy,
                            wz_radps: wz,
                        },
                        state,
                    ))
                }
                Err(_) => Err(fail(
                    format!(
                        "tick returned {}, not (vx_mps, vy_mps, wz_radps) or (vx_mps, vy_mps, wz_radps, state)",
                        answer
                            .repr()
                            .map(|r| r.to_string())
                            .unwrap_or_else(|_| "an object".into())
                    ),
                    None,
                )),
            }
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Set-ups, trials and batches.

/// What a trial or batch runs: arena, body, controller, model, scale.
#[derive(FromPyObject)]
struct SetupArgs {
    #[pyo3(item)]
    arena: PathBuf,
    #[pyo3(item)]
    robot: Option<PathBuf>,
    #[pyo3(item)]
    point_agent: bool,
    #[pyo3(item)]
    controller: Option<String>,
    #[pyo3(item)]
    model: Option<PathBuf>,
    #[pyo3(item)]
    scale: Option<f64>,
    #[pyo3(item)]
    start: Option<usize>,
    /// A recorded odour the point agent senses instead of the live plume: `replay` or `mean`
    /// of an array record (`DIR/ENV/array.csv` of `cpt-arena tunnel`).
    #[pyo3(item)]
    odour: Option<(String, PathBuf)>,
}

/// A built set-up, and the Python controller's interrupt when it has one.
struct Built {
    setup: Setup,
    interrupt: Option<Arc<Interrupt>>,
}

fn build_setup(args: &SetupArgs, custom: Option<Py<PyAny>>, py: Python<'_>) -> PyResult<Built> {
    let body = if args.point_agent {
        BodySpec::Point(PointAgent::default())
    } else {
        BodySpec::Robot(
            args.robot
                .as_deref()
                .ok_or_else(|| bad("a robot trial needs a robot file"))?,
        )
    };
    let mut builder = Setup::builder(&args.arena).body(body).scale(args.scale);
    let mut interrupt = None;
    match (custom, &args.controller) {
        (Some(object), _) => {
            let name = controller_name(py, &object)?;
            let flag = Arc::new(Interrupt::default());
            interrupt = Some(flag.clone());
            let object = Arc::new(object);
            let label = name.clone();
            builder = builder.custom(&label, move || {
                let object = Python::attach(|py| object.clone_ref(py));
                Box::new(PyController {
                    object,
                    name: name.clone(),
                    reset_failure: None,
                    interrupt: flag.clone(),
                })
            });
        }
        (None, Some(name)) => {
            let kind: ControllerKind = name.parse().map_err(|e: String| bad(e))?;
            builder = builder.controller(kind).model(args.model.as_deref());
        }
        (None, None) => return Err(bad("no controller given")),
    }
    let mut setup = builder.build().map_err(err)?;
    if let Some(start) = args.start {
        setup = setup.with_start(start).map_err(err)?;
    }
    if let Some((mode, record)) = &args.odour {
        if !args.point_agent {
            return Err(bad(
                "a recorded odour is sensed by the point agent only (point_agent=True)",
            ));
        }
        if !matches!(mode.as_str(), "replay" | "mean") {
            return Err(bad(format!(
                "unknown odour `{mode}` (choose replay or mean, with a record)"
            )));
        }
        let input = OdourInput {
            mode: mode.clone(),
            record: InputFile::hash(record)
                .map_err(|e| bad(format!("{}: {e}", record.display())))?,
        };
        let field = OdourCache::new()
            .field(&setup.arena, &input)
            .map_err(|e| match e {
                // Said of a record to replay: no re-simulation is involved here.
                RebuildError::Cannot(why) => bad(why),
                other => err(other),
            })?;
        setup = setup.with_odour(field, input).map_err(err)?;
    }
    Ok(Built { setup, interrupt })
}

/// A Python controller's name: its `name` attribute, else its class's name.
fn controller_name(py: Python<'_>, object: &Py<PyAny>) -> PyResult<String> {
    let object = object.bind(py);
    if !object.hasattr("tick")? {
        return Err(bad(
            "a Python controller needs a method tick(t_s, volts) -> (vx_mps, vy_mps, wz_radps)",
        ));
    }
    if let Ok(name) = object.getattr("name").and_then(|n| n.extract::<String>()) {
        return Ok(name);
    }
    Ok(object.get_type().name()?.to_string())
}

/// A trial's trajectory as NumPy arrays (t_s, x_m, y_m, heading_rad, volts) and a list of
/// state labels.
fn trajectory_dict<'py>(py: Python<'py>, rows: &[TrajectoryRow]) -> PyResult<Bound<'py, PyDict>> {
    let column = |f: fn(&TrajectoryRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    let d = PyDict::new(py);
    d.set_item("t_s", PyArray1::from_vec(py, column(|r| r.t_s)))?;
    d.set_item("x_m", PyArray1::from_vec(py, column(|r| r.x_m)))?;
    d.set_item("y_m", PyArray1::from_vec(py, column(|r| r.y_m)))?;
    d.set_item(
        "heading_rad",
        PyArray1::from_vec(py, column(|r| r.heading_rad)),
    )?;
    d.set_item("volts", PyArray1::from_vec(py, column(|r| r.volts)))?;
    let states: Vec<&str> = rows.iter().map(|r| r.state).collect();
    d.set_item("state", PyList::new(py, states)?)?;
    Ok(d)
}

/// The record (one `trials.jsonl` row) as JSON text.
fn record_json(setup: &Setup, master: u64, index: u64, result: &TrialResult) -> String {
    serde_json::to_string(&setup.record_of(master, index, result)).expect("a record serialises")
}

/// Runs `work` on a thread of its own with the GIL released, polling Python's signal handlers
/// every 50 ms: on Ctrl-C, `stop` is raised, the work finishes what it must (a batch flushes its
/// finished trials) and the KeyboardInterrupt is raised.
fn interruptible<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let finished = AtomicBool::new(false);
    let done = &finished;
    let caller = std::thread::current();
    std::thread::scope(|scope| {
        let handle = scope.spawn(move || {
            let out = work();
            done.store(true, Ordering::SeqCst);
            caller.unpark();
            out
        });
        let mut interrupted = None;
        loop {
            py.detach(|| {
                if !done.load(Ordering::SeqCst) {
                    std::thread::park_timeout(Duration::from_millis(50));
                }
            });
            if done.load(Ordering::SeqCst) {
                break;
            }
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::SeqCst);
                interrupted = Some(e);
            }
        }
        let out = match handle.join() {
            Ok(out) => out,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        match interrupted {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

/// Runs trial `index` of master seed `seed` (the binary's `run --seed` is trial 0) and returns
/// (record JSON, outcome, trajectory dict or None).
#[pyfunction]
#[pyo3(signature = (setup, controller_object, seed, index, record))]
fn run_trial<'py>(
    py: Python<'py>,
    setup: SetupArgs,
    controller_object: Option<Py<PyAny>>,
    seed: u64,
    index: u64,
    record: bool,
) -> PyResult<(String, String, Option<Bound<'py, PyDict>>)> {
    let built = build_setup(&setup, controller_object, py)?;
    let stop = AtomicBool::new(false);
    let setup = &built.setup;
    let ran = interruptible(py, &stop, || setup.run(seed, index, record))?;
    if let Some(e) = built.interrupt.as_ref().and_then(|i| i.take()) {
        return Err(e);
    }
    let run = ran.map_err(err)?;
    let trajectory = if record {
        Some(trajectory_dict(py, &run.result.trajectory)?)
    } else {
        None
    };
    Ok((
        record_json(setup, seed, index, &run.result),
        run.result.outcome.as_str().to_string(),
        trajectory,
    ))
}

/// Runs (or resumes) a batch into `out`, exactly as `cpt-arena batch` does (the same
/// `experiment.json`, `trials.jsonl`, `timing.jsonl` and `summary.json`), and returns the rows
/// of `trials.jsonl` as JSON lines and the summary as JSON.
#[pyfunction]
#[pyo3(signature = (setup, controller_object, seed, trials, jobs, out, resume))]
#[allow(clippy::too_many_arguments)]
fn run_batch_into(
    py: Python<'_>,
    setup: SetupArgs,
    controller_object: Option<Py<PyAny>>,
    seed: u64,
    trials: u64,
    jobs: Option<usize>,
    out: PathBuf,
    resume: bool,
) -> PyResult<(Vec<String>, String)> {
    cpt_arena::experiment::limits::check_trials(trials).map_err(err)?;
    let mut jobs = cpt_arena::experiment::limits::check_jobs(jobs).map_err(err)?;
    let built = build_setup(&setup, controller_object, py)?;
    if built.interrupt.is_some() {
        // One Python object answers every trial: its trials run one after another.
        jobs = 1;
    }
    let experiment = Experiment::new(built.setup.inputs.clone(), seed, trials, Shard::WHOLE);
    let options = BatchOptions {
        jobs,
        resume,
        record: false,
    };
    let stop = match &built.interrupt {
        Some(i) => i.clone(),
        None => Arc::new(Interrupt::default()),
    };
    let setup = &built.setup;
    let ran = interruptible(py, &stop.flag, || {
        run_batch(setup, &experiment, &out, &options, &mut (), &stop.flag)
    });
    if let Some(e) = stop.take() {
        return Err(e);
    }
    let summary = ran?.map_err(err)?;
    let rows = read_rows(&out.join("trials.jsonl"), false).map_err(err)?;
    let rows = rows
        .iter()
        .map(|r| serde_json::to_string(r).expect("a row serialises"))
        .collect();
    Ok((
        rows,
        serde_json::to_string(&summary).expect("a summary serialises"),
    ))
}

// ---------------------------------------------------------------------------------------------
// The stepped environment's core.

/// The speed limits an action is held to: |vx|, |vy| (m/s), |wz| (rad/s).
fn limits(setup: &Setup) -> (f64, f64, f64) {
    match setup.robot() {
        Some(robot) => {
            let rim = robot.max_forward_speed_mps();
            // A Mecanum drive turning in place: each wheel's rim speed is wz (|x| + |y| cot a).
            let a = robot.params.wheels.roller_angle_rad;
            let lever = robot
                .geometry
                .wheels
                .iter()
                .map(|w| w.x_m.abs() + w.y_m.abs() / a.tan())
                .fold(0.0, f64::max);
            (rim, rim, if lever > 0.0 { rim / lever } else { 0.0 })
        }
        None => {
            let agent = PointAgent::default();
            (
                agent.max_speed_mps,
                agent.max_speed_mps,
                agent.max_turn_radps,
            )
        }
    }
}

/// The arena's bounds (x_min, x_max, y_min, y_max), source (x, y), success radius and time
/// limit, SI units.
type Geometry = ((f64, f64, f64, f64), (f64, f64), f64, f64);

struct StepperState {
    setup: Setup,
    record: bool,
    episode: Option<Episode>,
    seed: u64,
    expert: Option<(String, Box<dyn Controller>)>,
    /// The expert's answer to the tick the episode is paused at.
    expert_motion: Option<Result<Motion, ControllerFailure>>,
    /// The last `window` samples, oldest first.
    window: Vec<f64>,
    /// The samples of the last period.
    period: Vec<f64>,
}

/// One trial stepped one control period at a time from Python: the core of
/// `cpt_arena.gym.PlumeTrackingEnv`.
#[pyclass(module = "cpt_arena._core")]
struct Stepper {
    state: Mutex<StepperState>,
    window: usize,
    limits: (f64, f64, f64),
    control_s: f64,
}

impl Stepper {
    fn lock(&self) -> std::sync::MutexGuard<'_, StepperState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

fn episode_of(state: &StepperState) -> PyResult<&Episode> {
    state
        .episode
        .as_ref()
        .ok_or_else(|| bad("reset the environment before stepping it"))
}

impl StepperState {
    /// After a pause at a tick: the period's samples, the window, the expert's answer.
    fn at_tick(&mut self, window: usize) {
        let Some(episode) = &self.episode else { return };
        let obs = episode.observation();
        self.period.clear();
        self.period.extend_from_slice(obs.samples_v);
        for &v in obs.samples_v {
            if self.window.len() == window {
                self.window.remove(0);
            }
            self.window.push(v);
        }
        self.expert_motion = self
            .expert
            .as_mut()
            .map(|(_, controller)| controller.try_tick(&obs));
    }
}

#[pymethods]
impl Stepper {
    /// A stepper of `setup` (the arena, body and scale; the controller named there, if any,
    /// is the expert whose answers `expert_action` gives), keeping trajectories when `record`.
    #[new]
    #[pyo3(signature = (setup, expert, record))]
    fn new(py: Python<'_>, setup: SetupArgs, expert: bool, record: bool) -> PyResult<Stepper> {
        let built = build_setup(&setup, None, py)?;
        let setup = built.setup;
        let per_tick = (setup.arena.steps.control_s / setup.arena.steps.sensor_s).round() as usize;
        let window = per_tick.max(cpt_arena::controller::GP_INPUTS);
        let expert = expert.then(|| {
            let controller = setup.make_controller();
            (controller.name().to_string(), controller)
        });
        Ok(Stepper {
            limits: limits(&setup),
            control_s: setup.arena.steps.control_s,
            window,
            state: Mutex::new(StepperState {
                setup,
                record,
                episode: None,
                seed: 0,
                expert,
                expert_motion: None,
                window: Vec::with_capacity(window),
                period: Vec::with_capacity(per_tick + 1),
            }),
        })
    }

    /// Starts trial 0 of master seed `seed` (the binary's `run --seed SEED`), paused at its
    /// first tick (time 0).
    fn reset(&self, seed: u64) -> PyResult<()> {
        let mut s = self.lock();
        let mut episode = s.setup.episode(seed, 0, s.record).map_err(err)?;
        let baseline = episode.sensor_volts().unwrap_or(0.0);
        if let Some((_, controller)) = &mut s.expert {
            controller.set_trial_index(0);
            controller.reset(episode.setup(), episode.controller_stream());
        }
        let pause = episode.advance();
        s.seed = seed;
        s.episode = Some(episode);
        s.window.clear();
        s.window.resize(self.window, baseline);
        if pause == Pause::Tick {
            s.at_tick(self.window);
        }
        Ok(())
    }

    /// Holds the body-frame velocity (vx m/s, vy m/s, wz rad/s) for one control period, then
    /// returns True when the trial has ended. `frame` is `body` or `wind` (x downwind, y to the
    /// left of downwind, in the arena: turned by the body's heading now). A velocity equal to
    /// the expert's answer is the expert's command, state label included.
    #[pyo3(signature = (vx, vy, wz, frame = "body"))]
    fn step(&self, py: Python<'_>, vx: f64, vy: f64, wz: f64, frame: &str) -> PyResult<bool> {
        let window = self.window;
        let mut guard = self.lock();
        let s = &mut *guard;
        let episode = s
            .episode
            .as_mut()
            .ok_or_else(|| bad("reset the environment before stepping it"))?;
        if episode.end().is_some() {
            return Ok(true);
        }
        let (vx, vy) = match frame {
            "body" => (vx, vy),
            "wind" => {
                let heading = episode.body().pose().heading_rad;
                Rot2::new(episode.arena().wind.direction_rad - heading).to_world(vx, vy)
            }
            other => {
                return Err(bad(format!(
                    "unknown frame `{other}` (choose body or wind)"
                )));
            }
        };
        let velocity = BodyVelocity {
            vx_mps: vx,
            vy_mps: vy,
            wz_radps: wz,
        };
        let motion = match &s.expert_motion {
            Some(Ok(m)) if m.velocity == velocity => *m,
            _ => Motion::new(velocity, "agent"),
        };
        episode.command(Ok(motion));
        let ended = py.detach(|| episode.advance()) != Pause::Tick;
        if !ended {
            s.at_tick(window);
        } else {
            s.expert_motion = None;
        }
        Ok(ended)
    }

    /// The expert's answer to the current tick, (vx, vy, wz) in the body frame, or None (no
    /// expert, the trial over, or the expert failed).
    fn expert_action(&self) -> Option<(f64, f64, f64)> {
        match &self.lock().expert_motion {
            Some(Ok(m)) => Some((m.velocity.vx_mps, m.velocity.vy_mps, m.velocity.wz_radps)),
            _ => None,
        }
    }

    /// The expert controller's name, or None.
    #[getter]
    fn expert(&self) -> Option<String> {
        self.lock().expert.as_ref().map(|(n, _)| n.clone())
    }

    /// The last `window` sensor samples, V, oldest first (before the first sample: what the
    /// sensor reads at the start, unsampled).
    fn window<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.lock().window)
    }

    /// Fills `out` (float64, length `window_len`) with the last samples, V, oldest first.
    fn fill_window(&self, out: &Bound<'_, PyArray1<f64>>) -> PyResult<()> {
        let s = self.lock();
        let mut view = out.readwrite();
        let slice = view.as_slice_mut().map_err(|e| bad(e.to_string()))?;
        if slice.len() != s.window.len() {
            return Err(bad(format!(
                "an array of {} values for a window of {}",
                slice.len(),
                s.window.len()
            )));
        }
        slice.copy_from_slice(&s.window);
        Ok(())
    }

    /// The samples of the last control period, V (none at time 0).
    fn period<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.lock().period)
    }

    /// How many samples the window holds.
    #[getter]
    fn window_len(&self) -> usize {
        self.window
    }

    /// The action limits (|vx| m/s, |vy| m/s, |wz| rad/s).
    #[getter]
    fn limits(&self) -> (f64, f64, f64) {
        self.limits
    }

    /// The control period, s.
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.control_s
    }

    /// The highest reading the body's ADC gives, V (its reference voltage).
    #[getter]
    fn volts_max(&self) -> f64 {
        match self.lock().setup.robot() {
            Some(robot) => robot.params.sensor.adc_reference_v,
            None => cpt_arena::sensor::Mics5524Params::default().adc_reference_v,
        }
    }

    /// The arena's bounds (x_min, x_max, y_min, y_max), m, source (x, y), m, success radius, m,
    /// and time limit, s.
    #[getter]
    fn geometry(&self) -> Geometry {
        let s = self.lock();
        let a = &s.setup.arena;
        let f = &a.field;
        (
            (f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m),
            (a.source.x_m, a.source.y_m),
            a.success_radius_m,
            a.time_limit_s,
        )
    }

    /// The simulated time, s.
    fn t_s(&self) -> PyResult<f64> {
        Ok(episode_of(&self.lock())?.t_s())
    }

    /// The body's pose (x m, y m, heading rad).
    fn pose(&self) -> PyResult<(f64, f64, f64)> {
        let s = self.lock();
        let p = episode_of(&s)?.body().pose();
        Ok((p.x_m, p.y_m, p.heading_rad))
    }

    /// The wind at the body's centre (vx, vy in the arena, m/s): the plume's flow, or the fan's
    /// mean wind for a body reading a recorded odour.
    fn wind(&self) -> PyResult<(f64, f64)> {
        let s = self.lock();
        let e = episode_of(&s)?;
        let p = e.body().pose();
        Ok(match e.plume() {
            Some(plume) => plume.wind().velocity(p.x_m, p.y_m),
            None => {
                let w = &e.arena().wind;
                (
                    w.speed_mps * w.direction_rad.cos(),
                    w.speed_mps * w.direction_rad.sin(),
                )
            }
        })
    }

    /// The distance from the body's centre to the source, m.
    fn distance_to_source_m(&self) -> PyResult<f64> {
        let s = self.lock();
        let e = episode_of(&s)?;
        let p = e.body().pose();
        Ok(e.arena().distance_to_source(p.x_m, p.y_m))
    }

    /// How the trial ended (`success`, `left_field`, `timeout`, ...), or None while it runs.
    fn outcome(&self) -> PyResult<Option<String>> {
        let s = self.lock();
        Ok(episode_of(&s)?
            .end()
            .map(|e| e.outcome.as_str().to_string()))
    }

    /// The trial's record (its `trials.jsonl` row) as JSON once it has ended, else None.
    fn record(&self) -> PyResult<Option<String>> {
        let s = self.lock();
        let e = episode_of(&s)?;
        Ok(e.result().map(|r| record_json(&s.setup, s.seed, 0, &r)))
    }

    /// The trajectory so far (recording steppers only) as NumPy arrays.
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.lock();
        trajectory_dict(py, episode_of(&s)?.trajectory())
    }

    /// The arena, the plume's concentration and the body drawn as an RGB image (height, width,
    /// 3) of uint8, `width` pixels wide.
    fn render<'py>(&self, py: Python<'py>, width: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let s = self.lock();
        let e = episode_of(&s)?;
        let (h, w, pixels) = draw(e, width.clamp(16, 4096));
        let flat = PyArray1::from_vec(py, pixels);
        flat.reshape([h, w, 3])
    }
}

/// Draws an episode: the field (dark outside it), obstacles, the odour (the plume's
/// concentration, log-scaled), the success circle and the body with its heading.
fn draw(e: &Episode, width: usize) -> (usize, usize, Vec<u8>) {
    let a: &Arena = e.arena();
    let f = &a.field;
    let (x0, x1, y0, y1) = (f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m);
    let scale = width as f64 / (x1 - x0);
    let height = (((y1 - y0) * scale).round() as usize).max(1);
    let mut px = vec![0u8; height * width * 3];
    let centre =
        |i: usize, j: usize| (x0 + (j as f64 + 0.5) / scale, y1 - (i as f64 + 0.5) / scale);
    let points: Vec<(f64, f64)> = (0..height)
        .flat_map(|i| (0..width).map(move |j| (i, j)))
        .map(|(i, j)| centre(i, j))
        .collect();
    let mut ppm = vec![0.0; points.len()];
    if let Some(plume) = e.plume() {
        plume.concentrations_ppm(&points, &mut ppm);
    }
    let peak = ppm.iter().cloned().fold(0.0, f64::max);
    let body = e.body().pose();
    let radius = match e.body() {
        Body::Robot(_) => 0.1,
        Body::Point(_) => PointAgent::default().body_radius_m.max(2.0 / scale),
    };
    for (k, &(x, y)) in points.iter().enumerate() {
        let mut rgb = if !a.field.contains(x, y) {
            [30, 30, 30]
        } else if a.obstacles.iter().any(|o| o.signed_distance(x, y) < 0.0) {
            [110, 110, 120]
        } else {
            // Log-scaled odour over three decades below the frame's peak.
            let level = if peak > 0.0 && ppm[k] > 0.0 {
                ((ppm[k] / peak).log10() / 3.0 + 1.0).clamp(0.0, 1.0)
            } else {
                0.0
            };
            [
                (245.0 - 200.0 * level) as u8,
                (245.0 - 120.0 * level) as u8,
                (245.0 - 20.0 * level) as u8,
            ]
        };
        let ds = a.distance_to_source(x, y);
        if (ds - a.success_radius_m).abs() < 1.0 / scale {
            rgb = [200, 40, 40];
        }
        if ds < 1.5 / scale + 0.01 {
            rgb = [200, 40, 40];
        }
        let (dx, dy) = (x - body.x_m, y - body.y_m);
        let d = dx.hypot(dy);
        if d < radius {
            rgb = [240, 160, 30];
            // The heading: a dark stroke from the centre forward.
            let along = dx * body.heading_rad.cos() + dy * body.heading_rad.sin();
            let across = -dx * body.heading_rad.sin() + dy * body.heading_rad.cos();
            if along > 0.0 && across.abs() < (radius * 0.15).max(1.0 / scale) {
                rgb = [60, 30, 0];
            }
        }
        px[3 * k..3 * k + 3].copy_from_slice(&rgb);
    }
    (height, width, px)
}

/// The module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<ArenaFile>()?;
    m.add_class::<RobotFile>()?;
    m.add_class::<ModelFile>()?;
    m.add_class::<PySetup>()?;
    m.add_class::<Stepper>()?;
    m.add_function(wrap_pyfunction!(load_arena, m)?)?;
    m.add_function(wrap_pyfunction!(load_robot, m)?)?;
    m.add_function(wrap_pyfunction!(load_model, m)?)?;
    m.add_function(wrap_pyfunction!(run_trial, m)?)?;
    m.add_function(wrap_pyfunction!(run_batch_into, m)?)?;
    Ok(())
}
