//! Three jobs, all at build time:
//!
//! 1. Embed the int8 BBDPS weights: write `$OUT_DIR/blobs.rs`, which
//!    `src/blobs.rs` includes, with one `include_bytes!` static per
//!    (world, variant) pair. The file names come from
//!    `objsearch_core::nn::WeightsName`, the one naming rule that the host's
//!    weights store and the scripts use too.
//! 2. Read the board folders, `boards/<name>/` (`boards.rs` beside this
//!    file, shared with xtask; `docs/design/boards.md`), and write the per-board code
//!    from them: `$OUT_DIR/capacity.rs`, `boards.rs` and `budget.rs` (one
//!    module per board, included by `src/capacity.rs`, `src/boards.rs` and
//!    `src/budget.rs`) and `board_support.rs` (the selected board's drivers,
//!    included by `src/board/mod.rs`). A folder missing a file, or a board
//!    without its feature in `Cargo.toml`, fails the build here.
//! 3. Link the firmware binary with cortex-m-rt's `link.x` (which includes
//!    `memory.x`: the selected board's, `boards/<board>/memory.x`) and
//!    defmt's `defmt.x`, only when building for the MCU.
use objsearch_core::nn::{Variant, WeightsName};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

mod boards;
use boards::BoardDir;

/// The worlds with embedded networks.
const WORLDS: [&str; 2] = ["apartment", "office"];
/// The variants embedded for each world. Variant-major: the order of
/// `blobs::WEIGHTS` (paper4 for every world, then geodesic5).
const VARIANTS: [Variant; 2] = [Variant::Paper, Variant::Geodesic];

fn main() {
    println!("cargo:rerun-if-changed=build/main.rs");
    println!("cargo:rerun-if-changed=build/boards.rs");
    println!("cargo:rerun-if-changed=Cargo.toml");
    // A directory: cargo rescans it, so a new board folder reruns this.
    println!("cargo:rerun-if-changed=boards");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let weights = root.join("..").join("weights");
    let code = blobs_rs(&weights);
    std::fs::write(out.join("blobs.rs"), code).expect("write $OUT_DIR/blobs.rs");

    let all = boards::read_all(&root.join("boards")).unwrap_or_else(|e| fail(&e));
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).expect("read Cargo.toml");
    boards::check_features(&all, &manifest).unwrap_or_else(|e| fail(&e));
    for b in &all {
        for f in boards::REQUIRED {
            println!("cargo:rerun-if-changed={}", b.file(f).display());
        }
    }
    let (selected, feature_error) = selected(&all);
    let write = |name: &str, code: String| {
        std::fs::write(out.join(name), code)
            .unwrap_or_else(|e| panic!("write $OUT_DIR/{name}: {e}"))
    };
    write("capacity.rs", capacity_rs(&all, selected, feature_error));
    write("boards.rs", boards_rs(&all, selected));
    write("budget.rs", budget_rs(&all, selected));
    write("board_support.rs", board_support_rs(selected));

    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }
    let script = selected.file("memory.x");
    std::fs::copy(&script, out.join("memory.x"))
        .unwrap_or_else(|e| panic!("copy {}: {e}", script.display()));
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=--nmagic");
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
    println!("cargo:rustc-link-arg-bins=-Tdefmt.x");
}

/// Stop the build with `why` (a board folder or the manifest is wrong).
fn fail(why: &str) -> ! {
    panic!("{why}");
}

