//! `objsearch._objsearch`: the Python extension over the workspace crates.
//!
//! Nothing here re-implements the simulator or the protocol, and nothing
//! goes through the CLI's arguments: worlds, calibration, the search
//! configuration, methods and evaluations are set up by the library's typed
//! functions (`objsearch_sim::episode::setup`, `objsearch_sim::eval::setup`,
//! `objsearch_sim::eval::methods`) that the CLI parses into, so
//! `objsearch.evaluate(...)` and `objsearch eval ...` run the same episodes.
//! Options come in as keyword arguments, results go out as dicts and lists.
//! Evaluations and exports run on the library's own thread pool
//! (`objsearch_sim::on_pool`), never on a global pool another extension may
//! have built. The Python package (`python/objsearch/`) wraps these
//! functions; this module's API is private to it (`_objsearch.pyi` types it).

use clap::ValueEnum;
use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::motion::Primitive;
use objsearch_core::nn::{shapes, Planes};
use objsearch_core::policy::{Method, QNetwork};
use objsearch_core::util::rng::Rng;
use objsearch_sim::brain::boards::Board;
use objsearch_sim::episode::drive::{DriveEnv as SimDrive, Frame};
use objsearch_sim::episode::env::{EnvConfig, SearchEnv as SimEnv, Start, State};
use objsearch_sim::episode::external::{EpisodeKey, External, ExternalFrame, ExternalPolicy};
use objsearch_sim::episode::setup::{
    general_calibration_worlds, target_of, SetupOptions, GENERAL_MAP_SEED, GENERAL_MAX_SIDE,
    RESOLUTION,
};
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::eval::methods::MethodName;
use objsearch_sim::eval::setup::{BrainKind, EvalOptions, EVAL_FILES, MAX_INDEX};
use objsearch_sim::eval::{episode_seed, start_poses, BrainSpec, MethodSpec};
use objsearch_sim::io::output::Outputs;
use objsearch_sim::learn::export::Export;
use objsearch_sim::learn::quant::calibrate_general;
use objsearch_sim::net::qnet::{FloatNet, HostNet, OwnedInt8};
use objsearch_sim::net::store::{WeightsStore, EMBEDDED};
use objsearch_sim::world::calibrate::EMBEDDED as EMBEDDED_CALIBRATION;
use objsearch_sim::world::World;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use values::{episode_result, eval_result, to_py};

mod values;

