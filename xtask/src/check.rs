//! `cargo xtask check`: the board folders, formatting, lints, the no_std
//! core builds, the core's dependency allowlist and the firmware builds
//! (CI's steps before the tests), every board's listed from its folder.

use crate::cmd::{cargo, command, output, root, run, section, TaskError};
use crate::setup::Setup;

/// The board folders' reader, the firmware build script's own (std only).
#[path = "../../firmware/build/boards.rs"]
mod boards;
pub use boards::BoardDir;

/// Every board folder (`firmware/boards/<board>/`), read and checked: each
/// has its required files and facts, and `firmware/Cargo.toml` has a
/// feature for each and a folder for each `board-*` feature (Cargo.toml
/// cannot be generated; this is the bridge, as in `firmware/build/main.rs`).
pub fn board_folders() -> Result<Vec<BoardDir>, TaskError> {
    let fw = root().join("firmware");
    let all = boards::read_all(&fw.join("boards")).map_err(TaskError::Rule)?;
    let manifest = std::fs::read_to_string(fw.join("Cargo.toml"))
        .map_err(|e| TaskError::Rule(format!("firmware/Cargo.toml: {e}")))?;
    boards::check_features(&all, &manifest).map_err(TaskError::Rule)?;
    Ok(all)
}

/// The cargo arguments that build `board`'s firmware: none for the default
/// board (the default features, the default target directory), else its
/// feature with semihosting, in `target/<board>/` when `own_dir` (where the
/// host looks for its ELF: `objsearch_sim::brain::boards::Board::default_elf`).
pub fn board_args(board: &BoardDir, own_dir: bool) -> Vec<String> {
    if board.facts.default {
        return Vec::new();
    }
    let mut args = vec![
        "--no-default-features".to_string(),
        "--features".to_string(),
        format!("{},semihosting", board.feature()),
    ];
    if own_dir {
        args.extend(["--target-dir".to_string(), format!("target/{}", board.name)]);
    }
    args
}

/// The project's build rules.
#[derive(Clone, Debug)]
pub struct Check {
    /// Target, component and tools.
    pub setup: Setup,
    /// The only crates `objsearch-core` may depend on directly (besides itself).
    pub core_allowed: &'static [&'static str],
    /// The core features built for the MCU besides the default build.
    pub core_mcu_features: &'static str,
}

impl Default for Check {
    fn default() -> Self {
        Self {
            setup: Setup::default(),
            core_allowed: &[
                "objsearch-core",
                "heapless",
                "libm",
                "micromath",
                "postcard",
                "serde",
                "defmt",
            ],
            core_mcu_features: "defmt,arm-dsp",
        }
    }
}

impl Check {
    /// Every step, in CI's order; stops at the first failure.
    pub fn run(&self) -> Result<(), TaskError> {
        self.setup.toolchain()?;
        let t = self.setup.target;
        section("board folders (firmware/boards/<board>/)");
        let boards = board_folders()?;
        for b in &boards {
            let default = if b.facts.default { ", the default" } else { "" };
            println!("{}: {}{default}", b.name, b.facts.description);
        }

        section("format and lints");
        run(cargo().args(["fmt", "--all", "--check"]))?;
        // The board drivers are modules of a file that the firmware's build script generates,
        // which `cargo fmt` does not see: check them directly.
        run(command("rustfmt")
            .args(["--check", "--edition", "2021"])
            .args(boards.iter().map(|b| b.file("mod.rs"))))?;
        run(cargo().args([
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ]))?;
        let fw_clippy = [
            "clippy",
            "-p",
            "objsearch-firmware",
            "--target",
            t,
            "--release",
        ];
        // Every board's code (clippy writes no binary, so the default target
        // directory is fine).
        for b in &boards {
            run(cargo()
                .args(fw_clippy)
                .args(board_args(b, false))
                .args(["--", "-D", "warnings"]))?;
        }

        section("file and function sizes (xtask/src/sizes.rs)");
        self.sizes()?;

        section("no_std core for Cortex-M4F");
        run(cargo().args(["build", "-p", "objsearch-core", "--target", t, "--release"]))?;
        run(cargo()
            .args(["build", "-p", "objsearch-core", "--target", t, "--release"])
            .args(["--features", self.core_mcu_features]))?;

        section("core's direct dependencies are only the allowed crates");
        self.core_dependencies()?;

        section("firmware: every board's release ELF (and the default board's RTT variant)");
        let fw = [
            "build",
            "-p",
            "objsearch-firmware",
            "--target",
            t,
            "--release",
        ];
        for b in &boards {
            // Each ELF where the host looks for it: the default board's in
            // the default target directory, every other's in its own.
            run(cargo().args(fw).args(board_args(b, true)))?;
            if b.facts.default {
                let rtt = format!("rtt,{}", b.feature());
                run(cargo()
                    .args(fw)
                    .args(["--no-default-features", "--features", &rtt]))?;
            }
        }
        // The default (semihosting) ELF is the one QEMU runs: build it last.
        run(cargo().args(fw))
    }