/// The board of the build's one board feature, and the `compile_error!`
/// message when not exactly one is on (the default board is used then, so
/// that message is the error shown).
fn selected(all: &[BoardDir]) -> (&BoardDir, Option<String>) {
    let on: Vec<&BoardDir> = all
        .iter()
        .filter(|b| {
            std::env::var_os(format!("CARGO_FEATURE_BOARD_{}", b.name.to_uppercase())).is_some()
        })
        .collect();
    let default = all
        .iter()
        .find(|b| b.facts.default)
        .expect("read_all checks it");
    let features = |bs: &[&BoardDir]| {
        bs.iter()
            .map(|b| format!("`{}`", b.feature()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let other = all.iter().find(|b| !b.facts.default).unwrap_or(default);
    let example = format!(
        "--no-default-features --features {},semihosting",
        other.feature()
    );
    match on.as_slice() {
        [one] => (one, None),
        [] => (
            default,
            Some(format!(
                "objsearch-firmware: enable one board feature, {} (`{}` is the default; with \
                 --no-default-features, add e.g. {example})",
                features(&all.iter().collect::<Vec<_>>()),
                default.feature()
            )),
        ),
        many => (
            default,
            Some(format!(
                "objsearch-firmware: enable exactly one board feature, not {} (for board {}: {example})",
                features(many),
                other.name
            )),
        ),
    }
}

/// `#[doc = ...]` for a board's module.
fn module_doc(b: &BoardDir, what: &str) -> String {
    format!(
        "#[doc = {:?}]\n",
        format!(
            "{}: {what} (`firmware/boards/{}/`).",
            b.facts.description, b.name
        )
    )
}

/// `$OUT_DIR/capacity.rs`: each board's capacities (`src/capacity.rs`'s
/// `board_capacity!`), the work-ahead table and the selected board.
fn capacity_rs(all: &[BoardDir], selected: &BoardDir, feature_error: Option<String>) -> String {
    let mut code = String::from(
        "// @generated by firmware/build/main.rs from firmware/boards/*/board.toml.\n",
    );
    for b in all {
        let f = &b.facts;
        code += &module_doc(b, "its capacities");
        writeln!(
            code,
            "pub mod {} {{\n    board_capacity! {{ name: {:?}, grid_side: {}, candidates: {}, ahead: ({}, {}, {}) }}\n}}",
            b.name, b.name, f.grid_side, f.candidates, f.ahead[0], f.ahead[1], f.ahead[2]
        )
        .expect("write to a String");
    }
    writeln!(
        code,
        "/// Every board's grid cells and work-ahead budget, for [`ahead_for`].\n\
         const AHEADS: [(usize, AheadBudget); {}] = [{}];\n\
         /// The capacities of the board the binary is built for (its feature).\n\
         pub use {} as selected;",
        all.len(),
        all.iter()
            .map(|b| format!("({0}::N, {0}::AHEAD)", b.name))
            .collect::<Vec<_>>()
            .join(", "),
        selected.name
    )
    .expect("write to a String");
    if let Some(e) = feature_error {
        writeln!(code, "compile_error!({e:?});").expect("write to a String");
    }
    code
}

/// `$OUT_DIR/boards.rs`: each board's types (`src/boards.rs`'s
/// `board_types!`) and facts (`SPEC`), [`ALL`], the selected board and the
/// `for_each_board!` macro for the host's `Board` enum.
fn boards_rs(all: &[BoardDir], selected: &BoardDir) -> String {
    let mut code = String::from(
        "// @generated by firmware/build/main.rs from firmware/boards/*/{board.toml,memory.x}.\n",
    );
    for b in all {
        let f = &b.facts;
        code += &module_doc(b, "its application types and facts");
        writeln!(
            code,
            "pub mod {name} {{\n    board_types!({name});\n    \
             /// The board's facts (its folder's `board.toml` and `memory.x`).\n    \
             pub const SPEC: super::Spec = super::Spec {{\n        \
             name: {name:?},\n        description: {description:?},\n        \
             feature: {feature:?},\n        default: {default},\n        \
             qemu_machine: {machine:?},\n        qemu_serial: {serial},\n        \
             flash: super::Region {{ origin: {fo:#x}, length: {fl} }},\n        \
             ram: super::Region {{ origin: {ro:#x}, length: {rl} }},\n        \
             capacity: CAPACITY,\n    }};\n}}",
            name = b.name,
            description = f.description,
            feature = b.feature(),
            default = f.default,
            machine = f.qemu_machine,
            serial = f.qemu_serial,
            fo = b.flash.origin,
            fl = b.flash.length,
            ro = b.ram.origin,
            rl = b.ram.length,
        )
        .expect("write to a String");
    }
    let default = all
        .iter()
        .find(|b| b.facts.default)
        .expect("read_all checks it");
    let variants = all
        .iter()
        .map(|b| format!("{} {} {:?}", b.type_name(), b.name, b.facts.description))
        .collect::<Vec<_>>()
        .join(", ");
    writeln!(
        code,
        "/// Every board, in the order of its folder's names.\n\
         pub const ALL: [Spec; {n}] = [{all}];\n\
         /// The board the binary is built for (its feature).\n\
         pub use {selected} as selected;\n\
         /// Calls `$m! {{ default TYPE; TYPE module \"description\", ... }}` with every board\n\
         /// (its type name, its module here and in `capacity` and `budget`, its\n\
         /// description), in the order of [`ALL`]; the host makes its `Board` enum with it.\n\
         #[macro_export]\n\
         macro_rules! for_each_board {{\n    ($m:ident) => {{\n        \
         $m! {{ default {default}; {variants} }}\n    }};\n}}",
        n = all.len(),
        all = all
            .iter()
            .map(|b| format!("{}::SPEC", b.name))
            .collect::<Vec<_>>()
            .join(", "),
        selected = selected.name,
        default = default.type_name(),
    )
    .expect("write to a String");
    code
}

/// `$OUT_DIR/budget.rs`: each board's RAM budget (`src/budget.rs`'s
/// `board_budget!`, with `memory.x`'s RAM) and the selected board.
fn budget_rs(all: &[BoardDir], selected: &BoardDir) -> String {
    let mut code = String::from(
        "// @generated by firmware/build/main.rs from firmware/boards/*/{board.toml,memory.x}.\n",
    );
    for b in all {
        code += &module_doc(b, "its RAM budget");
        writeln!(
            code,
            "pub mod {} {{\n    board_budget! {{ name: {}, sram: {}, stack_reserve: {} }}\n}}",
            b.name, b.name, b.ram.length, b.facts.stack_reserve
        )
        .expect("write to a String");
    }
    writeln!(
        code,
        "/// The budget of the board the binary is built for (its feature).\n\
         pub use {} as selected;",
        selected.name
    )
    .expect("write to a String");
    code
}

/// `$OUT_DIR/board_support.rs`: the selected board's drivers, its folder's
/// `mod.rs` as the module `board::<name>`, and `board::Selected`.
fn board_support_rs(b: &BoardDir) -> String {
    format!(
        "// @generated by firmware/build/main.rs: the drivers of the board of the build's feature.\n\
         #[path = {path:?}]\n\
         mod {name};\n\
         /// The board this binary is built for.\n\
         pub type Selected = {name}::{ty};\n",
        path = b.file("mod.rs").display().to_string(),
        name = b.name,
        ty = b.type_name(),
    )
}

/// The Rust source of the embedded weights: a static per file (named after
/// its stem, so that `scripts/memory_budget.py` finds them under
/// `objsearch_firmware::blobs`), then `WEIGHTS` and `NAMES` in the same order.
fn blobs_rs(dir: &Path) -> String {
    let stems: Vec<String> = VARIANTS
        .iter()
        .flat_map(|&variant| {
            WORLDS
                .iter()
                .map(move |&world| WeightsName { world, variant })
        })
        .map(|name| name.to_string())
        .collect();
    let mut code = String::from("// @generated by firmware/build/main.rs from weights/*.bin.\n");
    let mut idents = Vec::new();
    for stem in &stems {
        let path = dir.join(format!("{stem}.bin"));
        println!("cargo:rerun-if-changed={}", path.display());
        let path = path.to_str().expect("the weights path is UTF-8");
        let ident = stem.to_uppercase().replace('-', "_");
        writeln!(
            code,
            "#[doc = \"`weights/{stem}.bin`.\"]\n\
             pub static {ident}: [u8; include_bytes!({path:?}).len()] = *include_bytes!({path:?});"
        )
        .expect("write to a String");
        idents.push(ident);
    }
    let n = stems.len();
    writeln!(
        code,
        "/// The embedded files, in this order.\n\
         pub static WEIGHTS: [&[u8]; {n}] = [{}];\n\
         /// Their file stems (`WeightsName`), for the boot log.\n\
         pub const NAMES: [&str; {n}] = {stems:?};",
        idents
            .iter()
            .map(|i| format!("&{i}"))
            .collect::<Vec<_>>()
            .join(", "),
    )
    .expect("write to a String");
    code
}
