//! `objsearch._objsearch`: the Python extension over the workspace crates.
//!
//! Nothing here re-implements the simulator or the protocol: worlds,
//! calibration, methods and evaluations are built by the CLI's own library
//! code (`objsearch_sim::cli`), from the same arguments the CLI parses, so
//! `objsearch.evaluate(...)` and `objsearch eval ...` run the same episodes.
//! The Python package (`python/objsearch/`) wraps these functions in
//! Gymnasium environments and plain functions; this module's API is
//! private to it (`_objsearch.pyi` types it).

use clap::Parser;
use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::motion::Primitive;
use objsearch_core::nn::{shapes, Planes};
use objsearch_core::policy::{Method, QNetwork};
use objsearch_core::util::rng::Rng;
use objsearch_sim::cli::common::{
    episode_config, general_calibration_worlds, load_world, target_of, Common,
};
use objsearch_sim::cli::eval::EvalArgs;
use objsearch_sim::episode::drive::{DriveEnv as SimDrive, Frame};
use objsearch_sim::episode::env::{EnvConfig, SearchEnv as SimEnv, Start, State};
use objsearch_sim::episode::external::{EpisodeKey, External, ExternalFrame, ExternalPolicy};
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::eval::{episode_seed, episodes_csv, evaluate as sim_evaluate, start_poses};
use objsearch_sim::eval::{BrainSpec, MethodSpec};
use objsearch_sim::learn::export::Export;
use objsearch_sim::learn::quant::calibrate_general;
use objsearch_sim::net::qnet::{int8_from_bytes, FloatNet, HostNet};
use objsearch_sim::net::store::WeightsStore;
use objsearch_sim::world::World;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::sync::{Arc, Mutex};

/// The general network's training maps (`scripts/train-general.sh`'s
/// defaults, and `objsearch export --general`'s).
const GENERAL_MAP_SEED: u64 = 1000;
const GENERAL_MAX_SIDE: usize = 64;

