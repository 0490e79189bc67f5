//! Maps from outside: ROS `map_server` maps (YAML + PGM/PNG, resampled to
//! the search's cell size, with an objects file) and procedural floor plans.

pub mod error;
pub mod generate;
pub mod image;
pub mod naming;
pub mod objects;
pub mod occupancy;
pub mod placement;
pub mod resample;
pub mod rosmap;
pub mod yaml;
