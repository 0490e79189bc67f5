//! The firmware's boards as the host sees them: one per board folder
//! (`firmware/boards/<board>/`, read by the firmware's build script into
//! `objsearch_firmware::boards::ALL` and `objsearch_firmware::for_each_board!`):
//! what each holds (the firmware crate's own capacity constants, the ones
//! its application is sized by), how QEMU emulates it, where its ELF is
//! built, and the check that a map fits before any byte of it is sent.

use super::inprocess::{linked_firmware, LinkedFirmware};
use super::BrainError;
use crate::world::World;
use objsearch_core::nn::scratch_len;
use objsearch_firmware::boards::Spec;
use objsearch_firmware::capacity::Capacity;
use std::path::{Path, PathBuf};

/// The `Board` enum, one variant per board folder, and what needs each
/// board's compile-time capacities (the in-process firmware).
macro_rules! board_enum {
    (default $default:ident; $($variant:ident $module:ident $doc:literal),* $(,)?) => {
        /// A firmware board (`--board`): one per folder `firmware/boards/<board>/`.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Board {
            $(
                #[doc = $doc]
                $variant,
            )*
        }

        impl Board {
            /// Every board, in the order of their folders' names.
            pub const ALL: [Board; objsearch_firmware::boards::ALL.len()] =
                [$(Board::$variant),*];

            /// The board's facts, from its folder.
            pub fn spec(self) -> &'static Spec {
                match self {
                    $(Board::$variant => &objsearch_firmware::boards::$module::SPEC,)*
                }
            }

            /// The board's firmware application linked into this process,
            /// with its embedded weights (`super::InProcess`).
            pub(super) fn linked(self) -> Result<Box<dyn LinkedFirmware>, BrainError> {
                match self {
                    $(Board::$variant => {
                        use objsearch_firmware::capacity::{$module as cap, M};
                        linked_firmware::<
                            { cap::N },
                            { cap::W },
                            { cap::C },
                            M,
                            { cap::SCRATCH },
                            { cap::MAP_BYTES },
                        >()
                    })*
                }
            }
        }

        /// The firmware's default board (`default = true` in its `board.toml`).
        impl Default for Board {
            fn default() -> Self {
                Board::$default
            }
        }
    };
}

objsearch_firmware::for_each_board!(board_enum);

impl Board {
    /// The board of `--board <name>`.
    pub fn named(name: &str) -> Option<Board> {
        Board::ALL.into_iter().find(|b| b.name() == name)
    }

    /// The name `--board` takes (its folder's, and the firmware's feature
    /// `board-<name>`).
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// What the board's firmware holds.
    pub fn capacity(self) -> Capacity {
        self.spec().capacity
    }

    /// The QEMU machine that emulates it.
    pub fn qemu_machine(self) -> &'static str {
        self.spec().qemu_machine
    }

    /// The `-serial` arguments that put the firmware's link on `chardev`
    /// (e.g. `tcp:127.0.0.1:PORT,server=on,wait=on`): `-serial null` for
    /// each port before the board's link (`qemu_serial` in its
    /// `board.toml`: the f405's USART2 is the netduinoplus2's second serial
    /// port, the m7's UART0 the AN500's first).
    pub fn serial_args(self, chardev: &str) -> Vec<String> {
        let mut args = Vec::new();
        for _ in 0..self.spec().qemu_serial {
            args.extend(["-serial".to_string(), "null".to_string()]);
        }
        args.extend(["-serial".to_string(), chardev.to_string()]);
        args
    }

    /// The cargo features of the board's release ELF (with the default
    /// features off).
    pub fn features(self) -> String {
        format!("{},semihosting", self.spec().feature)
    }

    /// The cargo target directory, under the workspace's `target/`, that
    /// the board's ELF is built in: the default board's is the default one,
    /// every other board's its own (`target/<name>`), so that two ELFs
    /// never overwrite each other.
    pub fn target_subdir(self) -> Option<&'static str> {
        (!self.spec().default).then(|| self.name())
    }

    /// The board's release ELF under the workspace's target directory
    /// `target` (see [`Board::build_command`]).
    pub fn elf_in(self, target: &Path) -> PathBuf {
        let dir = match self.target_subdir() {
            Some(sub) => target.join(sub),
            None => target.to_path_buf(),
        };
        dir.join("thumbv7em-none-eabihf/release/objsearch-firmware")
    }

    /// The default ELF path, relative to the workspace root.
    pub fn default_elf(self) -> PathBuf {
        self.elf_in(Path::new("target"))
    }

    /// The command that builds [`Board::default_elf`], as a user types it
    /// at the workspace root.
    pub fn build_command(self) -> String {
        let mut c = String::from(
            "cargo build -p objsearch-firmware --release --target thumbv7em-none-eabihf",
        );
        if let Some(sub) = self.target_subdir() {
            c.push_str(&format!(
                " --no-default-features --features {} --target-dir target/{sub}",
                self.features()
            ));
        }
        c
    }
}

/// `--board`: every board by name, with its description as the help.
impl clap::ValueEnum for Board {
    fn value_variants<'a>() -> &'a [Self] {
        &Board::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()).help(self.spec().description))
    }
}

