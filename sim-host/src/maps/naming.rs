//! The weights name of a ROS map (the name its trained network is stored
//! under), from its YAML path.

use objsearch_core::nn::format::MAX_WORLD_NAME;
use std::path::Path;

/// The weights name of a ROS map: `map-`, the YAML's folder name and its
/// file stem (`map-aws_bookstore-map`: many maps are all called
/// `map.yaml`), each character outside `[A-Za-z0-9._-]` replaced by `_`,
/// cut to [`MAX_WORLD_NAME`] bytes. Two maps that still share a name get one
/// weights file name; the map digest in the file tells them apart.
pub fn weights_name(yaml: &Path) -> String {
    let part = |p: Option<&std::ffi::OsStr>| p.map(|s| s.to_string_lossy().into_owned());
    let stem = part(yaml.file_stem()).unwrap_or_default();
    let dir = part(yaml.parent().and_then(|d| d.file_name()));
    let raw = match dir {
        Some(d) if !d.is_empty() => format!("{d}-{stem}"),
        _ => stem,
    };
    let mut name = String::from("map-");
    for c in raw.chars() {
        if name.len() >= MAX_WORLD_NAME {
            break;
        }
        name.push(
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            },
        );
    }
    name
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_names_are_sanitised_and_never_a_builtin() {
        assert_eq!(
            weights_name(Path::new("../shared/maps/aws_bookstore/map.yaml")),
            "map-aws_bookstore-map"
        );
        assert_eq!(weights_name(Path::new("office.yaml")), "map-office");
        assert_eq!(
            weights_name(Path::new("/x/willow garage (v2).yml")),
            "map-x-willow_garage__v2_"
        );
        let long = format!("/m/{}.yaml", "é".repeat(100));
        let n = weights_name(Path::new(&long));
        assert!(
            n.len() <= MAX_WORLD_NAME && n.starts_with("map-m-___"),
            "{n}"
        );
        assert!(objsearch_core::nn::format::valid_world_name(&n));
    }
}
