//! The firmware's boards as the host sees them: what each holds (from the
//! firmware crate's own capacity constants, the ones its application is
//! sized by), how QEMU emulates it, where its ELF is built, and the check
//! that a map fits before any byte of it is sent.

use crate::world::World;
use objsearch_core::nn::scratch_len;
use objsearch_firmware::capacity::{self, Capacity};
use std::path::{Path, PathBuf};

/// A firmware board (`--board`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Board {
    /// STM32F405 (128 KiB SRAM), QEMU `netduinoplus2`; the default.
    #[default]
    F405,
    /// A 1 MiB-SRAM Cortex-M7, QEMU `mps2-an500`.
    M7,
}

impl Board {
    /// Every board.
    pub const ALL: [Board; 2] = [Board::F405, Board::M7];

    /// The name `--board` takes (and the firmware's feature, `board-<name>`).
    pub fn name(self) -> &'static str {
        self.capacity().board
    }

    /// What the board's firmware holds.
    pub fn capacity(self) -> Capacity {
        match self {
            Board::F405 => capacity::f405::CAPACITY,
            Board::M7 => capacity::m7::CAPACITY,
        }
    }

    /// The QEMU machine that emulates it.
    pub fn qemu_machine(self) -> &'static str {
        match self {
            Board::F405 => "netduinoplus2",
            Board::M7 => "mps2-an500",
        }
    }

    /// The `-serial` arguments that put the firmware's link on `chardev`
    /// (e.g. `tcp:127.0.0.1:PORT,server=on,wait=on`): the f405's USART2 is
    /// the netduinoplus2's second serial port, the m7's UART0 the AN500's
    /// first.
    pub fn serial_args(self, chardev: &str) -> Vec<String> {
        match self {
            Board::F405 => vec![
                "-serial".into(),
                "null".into(),
                "-serial".into(),
                chardev.into(),
            ],
            Board::M7 => vec!["-serial".into(), chardev.into()],
        }
    }

    /// The cargo features of the board's release ELF (with the default
    /// features off).
    pub fn features(self) -> &'static str {
        match self {
            Board::F405 => "board-f405,semihosting",
            Board::M7 => "board-m7,semihosting",
        }
    }

    /// The cargo target directory, under the workspace's `target/`, that
    /// the board's ELF is built in: the f405's is the default one, the m7's
    /// its own (`target/m7`), so that the two ELFs never overwrite each other.
    pub fn target_subdir(self) -> Option<&'static str> {
        match self {
            Board::F405 => None,
            Board::M7 => Some("m7"),
        }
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
    fn the_two_boards_differ_where_they_must() {
        assert_eq!(Board::F405.name(), "f405");
        assert_eq!(Board::M7.name(), "m7");
        assert!(Board::M7.capacity().cells > 4 * Board::F405.capacity().cells);
        assert_ne!(Board::F405.default_elf(), Board::M7.default_elf());
        assert_eq!(
            Board::F405.default_elf(),
            Path::new("target/thumbv7em-none-eabihf/release/objsearch-firmware")
        );
        assert_eq!(Board::F405.serial_args("x").len(), 4);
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
