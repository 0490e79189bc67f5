//! `cargo xtask check`: formatting, lints, the no_std core builds, the core's
//! dependency allowlist and the firmware builds (CI's steps before the tests).

use crate::cmd::{cargo, output, run, section, TaskError};
use crate::setup::Setup;

/// The features of the m7 board's firmware (the default features are the
/// f405's).
const M7_FEATURES: [&str; 3] = [
    "--no-default-features",
    "--features",
    "board-m7,semihosting",
];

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
        section("format and lints");
        run(cargo().args(["fmt", "--all", "--check"]))?;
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
        run(cargo().args(fw_clippy).args(["--", "-D", "warnings"]))?;
        // The m7 board's code (clippy writes no binary, so the default
        // target directory is fine).
        run(cargo()
            .args(fw_clippy)
            .args(M7_FEATURES)
            .args(["--", "-D", "warnings"]))?;

        section("file and function sizes (xtask/src/sizes.rs)");
        self.sizes()?;

        section("no_std core for Cortex-M4F");
        run(cargo().args(["build", "-p", "objsearch-core", "--target", t, "--release"]))?;
        run(cargo()
            .args(["build", "-p", "objsearch-core", "--target", t, "--release"])
            .args(["--features", self.core_mcu_features]))?;

        section("core's direct dependencies are only the allowed crates");
        self.core_dependencies()?;

        section("firmware: both boards' release ELFs (f405, its RTT variant, m7)");
        let fw = [
            "build",
            "-p",
            "objsearch-firmware",
            "--target",
            t,
            "--release",
        ];
        run(cargo().args(fw))?;
        run(cargo()
            .args(fw)
            .args(["--no-default-features", "--features", "rtt,board-f405"]))?;
        // The m7's ELF in its own target directory (`objsearch_sim::brain::boards::
        // Board::default_elf`), where the f405's cannot overwrite it.
        run(cargo()
            .args(fw)
            .args(M7_FEATURES)
            .args(["--target-dir", "target/m7"]))?;
        // The default (f405, semihosting) ELF is the one QEMU runs: build it last.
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
    fn allowlist_flags_only_unlisted_crates() {
        let listing = "objsearch-core v0.1.0 (/x/core)\nheapless v0.8.0\nlibm v0.2.15\n\
                       rand v0.9.0\nlibm v0.2.15\nrand v0.9.0 (*)\n";
        let allowed = Check::default().core_allowed;
        assert_eq!(disallowed(listing, allowed), vec!["rand".to_string()]);
        assert!(disallowed("objsearch-core v0.1.0\nserde v1.0.0\n", allowed).is_empty());
    }
}
