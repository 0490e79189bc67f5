//! Every board's application and server types, sized by its capacities
//! (`crate::capacity::<board>`), and its facts for the host ([`Spec`],
//! [`ALL`]): one module per board folder (`firmware/boards/<board>/`),
//! made by `build/main.rs`. The binary runs the one its board feature selects
//! ([`crate::App`], [`crate::Server`]); the host links every board's, so
//! `objsearch eval --brain firmware --board m7` runs the m7's application
//! in-process, and it makes its `Board` enum with [`crate::for_each_board`].

use crate::capacity::Capacity;

/// A memory region of the board's `memory.x`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    /// Its first address.
    pub origin: u32,
    /// Its size in bytes.
    pub length: u32,
}

/// What the host and the tools know of a board: its folder's `board.toml`
/// and `memory.x`, and its capacity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spec {
    /// The board's name: its folder's, `--board`'s.
    pub name: &'static str,
    /// One line: the part and its memories.
    pub description: &'static str,
    /// Its cargo feature, `board-<name>`.
    pub feature: &'static str,
    /// Whether it is the default board (the default features' and
    /// `target/`'s; the others' ELFs are built in `target/<name>/`).
    pub default: bool,
    /// The QEMU machine that emulates it (`-machine`).
    pub qemu_machine: &'static str,
    /// Which of QEMU's `-serial` ports (0 = the first) is the host link;
    /// the ones before it are `-serial null`.
    pub qemu_serial: usize,
    /// Its flash (`memory.x`'s `FLASH`).
    pub flash: Region,
    /// Its SRAM (`memory.x`'s `RAM`).
    pub ram: Region,
    /// What it holds.
    pub capacity: Capacity,
}

/// The body of a board's module: its application types at its capacities.
/// `$OUT_DIR/boards.rs` calls it once per board folder.
macro_rules! board_types {
    ($board:ident) => {
        pub use crate::capacity::$board::CAPACITY;
        use crate::capacity::{$board as cap, M};
        /// The application at the board's capacity.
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
    };
}

// One module per board folder (`pub mod f405 { board_types!(f405); pub
// const SPEC: Spec = .. }`, ...), `ALL`, `pub use <board> as selected` and
// the `for_each_board!` macro.
include!(concat!(env!("OUT_DIR"), "/boards.rs"));

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_board_is_listed_once_with_its_capacity_and_one_is_the_default() {
        assert!(!ALL.is_empty());
        assert_eq!(ALL.iter().filter(|b| b.default).count(), 1);
        for (i, b) in ALL.iter().enumerate() {
            assert_eq!(b.capacity.board, b.name);
            assert_eq!(b.feature.strip_prefix("board-"), Some(b.name));
            assert!(ALL[..i].iter().all(|o| o.name < b.name), "sorted, unique");
            assert!(b.ram.length as usize > b.capacity.cells, "{}", b.name);
        }
        assert_eq!(selected::SPEC.name, "f405", "the default features' board");
        assert_eq!(f405::SPEC.qemu_serial, 1);
        assert_eq!(m7::SPEC.ram.length, 1 << 20);
    }
}
