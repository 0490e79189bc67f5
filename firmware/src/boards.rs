//! Each board's application and server types, sized by its capacities
//! (`crate::capacity::{f405, m7}`). The binary runs the one its board feature
//! selects ([`crate::App`], [`crate::Server`]); the host links both, so
//! `objsearch eval --brain firmware --board m7` runs the m7's application
//! in-process.

/// The STM32F405 (128 KiB SRAM).
pub mod f405 {
    pub use crate::capacity::f405::CAPACITY;
    use crate::capacity::{f405 as cap, M};
    /// The application at the f405's capacity.
    pub type App = crate::app::App<
        { cap::N },
        { cap::W },
        { cap::C },
        M,
        { cap::SCRATCH },
        { cap::MAP_BYTES },
    >;
    /// Its searcher.
    pub type Searcher =
        crate::app::FwSearcher<{ cap::N }, { cap::W }, { cap::C }, M, { cap::SCRATCH }>;
    /// Its policy set.
    pub type Policies = crate::policies::Policies<M, { cap::SCRATCH }>;
    /// Its int8 network slot.
    pub type Net = crate::policies::FwNet<M, { cap::SCRATCH }>;
    /// The application behind its frame decoder.
    pub type Server = crate::server::Server<App>;
}

/// The 1 MiB-SRAM Cortex-M7 (QEMU `mps2-an500`).
pub mod m7 {
    pub use crate::capacity::m7::CAPACITY;
    use crate::capacity::{m7 as cap, M};
    /// The application at the m7's capacity.
    pub type App = crate::app::App<
        { cap::N },
        { cap::W },
        { cap::C },
        M,
        { cap::SCRATCH },
        { cap::MAP_BYTES },
    >;
    /// Its searcher.
    pub type Searcher =
        crate::app::FwSearcher<{ cap::N }, { cap::W }, { cap::C }, M, { cap::SCRATCH }>;
    /// Its policy set.
    pub type Policies = crate::policies::Policies<M, { cap::SCRATCH }>;
    /// Its int8 network slot.
    pub type Net = crate::policies::FwNet<M, { cap::SCRATCH }>;
    /// The application behind its frame decoder.
    pub type Server = crate::server::Server<App>;
}

/// The board the binary is built for (its feature).
#[cfg(feature = "board-f405")]
pub use f405 as selected;
/// The board the binary is built for (its feature).
#[cfg(all(feature = "board-m7", not(feature = "board-f405")))]
pub use m7 as selected;
