//! `objsearch weights`: list the weights store, the files for each world and
//! variant as the store names them, and whether each loads (for this world's
//! map: name and digest). Exits 1 if one is missing or refused, so that
//! scripts can check what training wrote without knowing the naming rule.

use super::common::{load_world, VariantArg, WeightsArg};
use crate::maps::rosmap::MapOptions;

#[derive(clap::Args)]
pub struct WeightsArgs {
    /// Worlds: built-in names or ROS map YAML files (default: office and
    /// apartment). A ROS map's weights are named `map-<file stem>`.
    #[arg(long = "world")]
    worlds: Vec<String>,
    /// Search-grid cell size for ROS maps, metres (it changes the digest).
    #[arg(long, default_value = "0.30")]
    resolution: f64,
    /// Variants (repeatable; default: paper4 and geodesic5).
    #[arg(long = "variant", value_enum)]
    variants: Vec<VariantArg>,
    #[command(flatten)]
    weights: WeightsArg,
}

pub fn run(a: WeightsArgs) -> anyhow::Result<()> {
    let store = a.weights.store();
    let worlds = if a.worlds.is_empty() {
        vec!["office".to_string(), "apartment".to_string()]
    } else {
        a.worlds
    };
    let variants = if a.variants.is_empty() {
        vec![VariantArg::Paper4, VariantArg::Geodesic5]
    } else {
        a.variants
    };
    let mut bad = 0;
    for spec in &worlds {
        let opts = MapOptions {
            resolution: a.resolution,
            ..MapOptions::default()
        };
        let w = &load_world(spec, &opts)?;
        println!(
            "{}: weights name {:?}, map digest {:08x}",
            w.name,
            w.weights_name,
            w.grid.digest()
        );
        for v in variants.iter().map(|v| v.core()) {
            let int8 = store.int8_net(w, v).map(|_| v);
            let float = store.load_float(w, v).map(|n| n.variant());
            for (path, r) in [
                (store.int8_path(w, v), int8),
                (store.float_path(w, v), float),
            ] {
                match r {
                    Ok(v) => println!("{}: ok ({})", path.display(), v.name()),
                    Err(e) => {
                        bad += 1;
                        println!("{e}");
                    }
                }
            }
        }
    }
    if bad > 0 {
        anyhow::bail!(
            "{bad} weights file(s) missing or refused in {}",
            store.dir.display()
        );
    }
    Ok(())
}