impl std::fmt::Display for Board {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What of a map exceeds a capacity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Grid cells (width × height).
    Cells,
    /// Candidate cells (the belief's slots).
    Candidates,
    /// Bytes of int8 DQN activation scratch (BBDPS only).
    DqnScratch,
}

impl Quantity {
    fn words(self) -> &'static str {
        match self {
            Quantity::Cells => "cells",
            Quantity::Candidates => "candidate cells",
            Quantity::DqnScratch => "bytes of DQN scratch",
        }
    }
}

/// A map larger than what a board (or an MCU) holds, said in words before
/// anything is sent: "map has 5562 cells; board f405 holds 4096".
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("map {map} has {needs} {}; {holder} holds {holds}", .quantity.words())]
pub struct CapacityError {
    /// The map's name.
    pub map: String,
    /// What exceeds the capacity.
    pub quantity: Quantity,
    /// How much the map needs.
    pub needs: usize,
    /// Who holds less: `board f405`, or `the MCU` for a link whose board is
    /// not known.
    pub holder: String,
    /// How much that is.
    pub holds: usize,
}

/// Whether `world` fits `cap`: its grid cells, its candidate cells and, when
/// BBDPS runs with a network of `dqn_channels` input channels, the DQN's
/// scratch. `holder` names who holds `cap` in the error.
pub fn check_fits(
    cap: &Capacity,
    holder: &str,
    world: &World,
    dqn_channels: Option<usize>,
) -> Result<(), CapacityError> {
    let g = &world.grid;
    let (w, h) = (g.width() as usize, g.height() as usize);
    let mut needs = vec![
        (Quantity::Cells, w * h, cap.cells),
        (Quantity::Candidates, g.candidates().count(), cap.candidates),
    ];
    if let Some(ch) = dqn_channels {
        needs.push((
            Quantity::DqnScratch,
            scratch_len(ch, w, h, cap.clusters),
            cap.dqn_scratch,
        ));
    }
    match needs.into_iter().find(|&(_, n, holds)| n > holds) {
        None => Ok(()),
        Some((quantity, needs, holds)) => Err(CapacityError {
            map: world.name.clone(),
            quantity,
            needs,
            holder: holder.to_string(),
            holds,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_board_folder_is_a_board() {
        assert_eq!(Board::ALL.len(), objsearch_firmware::boards::ALL.len());
        for (b, spec) in Board::ALL.iter().zip(&objsearch_firmware::boards::ALL) {
            assert_eq!(b.name(), spec.name);
            assert_eq!(Board::named(spec.name), Some(*b));
            assert_eq!(b.capacity().board, spec.name);
            let serial = b.serial_args("x");
            assert_eq!(serial.len(), 2 * (spec.qemu_serial + 1));
            assert_eq!(serial[serial.len() - 2..], ["-serial", "x"]);
        }
        assert_eq!(Board::ALL.iter().filter(|b| b.spec().default).count(), 1);
        assert!(Board::default().spec().default);
        assert_eq!(Board::named("nope"), None);
    }

    #[test]
    fn the_two_boards_differ_where_they_must() {
        assert_eq!(Board::F405.name(), "f405");
        assert_eq!(Board::M7.name(), "m7");
        assert!(Board::M7.capacity().cells > 4 * Board::F405.capacity().cells);
        assert_ne!(Board::F405.default_elf(), Board::M7.default_elf());
        assert_eq!(
            Board::F405.default_elf(),
            Path::new("target/thumbv7em-none-eabihf/release/objsearch-firmware")
        );
        assert_eq!(Board::default(), Board::F405);
        assert_eq!(
            Board::F405.serial_args("x"),
            ["-serial", "null", "-serial", "x"]
        );
        assert_eq!(Board::M7.serial_args("x"), ["-serial", "x"]);
        assert!(Board::M7
            .build_command()
            .ends_with("--target-dir target/m7"));
    }

    #[test]
    fn a_map_over_capacity_is_named_with_both_numbers() {
        let office = crate::world::office();
        let apartment = crate::world::apartment();
        let f405 = Board::F405.capacity();
        assert_eq!(check_fits(&f405, "board f405", &apartment, Some(5)), Ok(()));
        let tiny = Capacity { cells: 100, ..f405 };
        let e = check_fits(&tiny, "board f405", &office, None).unwrap_err();
        assert_eq!(e.quantity, Quantity::Cells);
        assert_eq!(
            e.to_string(),
            "map office has 660 cells; board f405 holds 100"
        );
        let few = Capacity {
            candidates: 10,
            ..f405
        };
        let e = check_fits(&few, "the MCU", &office, None).unwrap_err();
        assert_eq!(e.quantity, Quantity::Candidates);
        assert!(
            e.to_string().ends_with("candidate cells; the MCU holds 10"),
            "{e}"
        );
        let no_dqn = Capacity {
            dqn_scratch: 1000,
            ..f405
        };
        assert_eq!(check_fits(&no_dqn, "board f405", &office, None), Ok(()));
        let e = check_fits(&no_dqn, "board f405", &office, Some(4)).unwrap_err();
        assert_eq!(e.quantity, Quantity::DqnScratch);
    }
}