/// Seed stream of a start drawn for a named target.
const TARGET_STREAM: u64 = objsearch_core::util::streams::NAMED_TARGET_START;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn anyhow_error(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

/// The set-up options from the keyword arguments every simulating call
/// takes (`None`: the library's default, as the CLI's).
fn setup_options(
    config: Option<PathBuf>,
    calibration: Option<PathBuf>,
    target: Option<String>,
    object_seed: u64,
    resolution: Option<f64>,
) -> SetupOptions {
    SetupOptions {
        config,
        calibration,
        target,
        object_seed,
        resolution: resolution.unwrap_or(RESOLUTION),
    }
}

/// A world and the episode configuration the options make.
fn world_and_config(world: &str, opts: &SetupOptions) -> PyResult<(World, u8, EpisodeConfig)> {
    let cfg = opts.episode_config().map_err(value_error)?;
    let (w, t) = opts.world(world).map_err(anyhow_error)?;
    Ok((w, t, cfg))
}

/// Where an episode starts: the eval protocol's episode `index` of `seed`,
/// or a training draw from `seed` (the world's training targets), or a
/// uniform start for the named target class.
fn start(
    world: &World,
    eval_target: u8,
    cfg: &EpisodeConfig,
    seed: u64,
    target: Option<&str>,
    eval_index: Option<usize>,
) -> PyResult<Start> {
    if let Some(i) = eval_index {
        if i >= MAX_INDEX {
            return Err(value_error(format!(
                "eval_index {i}: must be below {MAX_INDEX}"
            )));
        }
        let poses = start_poses(world, eval_target, i + 1, seed, cfg).map_err(value_error)?;
        return Ok(Start {
            target: eval_target,
            pose: poses[i],
            seed: episode_seed(seed, 0, i),
        });
    }
    match target {
        None => Start::draw(world, seed).map_err(value_error),
        Some(name) => {
            let id = target_of(world, &Some(name.to_string())).map_err(anyhow_error)?;
            Start::random(world, id, &mut Rng::with_stream(seed, TARGET_STREAM))
                .map_err(value_error)
        }
    }
}

/// Run `f` on the library's worker pool (its stack size per thread).
fn on_pool<T: Send>(f: impl FnOnce() -> T + Send) -> PyResult<T> {
    objsearch_sim::on_pool(None, f).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

type PyState = (Py<PyBytes>, Vec<u16>);

fn py_state(py: Python<'_>, s: State) -> PyState {
    (PyBytes::new(py, &s.tensor).unbind(), s.admissible)
}

/// Shared by both environments: the world, its grid size and config.
struct Shared {
    world: Arc<World>,
    eval_target: u8,
    cfg: EpisodeConfig,
}

impl Shared {
    fn new(world: &str, opts: &SetupOptions) -> PyResult<Self> {
        let (w, eval_target, cfg) = world_and_config(world, opts)?;
        Ok(Self {
            world: Arc::new(w),
            eval_target,
            cfg,
        })
    }

    fn info(&self) -> (String, u16, u16, usize, u32, f32) {
        let g = &self.world.grid;
        let free = g.reachable_count();
        (
            self.world.name.clone(),
            g.width(),
            g.height(),
            free,
            (self.cfg.search.horizon_factor * free as f32) as u32,
            g.resolution(),
        )
    }
}

/// The decision-level environment (`objsearch_sim::episode::env::SearchEnv`).
#[pyclass(unsendable)]
struct SearchEnv {
    shared: Shared,
    env: Option<SimEnv>,
}

#[pymethods]
impl SearchEnv {
    #[new]
    #[pyo3(signature = (world, *, channels=4, config=None, calibration=None, object_seed=0, resolution=None))]
    fn new(
        world: &str,
        channels: usize,
        config: Option<PathBuf>,
        calibration: Option<PathBuf>,
        object_seed: u64,
        resolution: Option<f64>,
    ) -> PyResult<Self> {
        if !(channels == 4 || channels == 5) {
            return Err(value_error(format!("channels {channels}: 4 or 5")));
        }
        let opts = setup_options(config, calibration, None, object_seed, resolution);
        let shared = Shared::new(world, &opts)?;
        let cfg = EnvConfig {
            episode: shared.cfg.clone(),
            channels,
            ..EnvConfig::default()
        };
        let env = SimEnv::new(shared.world.clone(), cfg);
        Ok(Self {
            shared,
            env: Some(env),
        })
    }

    /// (name, width, height, free cells, horizon, resolution).
    fn info(&self) -> (String, u16, u16, usize, u32, f32) {
        self.shared.info()
    }

    #[pyo3(signature = (seed, target=None, eval_index=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        target: Option<&str>,
        eval_index: Option<usize>,
    ) -> PyResult<Option<PyState>> {
        let s = &self.shared;
        let st = start(&s.world, s.eval_target, &s.cfg, seed, target, eval_index)?;
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("closed"))?;
        let state = py.detach(|| env.reset_to(st)).map_err(value_error)?;
        Ok(state.map(|s| py_state(py, s)))
    }

    /// Go to `goal`: (next state or None, reward).
    fn step(&mut self, py: Python<'_>, goal: u16) -> PyResult<(Option<PyState>, f32)> {
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("closed"))?;
        let s = py.detach(|| env.step(goal)).map_err(value_error)?;
        Ok((s.state.map(|st| py_state(py, st)), s.reward))
    }

    /// The ended episode's result as a dict, or None.
    fn result(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        match self.env.as_ref().and_then(|e| e.result()) {
            Some(r) => Ok(Some(episode_result(py, r)?)),
            None => Ok(None),
        }
    }

    fn close(&mut self) {
        self.env = None;
    }
}

type PyFrame = (Py<PyBytes>, (f32, f32, f32), usize, u8);

fn primitive_code(p: Primitive) -> u8 {
    match p {
        Primitive::MoveForward => 0,
        Primitive::TurnLeft => 1,
        Primitive::TurnRight => 2,
    }
}

fn py_frame(py: Python<'_>, f: Frame) -> PyFrame {
    (
        PyBytes::new(py, &f.tensor).unbind(),
        (f.pose.x, f.pose.y, f.pose.yaw),
        f.detections,
        primitive_code(f.suggested),
    )
}

