//! # objsearch-sim
//!
//! The std host harness around `objsearch-core`: it stands in for Habitat
//! (which cannot run here) with a grid world, a ray-cast RGB-D camera and a
//! YOLO-like detector model, and runs the paper's evaluation protocol
//! (Sec. IV-A, V).
//!
//! Its modules are layers, bottom to top (each uses only those above it in
//! this list):
//! - [`io`]: file I/O with errors that name the file;
//! - [`world`]: built-in office and apartment, objects and targets; the camera and
//!   detector simulation ([`world::sensor`]); temperature fitting ([`world::calibrate`]);
//! - [`maps`]: ROS `map_server` maps ([`maps::rosmap`]) and procedural floor plans
//!   ([`maps::generate`]);
//! - [`net`]: the float and host int8 networks ([`net::qnet`]), the weights store ([`net::store`]);
//! - [`brain`]: who decides: the core in-process, or a board's firmware in-process or in
//!   QEMU; the firmware's boards ([`brain::boards`]);
//! - [`episode`]: one episode of one method, decided by any brain; the decision-level
//!   environment ([`episode::env`]) and primitive-level stepping ([`episode::drive`]);
//! - [`viz`]: PNG pictures, GIF/APNG replays, captions, MCAP recordings;
//! - [`eval`]: the protocol, metrics and tables; its charts ([`eval::plots`]);
//! - [`learn`]: BBDPS's DQN training (replay buffer, loop) and int8 quantisation;
//! - [`cli`]: the `objsearch` subcommands: arguments parsed into the library's typed set-up
//!   ([`episode::setup`], [`eval::setup`], [`eval::methods`]) and `run`.

pub mod brain;
pub mod cli;
pub mod episode;
pub mod eval;
pub mod io;
pub mod learn;
pub mod maps;
pub mod net;
pub mod viz;
pub mod world;

use objsearch_core::policy::AnyPolicy;
use objsearch_core::searcher::Searcher;
use objsearch_core::words_for;

/// Host grid capacity: 65 536 cells, the most `u16` cell indices name
/// (e.g. 256 × 256 at 0.30 m = 76.8 m square).
pub const HOST_CELLS: usize = objsearch_core::map::grid::MAX_CELLS;
/// Bit-set words for [`HOST_CELLS`].
pub const HOST_WORDS: usize = words_for(HOST_CELLS);
/// Host candidate-cell capacity (cells next to reachable space that carry a
/// belief): a quarter of the grid.
pub const HOST_CANDIDATES: usize = HOST_CELLS / 4;
/// Stack size of every thread the harness runs a search on ([`on_pool`]'s
/// workers, the training environment's thread): the core keeps its state in
/// fixed arrays, and at [`HOST_CELLS`] a searcher is about 2.2 MB, which
/// `Box::new` may build on the stack first (always in debug builds). Tests
/// get the same through `RUST_MIN_STACK` in `.cargo/config.toml`.
pub const THREAD_STACK: usize = 64 << 20;

/// Run `f` on a rayon thread pool of its own, with [`THREAD_STACK`] per
/// worker and `threads` workers (`None`: rayon's default, `RAYON_NUM_THREADS`
/// or one per core): `f` itself and every parallel iterator inside it run
/// there, never on the global pool (which another library in the same
/// process may have built with a small stack). The CLI runs every command
/// in it, the Python package every evaluation and export. Evaluation results
/// do not depend on the thread count (each episode is stored at its index).
///
/// Called on a worker of such a pool with `threads` `None`, it runs `f`
/// there (a command's evaluation inside the CLI's pool builds no second one).
pub fn on_pool<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T, rayon::ThreadPoolBuildError> {
    thread_local! {
        static OURS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }
    if threads.is_none() && OURS.with(|o| o.get()) {
        return Ok(f());
    }
    let mut b = rayon::ThreadPoolBuilder::new()
        .stack_size(THREAD_STACK)
        .start_handler(|_| OURS.with(|o| o.set(true)));
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    Ok(b.build()?.install(f))
}

/// Tracked classes `K`.
pub const K: usize = 6;
/// Cluster capacity `M`: 254, the most `u8` labels name (255 marks cells
/// outside `F`); the cap in use is `ClusterConfig::max_clusters`
/// (`search.cluster.max_clusters` in the configuration file), 128 by default.
pub const CLUSTERS: usize = 254;

/// The host grid type.
pub type HostGrid = objsearch_core::Grid<HOST_CELLS, HOST_WORDS>;
/// The host policy type (BBDPS's network plugs in here).
pub type HostPolicy = AnyPolicy<net::qnet::HostNet, CLUSTERS>;
/// The host searcher type.
pub type HostSearcher = Searcher<HostPolicy, K, HOST_CELLS, HOST_WORDS, HOST_CANDIDATES, CLUSTERS>;

/// The COCO ids of the tracked classes (shared with the firmware).
pub const TRACKED: [u8; K] = objsearch_core::presets::TRACKED;

/// The tracked class map.
pub fn class_map() -> objsearch_core::ClassMap<K> {
    // TRACKED holds six distinct ids below 80.
    objsearch_core::ClassMap::new(TRACKED).expect("TRACKED is a valid class map")
}
