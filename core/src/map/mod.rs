//! The map layer (Sec. III, III-C b, III-C d): the occupancy grid `M` with the
//! reachable free cells `F` and the candidate cells, the robot pose in the
//! map frame, shortest paths over the grid, and the free-space clusters.
//!
//! Depends only on [`crate::util`].

pub mod bitset;
pub mod cluster;
pub mod grid;
pub mod planner;
pub mod pose;