/// The primitive-level environment (`objsearch_sim::episode::drive::DriveEnv`).
#[pyclass(unsendable)]
struct DriveEnv {
    shared: Shared,
    env: Option<SimDrive>,
}

#[pymethods]
impl DriveEnv {
    #[new]
    #[pyo3(signature = (world, *, config=None, calibration=None, object_seed=0, resolution=None))]
    fn new(
        world: &str,
        config: Option<PathBuf>,
        calibration: Option<PathBuf>,
        object_seed: u64,
        resolution: Option<f64>,
    ) -> PyResult<Self> {
        let opts = setup_options(config, calibration, None, object_seed, resolution);
        let shared = Shared::new(world, &opts)?;
        let cfg = EnvConfig {
            episode: shared.cfg.clone(),
            ..EnvConfig::default()
        };
        let env = SimDrive::new(shared.world.clone(), cfg);
        Ok(Self {
            shared,
            env: Some(env),
        })
    }

    fn info(&self) -> (String, u16, u16, usize, u32, f32) {
        self.shared.info()
    }

    #[pyo3(signature = (seed, target=None, eval_index=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        target: Option<&str>,
        eval_index: Option<usize>,
    ) -> PyResult<Option<PyFrame>> {
        let s = &self.shared;
        let st = start(&s.world, s.eval_target, &s.cfg, seed, target, eval_index)?;
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("closed"))?;
        let f = py.detach(|| env.reset_to(st)).map_err(value_error)?;
        Ok(f.map(|f| py_frame(py, f)))
    }

    /// Execute primitive 0 (forward), 1 (left) or 2 (right).
    fn step(&mut self, py: Python<'_>, primitive: u8) -> PyResult<(Option<PyFrame>, f32)> {
        let p = *Primitive::ALL
            .get(primitive as usize)
            .ok_or_else(|| value_error(format!("primitive {primitive}: 0, 1 or 2")))?;
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("closed"))?;
        let s = py.detach(|| env.step(p)).map_err(value_error)?;
        Ok((s.frame.map(|f| py_frame(py, f)), s.reward))
    }

    /// The ended episode's result as a dict, or None.
    fn result(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        match self.env.as_ref().and_then(|e| e.result()) {
            Some(r) => Ok(Some(episode_result(py, r)?)),
            None => Ok(None),
        }
    }

    fn close(&mut self) {
        self.env = None;
    }
}

/// A Python method deciding in BBDPS's place: the package's adapter object
/// (`objsearch._Method`) with `decide`, `observe`, `finish` and
/// `wants_frames`. Its first exception (or an inadmissible answer) is kept;
/// from then on it answers nothing, and the evaluation raises it at the end.
struct PyPolicy {
    method: Py<PyAny>,
    frames: bool,
    error: Mutex<Option<PyErr>>,
}

impl PyPolicy {
    fn failed(&self) -> bool {
        self.error.lock().map(|e| e.is_some()).unwrap_or(true)
    }

    fn fail(&self, e: PyErr) {
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert(e);
        }
    }

    fn key(k: EpisodeKey) -> (usize, usize) {
        (k.world, k.episode)
    }
}

impl ExternalPolicy for PyPolicy {
    fn choose(
        &self,
        episode: EpisodeKey,
        tensor: &[u8],
        width: usize,
        height: usize,
        channels: usize,
        admissible: &[u16],
    ) -> Option<u16> {
        if self.failed() {
            return None;
        }
        Python::attach(|py| {
            let bytes = PyBytes::new(py, tensor);
            let args = (
                Self::key(episode),
                bytes,
                width,
                height,
                channels,
                admissible.to_vec(),
            );
            let answer = self
                .method
                .call_method1(py, "decide", args)
                .and_then(|v| v.extract::<u16>(py));
            match answer {
                Ok(g) if admissible.contains(&g) => Some(g),
                Ok(g) => {
                    self.fail(value_error(format!(
                        "the policy chose cell {g}, which is not an admissible centroid ({admissible:?})"
                    )));
                    None
                }
                Err(e) => {
                    self.fail(e);
                    None
                }
            }
        })
    }

    fn wants_frames(&self) -> bool {
        self.frames
    }