    /// Fail if a product source file or function is over the size rule
    /// and not in the exceptions file ([`crate::sizes::EXCEPTIONS`]), or if
    /// an exception no longer breaches it (the list only shrinks).
    pub fn sizes(&self) -> Result<(), TaskError> {
        let root = crate::cmd::root();
        let rule = |e: std::io::Error| TaskError::Rule(format!("size rule: {e}"));
        let breaches = crate::sizes::breaches(&root).map_err(rule)?;
        let listed = std::fs::read_to_string(root.join(crate::sizes::EXCEPTIONS)).map_err(rule)?;
        let problems = crate::sizes::unexcused(&breaches, &listed);
        if problems.is_empty() {
            println!(
                "{} known exceptions ({})",
                breaches.len(),
                crate::sizes::EXCEPTIONS
            );
            return Ok(());
        }
        Err(TaskError::Rule(format!(
            "size rule ({}):\n  {}",
            crate::sizes::EXCEPTIONS,
            problems.join("\n  ")
        )))
    }

    /// Fail if `objsearch-core` depends directly on a crate not allowed.
    fn core_dependencies(&self) -> Result<(), TaskError> {
        let t = self.setup.target;
        let tree = [
            "tree",
            "-p",
            "objsearch-core",
            "-e",
            "normal",
            "--target",
            t,
        ];
        run(cargo().args(tree))?;
        let listing = output(
            cargo()
                .args(tree)
                .args(["--depth", "1", "--prefix", "none", "--format", "{p}"]),
        )?;
        let bad = disallowed(&listing, self.core_allowed);
        if bad.is_empty() {
            Ok(())
        } else {
            Err(TaskError::Rule(format!(
                "objsearch-core depends on {}, which is not allowed (allowed: {})",
                bad.join(", "),
                self.core_allowed.join(", ")
            )))
        }
    }
}

/// The crate names in a `cargo tree --prefix none --format {p}` listing that
/// are not in `allowed`, sorted and without repeats.
fn disallowed(listing: &str, allowed: &[&str]) -> Vec<String> {
    let mut bad: Vec<String> = listing
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| !allowed.contains(name))
        .map(str::to_string)
        .collect();
    bad.sort();
    bad.dedup();
    bad
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_board_folder_is_built_where_the_host_looks() {
        let boards = board_folders().unwrap();
        assert!(boards.iter().any(|b| b.name == "f405" && b.facts.default));
        for b in &boards {
            let args = board_args(b, true);
            if b.facts.default {
                assert!(args.is_empty());
            } else {
                let features = format!("board-{},semihosting", b.name);
                let dir = format!("target/{}", b.name);
                assert_eq!(
                    args,
                    [
                        "--no-default-features",
                        "--features",
                        &features,
                        "--target-dir",
                        &dir
                    ]
                );
            }
        }
    }

    #[test]
    fn allowlist_flags_only_unlisted_crates() {
        let listing = "objsearch-core v0.1.0 (/x/core)\nheapless v0.8.0\nlibm v0.2.15\n\
                       rand v0.9.0\nlibm v0.2.15\nrand v0.9.0 (*)\n";
        let allowed = Check::default().core_allowed;
        assert_eq!(disallowed(listing, allowed), vec!["rand".to_string()]);
        assert!(disallowed("objsearch-core v0.1.0\nserde v1.0.0\n", allowed).is_empty());
    }
}