/// Seed stream of a start drawn for a named target.
const TARGET_STREAM: u64 = 0x7a76;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn anyhow_error(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

/// Options as the CLI spells them (`--calibration`, `--object-seed`, ...).
#[derive(Parser)]
#[command(name = "objsearch")]
struct Options {
    #[command(flatten)]
    common: Common,
}

/// `objsearch eval`'s arguments.
#[derive(Parser)]
#[command(name = "objsearch-eval")]
struct Eval {
    #[command(flatten)]
    args: EvalArgs,
}

fn parse<P: Parser>(args: &[String]) -> PyResult<P> {
    P::try_parse_from(std::iter::once("objsearch".to_string()).chain(args.iter().cloned()))
        .map_err(|e| value_error(e.render()))
}

/// A world and the episode configuration, as the CLI's options make them.
fn world_and_config(world: &str, args: &[String]) -> PyResult<(World, u8, EpisodeConfig)> {
    let o: Options = parse(args)?;
    let cfg = episode_config(&o.common).map_err(anyhow_error)?;
    let w = load_world(world, &o.common.map_options()).map_err(anyhow_error)?;
    let t = target_of(&w, &o.common.target).map_err(anyhow_error)?;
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
        if i >= 100_000 {
            return Err(value_error(format!("eval_index {i}: must be below 100000")));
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

/// A searcher is ~2 MB; build it on a thread with the harness's stack.
fn on_big_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> PyResult<T> {
    std::thread::Builder::new()
        .stack_size(objsearch_sim::THREAD_STACK)
        .spawn(f)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .join()
        .map_err(|_| PyRuntimeError::new_err("the simulator panicked"))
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
    fn new(world: &str, args: &[String]) -> PyResult<Self> {
        let (w, eval_target, cfg) = world_and_config(world, args)?;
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
    #[pyo3(signature = (world, args, channels=4))]
    fn new(world: &str, args: Vec<String>, channels: usize) -> PyResult<Self> {
        if !(channels == 4 || channels == 5) {
            return Err(value_error(format!("channels {channels}: 4 or 5")));
        }
        let shared = Shared::new(world, &args)?;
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

    /// The ended episode's result as JSON, or None.
    fn result(&self) -> Option<String> {
        let r = self.env.as_ref()?.result()?;
        serde_json::to_string(r).ok()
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
    fn new(world: &str, args: Vec<String>) -> PyResult<Self> {
        let shared = Shared::new(world, &args)?;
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

    fn result(&self) -> Option<String> {
        let r = self.env.as_ref()?.result()?;
        serde_json::to_string(r).ok()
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

/// `objsearch eval` with `argv` (its arguments), plus external methods
/// `(position, name, adapter, channels)` inserted at their positions
/// (`adapter`: an `objsearch._Method`).
/// Returns (results.json as JSON, episodes.csv as text).
#[pyfunction]
#[pyo3(signature = (argv, externals, defaults))]
fn evaluate(
    py: Python<'_>,
    argv: Vec<String>,
    externals: Vec<(usize, String, Py<PyAny>, usize)>,
    defaults: bool,
) -> PyResult<(String, String)> {
    let e: Eval = parse(&argv)?;
    let mut plan = e.args.plan(defaults).map_err(anyhow_error)?;
    if !externals.is_empty() && !matches!(plan.brain, BrainSpec::Native) {
        return Err(value_error(
            "a Python method runs on the native brain only (no --brain firmware|qemu)",
        ));
    }
    let mut policies = Vec::new();
    for (pos, name, method, channels) in externals {
        if !(channels == 4 || channels == 5) {
            return Err(value_error(format!("{name}: channels {channels}: 4 or 5")));
        }
        if plan.methods.iter().any(|m| m.name == name) {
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
        plan.methods.insert(pos.min(plan.methods.len()), spec);
    }
    let r = py
        .detach(|| sim_evaluate(&plan.spec(), &|| {}))
        .map_err(value_error)?;
    for p in &policies {
        if let Some(e) = p.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(e);
        }
    }
    let json = serde_json::to_string(&r).map_err(value_error)?;
    let csv = episodes_csv(&r, &plan.worlds, &plan.methods);
    Ok((json, csv))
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

fn float_net(json: &str) -> PyResult<FloatNet> {
    let net: FloatNet = serde_json::from_str(json).map_err(value_error)?;
    net.check().map_err(value_error)?;
    Ok(net)
}

/// Quantise a float network (FloatNet JSON) for `world` with the calibration
/// `objsearch export` uses, into `<out_dir>/<world's weights name>.bin`.
#[pyfunction]
#[pyo3(signature = (float_json, out_dir, world, args, episodes, seed))]
fn export_int8(
    py: Python<'_>,
    float_json: &str,
    out_dir: &str,
    world: &str,
    args: Vec<String>,
    episodes: usize,
    seed: u64,
) -> PyResult<(String, usize, usize)> {
    if episodes == 0 {
        return Err(value_error("calibration episodes must be at least 1"));
    }
    let net = float_net(float_json)?;
    let out = out_dir.to_string();
    let v = net.variant();
    if world == "general" {
        return export_general(py, net, out, &args, episodes, seed);
    }
    let (w, _, base) = world_and_config(world, &args)?;
    let ex = py
        .detach(move || {
            on_big_stack(move || {
                WeightsStore::new(out)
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
    out: String,
    args: &[String],
    episodes: usize,
    seed: u64,
) -> PyResult<(String, usize, usize)> {
    let o: Options = parse(args)?;
    let base = episode_config(&o.common).map_err(anyhow_error)?;
    // A network from Python records what it is for here, as `train` does.
    net.trained_for = Some(objsearch_sim::net::store::GENERAL_TRAINED_FOR.into());
    let (bin, bytes, states) = py
        .detach(move || {
            on_big_stack(move || -> anyhow::Result<_> {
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
#[pyfunction]
fn q_int8(
    weights: &[u8],
    tensor: &[u8],
    width: u16,
    height: u16,
    cells: Vec<u16>,
) -> PyResult<Vec<f32>> {
    let net = int8_from_bytes(weights.to_vec()).map_err(|e| value_error(format!("{e:?}")))?;
    q_of(HostNet::Int8(Arc::new(net)), tensor, width, height, &cells)
}

/// Q values of a float network (FloatNet JSON), like [`q_int8`].
#[pyfunction]
fn q_float(
    float_json: &str,
    tensor: &[u8],
    width: u16,
    height: u16,
    cells: Vec<u16>,
) -> PyResult<Vec<f32>> {
    let net = float_net(float_json)?;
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

/// The files `objsearch` reads by default (committed weights, calibration),
/// embedded at build time: (path relative to the repository, bytes).
#[pyfunction]
fn data_files(py: Python<'_>) -> Vec<(&'static str, Py<PyBytes>)> {
    macro_rules! file {
        ($p:literal) => {
            (
                $p,
                include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../", $p)).as_slice(),
            )
        };
    }
    let files: [(&str, &[u8]); 11] = [
        file!("config/calibration.json"),
        file!("weights/office.bin"),
        file!("weights/office.float.json"),
        file!("weights/apartment.bin"),
        file!("weights/apartment.float.json"),
        file!("weights/office-geodesic5.bin"),
        file!("weights/office-geodesic5.float.json"),
        file!("weights/apartment-geodesic5.bin"),
        file!("weights/apartment-geodesic5.float.json"),
        file!("weights/general.bin"),
        file!("weights/general.float.json"),
    ];
    files
        .iter()
        .map(|(p, b)| (*p, PyBytes::new(py, b).unbind()))
        .collect()
}

/// The grid resolution of the built-in worlds and generated maps, metres.
#[pyfunction]
fn default_resolution() -> f32 {
    DEFAULT_RESOLUTION
}

#[pymodule]
fn _objsearch(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Searches at the host capacity need more stack than rayon's default
    // (as the CLI's `main`); an already built pool is kept.
    let _ = rayon::ThreadPoolBuilder::new()
        .stack_size(objsearch_sim::THREAD_STACK)
        .build_global();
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