    fn observe(&self, episode: EpisodeKey, frame: &ExternalFrame) {
        if self.failed() {
            return;
        }
        Python::attach(|py| {
            let args = (
                Self::key(episode),
                frame.pose,
                frame.visible.clone(),
                frame.detections.clone(),
            );
            if let Err(e) = self.method.call_method1(py, "observe", args) {
                self.fail(e);
            }
        })
    }

    fn finish(&self, episode: EpisodeKey) {
        if self.failed() {
            return;
        }
        Python::attach(|py| {
            if let Err(e) = self
                .method
                .call_method1(py, "finish", (Self::key(episode),))
            {
                self.fail(e);
            }
        })
    }
}

/// A name of a clap value enum (`BrainKind`, `Board`), or the error
/// naming the option and the values.
fn named<T: ValueEnum>(option: &str, s: &str) -> PyResult<T> {
    T::from_str(s, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        value_error(format!(
            "invalid value '{s}' for {option}: possible values {}",
            names.join(", ")
        ))
    })
}

/// The external methods `(position, name, adapter, channels)` inserted into
/// `methods` at their positions (`adapter`: an `objsearch._Method`).
fn insert_externals(
    py: Python<'_>,
    methods: &mut Vec<MethodSpec>,
    externals: Vec<(usize, String, Py<PyAny>, usize)>,
) -> PyResult<Vec<Arc<PyPolicy>>> {
    let mut policies = Vec::new();
    for (pos, name, method, channels) in externals {
        if !(channels == 4 || channels == 5) {
            return Err(value_error(format!("{name}: channels {channels}: 4 or 5")));
        }
        if methods.iter().any(|m| m.name == name) {
            return Err(value_error(format!("method name {name:?} is used twice")));
        }
        let frames = method
            .getattr(py, "wants_frames")
            .and_then(|v| v.extract::<bool>(py))?;
        let p = Arc::new(PyPolicy {
            method,
            frames,
            error: Mutex::new(None),
        });
        policies.push(p.clone());
        let spec = MethodSpec {
            name,
            external: Some(External::new(p, channels)),
            ..MethodSpec::plain(Method::Bbdps)
        };
        methods.insert(pos.min(methods.len()), spec);
    }
    Ok(policies)
}

/// The paper's evaluation protocol, as `objsearch eval` runs it: `methods`
/// by name (with `defaults` and none named, the CLI's default methods),
/// plus the external methods (see [`insert_externals`]). Options as the
/// CLI's (`None`: its defaults; `brain` and `board` as it spells them). With
/// `out`, also writes `results.json` and `episodes.csv` there as the CLI
/// does. Returns (the results as a dict, the CSV's rows as dicts).
#[pyfunction]
#[pyo3(signature = (
    *, worlds, methods, externals, defaults, episodes, seed, weights=None, config=None,
    calibration=None, target=None, object_seed=0, resolution=None, brain="native",
    board=None, elf=None, link_faults=None, out=None, force=false, threads=None
))]
#[allow(clippy::too_many_arguments)]
fn evaluate(
    py: Python<'_>,
    worlds: Vec<String>,
    methods: Vec<String>,
    externals: Vec<(usize, String, Py<PyAny>, usize)>,
    defaults: bool,
    episodes: usize,
    seed: u64,
    weights: Option<PathBuf>,
    config: Option<PathBuf>,
    calibration: Option<PathBuf>,
    target: Option<String>,
    object_seed: u64,
    resolution: Option<f64>,
    brain: &str,
    board: Option<&str>,
    elf: Option<PathBuf>,
    link_faults: Option<f32>,
    out: Option<PathBuf>,
    force: bool,
    threads: Option<usize>,
) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let methods = methods
        .iter()
        .map(|m| m.parse::<MethodName>().map_err(value_error))
        .collect::<PyResult<Vec<_>>>()?;
    let opts = EvalOptions {
        worlds,
        methods,
        defaults,
        episodes,
        seed,
        weights,
        brain: named::<BrainKind>("brain", brain)?,
        board: board.map(|b| named::<Board>("board", b)).transpose()?,
        elf,
        link_faults,
        out: out.clone().unwrap_or_else(|| PathBuf::from("out/eval")),
        setup: setup_options(config, calibration, target, object_seed, resolution),
    };
    // The output folder is claimed (refused if it holds results, unless
    // `force`) before any episode, as the CLI does.
    let mut outputs = Outputs::new(force);
    let folder = out
        .as_ref()
        .map(|o| outputs.folder("out", o, &EVAL_FILES, 1 << 20))
        .transpose()
        .map_err(|e| value_error(e.to_string()))?;
    let mut plan = opts.plan().map_err(anyhow_error)?;
    if !externals.is_empty() && !matches!(plan.brain, BrainSpec::Native) {
        return Err(value_error(
            "a Python method runs on the native brain only (not brain=\"firmware\" or \"qemu\")",
        ));
    }
    let policies = insert_externals(py, &mut plan.methods, externals)?;
    let r = py
        .detach(|| plan.run(threads, &|| {}))
        .map_err(anyhow_error)?;
    for p in &policies {
        if let Some(e) = p.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(e);
        }
    }
    if let Some(folder) = &folder {
        plan.write(&r, folder, &[]).map_err(anyhow_error)?;
    }
    let rows = serde_json::to_value(plan.rows(&r)).map_err(value_error)?;
    Ok((eval_result(py, &r)?, to_py(py, &rows)?))
}

