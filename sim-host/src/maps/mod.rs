//! Maps from outside: ROS `map_server` maps (YAML + PGM/PNG, resampled to
//! the search's cell size, with an objects file) and procedural floor plans.

pub mod generate;
pub mod rosmap;
