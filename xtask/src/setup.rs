//! Set-up for the tests: the Cortex-M target and `llvm-tools` through
//! rustup, and `qemu-system-arm` for the QEMU hardware-in-the-loop test
//! (installed with apt when running as root, else a message saying how).

use crate::cmd::{command, line, output, run, section, TaskError};
use std::path::{Path, PathBuf};

/// What the tests need besides the pinned toolchain.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The firmware's rustup target.
    pub target: &'static str,
    /// The rustup component the memory budget reads the ELF with.
    pub component: &'static str,
    /// The emulator the HIL test starts (looked up on `PATH`).
    pub qemu: &'static str,
    /// The Debian/Ubuntu package that has it.
    pub qemu_apt_package: &'static str,
    /// The font replays and charts draw text with (`objsearch_sim::viz::text`).
    pub font: &'static str,
    /// The Debian/Ubuntu package that has it.
    pub font_apt_package: &'static str,
}

impl Default for Setup {
    fn default() -> Self {
        Self {
            target: "thumbv7em-none-eabihf",
            component: "llvm-tools",
            qemu: "qemu-system-arm",
            qemu_apt_package: "qemu-system-arm",
            font: "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            font_apt_package: "fonts-dejavu-core",
        }
    }
}

impl Setup {
    /// The rustup target and component only (enough to build and lint).
    pub fn toolchain(&self) -> Result<(), TaskError> {
        section("set-up: rustup target and component");
        let targets = rustup(&["target", "list", "--installed"])?;
        if has_line(&targets, self.target) {
            eprintln!("target {} is installed", self.target);
        } else {
            run(command("rustup").args(["target", "add", self.target]))?;
        }
        let components = rustup(&["component", "list", "--installed"])?;
        if has_line(&components, self.component) {
            eprintln!("component {} is installed", self.component);
        } else {
            run(command("rustup").args(["component", "add", self.component]))?;
        }
        Ok(())
    }

    /// Everything the workspace tests need: [`Setup::toolchain`], the font
    /// and QEMU.
    pub fn all(&self) -> Result<(), TaskError> {
        self.toolchain()?;
        self.font()?;
        section("set-up: QEMU");
        if let Some(p) = find_on_path(self.qemu) {
            eprintln!("{} is {}", self.qemu, p.display());
            return Ok(());
        }
        if is_root() && find_on_path("apt-get").is_some() {
            eprintln!(
                "{} is not on PATH; installing the apt package {}",
                self.qemu, self.qemu_apt_package
            );
            run(command("apt-get").arg("update"))?;
            run(command("apt-get").args(["install", "-y", self.qemu_apt_package]))?;
            if find_on_path(self.qemu).is_some() {
                return Ok(());
            }
        }
        Err(TaskError::MissingTool {
            help: self.qemu_help(),
        })
    }

    /// The font for replay captions and chart labels (`$OBJSEARCH_FONT`
    /// overrides it): installed with apt as root when missing.
    fn font(&self) -> Result<(), TaskError> {
        section("set-up: font");
        if let Some(f) = std::env::var_os("OBJSEARCH_FONT") {
            eprintln!("OBJSEARCH_FONT = {}", Path::new(&f).display());
            return Ok(());
        }
        if Path::new(self.font).is_file() {
            eprintln!("font {} is there", self.font);
            return Ok(());
        }
        if is_root() && find_on_path("apt-get").is_some() {
            eprintln!(
                "{} is missing; installing the apt package {}",
                self.font, self.font_apt_package
            );
            run(command("apt-get").arg("update"))?;
            run(command("apt-get").args(["install", "-y", self.font_apt_package]))?;
            if Path::new(self.font).is_file() {
                return Ok(());
            }
        }
        Err(TaskError::MissingTool {
            help: format!(
                "{} is missing: replays and charts draw text with it. Install it \
                 (Debian/Ubuntu: sudo apt-get install -y {}) or set OBJSEARCH_FONT to a .ttf file",
                self.font, self.font_apt_package
            ),
        })
    }

    /// What to do when QEMU is missing and this task cannot install it.
    fn qemu_help(&self) -> String {
        format!(
            "{qemu} is not on PATH, and this task can install it only as root on a system with apt-get.\n\
             The QEMU hardware-in-the-loop test needs it. Install the package and rerun `cargo xtask test`:\n  \
             Debian/Ubuntu: sudo apt-get install -y {pkg}\n  \
             Fedora:        sudo dnf install -y qemu-system-arm\n  \
             Arch:          sudo pacman -S qemu-system-arm\n  \
             macOS:         brew install qemu",
            qemu = self.qemu,
            pkg = self.qemu_apt_package,
        )
    }
}

/// `rustup <args>`'s output, with a hint if rustup itself is missing.
fn rustup(args: &[&str]) -> Result<String, TaskError> {
    let mut c = command("rustup");
    c.args(args);
    output(&mut c).map_err(|e| match e {
        TaskError::Spawn { .. } => TaskError::MissingTool {
            help: format!(
                "cannot run `{}`: rustup is not on PATH. Install it from https://rustup.rs \
                 (the toolchain is pinned by rust-toolchain.toml)",
                line(&c)
            ),
        },
        e => e,
    })
}

/// Whether a rustup listing has `name`, bare or with a suffix
/// (`llvm-tools-x86_64-unknown-linux-gnu`, older `llvm-tools-preview-...`).
fn has_line(listing: &str, name: &str) -> bool {
    listing.lines().map(str::trim).any(|l| {
        l.strip_prefix(name)
            .is_some_and(|rest| rest.is_empty() || rest.starts_with('-'))
    })
}

/// The first executable file called `name` in `PATH`.
pub fn find_on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| is_executable(p))
}

#[cfg(unix)]
fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    p.metadata()
        .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

#[cfg(not(unix))]
fn is_executable(p: &Path) -> bool {
    p.is_file() || p.with_extension("exe").is_file()
}

/// Whether this process runs as root (`id -u` prints 0).
fn is_root() -> bool {
    output(command("id").arg("-u")).is_ok_and(|o| o.trim() == "0")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rustup_listings_match_with_or_without_host_suffix() {
        let targets = "thumbv7em-none-eabihf\nx86_64-unknown-linux-gnu\n";
        assert!(has_line(targets, "thumbv7em-none-eabihf"));
        assert!(!has_line(targets, "thumbv7em-none-eabi"));
        let components = "cargo-x86_64-unknown-linux-gnu\nllvm-tools-x86_64-unknown-linux-gnu\n";
        assert!(has_line(components, "llvm-tools"));
        assert!(has_line(
            "llvm-tools-preview-x86_64-apple-darwin\n",
            "llvm-tools"
        ));
        assert!(!has_line(components, "rustfmt"));
        assert!(!has_line("llvm-toolsmith\n", "llvm-tools"));
    }

    #[test]
    fn path_lookup_finds_executables_only() {
        assert!(find_on_path("sh").is_some());
        assert!(find_on_path("no-such-tool-objsearch").is_none());
    }

    #[test]
    fn qemu_help_names_the_package_and_the_command() {
        let h = Setup::default().qemu_help();
        assert!(h.contains("sudo apt-get install -y qemu-system-arm"), "{h}");
        assert!(h.contains("cargo xtask test"), "{h}");
    }
}