/// Per layer `(cout, cin, k, dilation)` of the network for `channels`.
#[pyfunction]
fn layer_shapes(channels: usize) -> PyResult<Vec<(usize, usize, usize, usize)>> {
    if !(channels == 4 || channels == 5) {
        return Err(value_error(format!("channels {channels}: 4 or 5")));
    }
    Ok(shapes(channels)
        .iter()
        .map(|s| (s.cout, s.cin, s.k, s.dilation))
        .collect())
}

/// A float network from its layers: per layer the weights `w` (flattened
/// `[cout][cin][k][k]`) and biases `b`, checked against the architecture.
fn float_net(channels: usize, w: Vec<Vec<f32>>, b: Vec<Vec<f32>>) -> PyResult<FloatNet> {
    let net = FloatNet {
        channels,
        trained_for: None,
        w,
        b,
    };
    net.check().map_err(value_error)?;
    Ok(net)
}

/// Quantise a float network (its layers, see [`float_net`]) for `world`
/// with the calibration `objsearch export` uses, into `<out_dir>/<world's
/// weights name>.bin`. Returns (the path, its bytes, calibration states).
#[pyfunction]
#[pyo3(signature = (
    channels, w, b, out_dir, world, *, episodes, seed, config=None, calibration=None,
    object_seed=0, resolution=None
))]
#[allow(clippy::too_many_arguments)]
fn export_int8(
    py: Python<'_>,
    channels: usize,
    w: Vec<Vec<f32>>,
    b: Vec<Vec<f32>>,
    out_dir: PathBuf,
    world: &str,
    episodes: usize,
    seed: u64,
    config: Option<PathBuf>,
    calibration: Option<PathBuf>,
    object_seed: u64,
    resolution: Option<f64>,
) -> PyResult<(String, usize, usize)> {
    if episodes == 0 {
        return Err(value_error("calibration episodes must be at least 1"));
    }
    let net = float_net(channels, w, b)?;
    let v = net.variant();
    let opts = setup_options(config, calibration, None, object_seed, resolution);
    if world == "general" {
        return export_general(py, net, out_dir, &opts, episodes, seed);
    }
    let (w, _, base) = world_and_config(world, &opts)?;
    let ex = py
        .detach(move || {
            on_pool(move || {
                WeightsStore::new(out_dir)
                    .export(&w, v, &net, episodes, seed, &base)
                    .map_err(|e| e.to_string())
            })
        })?
        .map_err(value_error)?;
    Ok((
        ex.path.display().to_string(),
        ex.bytes,
        ex.calibration_states,
    ))
}

/// The general network: calibrated on the first eight of its training maps
/// (`generated:1000` on, sides to 64), as `objsearch export --general` does,
/// written as `<out>/general.bin` beside its float reference.
fn export_general(
    py: Python<'_>,
    mut net: FloatNet,
    out: PathBuf,
    opts: &SetupOptions,
    episodes: usize,
    seed: u64,
) -> PyResult<(String, usize, usize)> {
    let base = opts.episode_config().map_err(value_error)?;
    // A network from Python records what it is for here, as `train` does.
    net.trained_for = Some(objsearch_sim::net::store::GENERAL_TRAINED_FOR.into());
    let (bin, bytes, states) = py
        .detach(move || {
            on_pool(move || -> anyhow::Result<_> {
                let maps = general_calibration_worlds(GENERAL_MAP_SEED, GENERAL_MAX_SIDE)?;
                let per_map = episodes.div_ceil(maps.len());
                let (bytes, states) = calibrate_general(&maps, &net, per_map, seed, &base)?;
                let store = WeightsStore::new(out);
                let (bin, _) = store.write_general(net.variant(), &net, &bytes)?;
                Ok((bin, bytes.len(), states))
            })
        })?
        .map_err(anyhow_error)?;
    Ok((bin.display().to_string(), bytes, states))
}

/// Q values of an int8 weights file (its bytes) at `cells`, for a tensor of
/// `channels × height × width` bytes: the core's engine, as the MCU runs it.
/// The network owns a copy of the bytes and is freed on return.
#[pyfunction]
fn q_int8(
    weights: &[u8],
    tensor: &[u8],
    width: u16,
    height: u16,
    cells: Vec<u16>,
) -> PyResult<Vec<f32>> {
    let net = OwnedInt8::new(weights.to_vec()).map_err(|e| value_error(format!("{e:?}")))?;
    q_of(
        HostNet::Int8Owned(Arc::new(net)),
        tensor,
        width,
        height,
        &cells,
    )
}

/// Q values of a float network file (`*.float.json`, read and checked as the
/// weights store reads it, without the trained-for check), like [`q_int8`].
#[pyfunction]
fn q_float(
    path: PathBuf,
    tensor: &[u8],
    width: u16,
    height: u16,
    cells: Vec<u16>,
) -> PyResult<Vec<f32>> {
    let net: FloatNet = objsearch_sim::io::files::read_json(&path).map_err(value_error)?;
    net.check()
        .map_err(|e| value_error(format!("{}: {e}", path.display())))?;
    q_of(HostNet::Float(Arc::new(net)), tensor, width, height, &cells)
}

fn q_of(mut net: HostNet, tensor: &[u8], w: u16, h: u16, cells: &[u16]) -> PyResult<Vec<f32>> {
    let c = net.channels();
    let n = w as usize * h as usize;
    if tensor.len() != c * n {
        return Err(value_error(format!(
            "tensor of {} bytes; the network reads {c} x {h} x {w} = {}",
            tensor.len(),
            c * n
        )));
    }
    if let Some(bad) = cells.iter().find(|&&x| x as usize >= n) {
        return Err(value_error(format!(
            "cell {bad} is outside the {w} x {h} grid"
        )));
    }
    let planes = Planes::new(tensor, w as usize, h as usize, c)
        .map_err(|e| value_error(format!("{e:?}")))?;
    let mut q = vec![0.0f32; cells.len()];
    net.q_cells(&planes, w, h, cells, &mut q)
        .map_err(value_error)?;
    Ok(q)
}

/// The files the library builds in as its defaults (the committed weights
/// and calibration, `objsearch_sim::net::store::EMBEDDED` and
/// `objsearch_sim::world::calibrate::EMBEDDED`): (path relative to the
/// repository, bytes).
#[pyfunction]
fn data_files(py: Python<'_>) -> Vec<(String, Py<PyBytes>)> {
    let calibration = (
        "config/calibration.json".to_string(),
        EMBEDDED_CALIBRATION.as_bytes(),
    );
    std::iter::once(calibration)
        .chain(EMBEDDED.iter().map(|(n, b)| (format!("weights/{n}"), *b)))
        .map(|(p, b)| (p, PyBytes::new(py, b).unbind()))
        .collect()
}

/// The grid resolution of the built-in worlds and generated maps, metres.
#[pyfunction]
fn default_resolution() -> f32 {
    DEFAULT_RESOLUTION
}

#[pymodule]
fn _objsearch(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SearchEnv>()?;
    m.add_class::<DriveEnv>()?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(layer_shapes, m)?)?;
    m.add_function(wrap_pyfunction!(export_int8, m)?)?;
    m.add_function(wrap_pyfunction!(q_int8, m)?)?;
    m.add_function(wrap_pyfunction!(q_float, m)?)?;
    m.add_function(wrap_pyfunction!(data_files, m)?)?;
    m.add_function(wrap_pyfunction!(default_resolution, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
