//! One pixel's three-state value under `map_server`'s semantics (ROS 1
//! `map_server/image_loader`, ROS 2 `nav2_map_server`).
//!
//! **Per pixel** (0-255, the mean of the colour channels; in `trinary` mode,
//! or without alpha, the mean includes every channel, as `map_server` does):
//! - `negate` flips the value (`v := 255 - v`);
//! - `raw`: `v` is the occupancy value itself: 255 (= -1) or > 100 unknown,
//!   `v ≥ 100·occupied_thresh` occupied, `v ≤ 100·free_thresh` free, else
//!   unknown;
//! - otherwise `p = (255 - v)/255`: `p > occupied_thresh` occupied,
//!   `p < free_thresh` free, else unknown. In `scale` mode `map_server` would
//!   publish a graded value for the in-between pixels (and unknown for
//!   transparent ones); a three-state grid has no grades, so they are unknown
//!   too.

use super::yaml::{MapMeta, Mode};
use objsearch_core::CellState;

/// Three-state value of one pixel under `map_server` semantics.
pub fn classify(px: &[u8], meta: &MapMeta) -> CellState {
    let n = px.len();
    let has_alpha = n == 2 || n == 4;
    let avg_n = if meta.mode == Mode::Trinary || !has_alpha {
        n
    } else {
        n - 1
    };
    let sum: u32 = px[..avg_n].iter().map(|&b| b as u32).sum();
    let mut v = sum as f64 / avg_n as f64;
    let alpha = if n == 1 { 255 } else { px[n - 1] };
    if meta.negate {
        v = 255.0 - v;
    }
    if meta.mode == Mode::Raw {
        let v = v.round();
        if v > 100.0 {
            return CellState::Unknown;
        }
        return if v >= 100.0 * meta.occupied_thresh {
            CellState::Occupied
        } else if v <= 100.0 * meta.free_thresh {
            CellState::Free
        } else {
            CellState::Unknown
        };
    }
    let occ = (255.0 - v) / 255.0;
    if occ > meta.occupied_thresh {
        CellState::Occupied
    } else if occ < meta.free_thresh {
        if meta.mode == Mode::Scale && alpha == 0 {
            CellState::Unknown
        } else {
            CellState::Free
        }
    } else {
        CellState::Unknown
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn meta(mode: Mode, negate: bool) -> MapMeta {
        MapMeta {
            image: PathBuf::from("x.pgm"),
            image_line: Some(1),
            resolution: 0.05,
            origin: [0.0; 3],
            negate,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode,
        }
    }

    #[test]
    fn trinary_thresholds() {
        let m = meta(Mode::Trinary, false);
        assert_eq!(classify(&[0], &m), CellState::Occupied); // p = 1
        assert_eq!(classify(&[254], &m), CellState::Free); // p = 0.004
        assert_eq!(classify(&[205], &m), CellState::Unknown); // p = 0.196: not < free_thresh
        assert_eq!(classify(&[206], &m), CellState::Free); // p = 0.192
                                                           // p = (255 - 89)/255 = 0.651 > 0.65; 90 gives 0.647.
        assert_eq!(classify(&[89], &m), CellState::Occupied);
        assert_eq!(classify(&[90], &m), CellState::Unknown);
    }

    #[test]
    fn negate_flips() {
        let m = meta(Mode::Trinary, true);
        assert_eq!(classify(&[255], &m), CellState::Occupied);
        assert_eq!(classify(&[0], &m), CellState::Free);
    }

    #[test]
    fn scale_and_raw_modes() {
        let s = meta(Mode::Scale, false);
        assert_eq!(classify(&[150], &s), CellState::Unknown);
        // Scale: a transparent pixel is unknown; the mean excludes alpha.
        assert_eq!(classify(&[250, 250, 250, 0], &s), CellState::Unknown);
        assert_eq!(classify(&[250, 250, 250, 255], &s), CellState::Free);
        // Trinary averages alpha in, as map_server does: (250*3 + 0)/4 = 187.5 -> p = 0.26 -> unknown.
        let t = meta(Mode::Trinary, false);
        assert_eq!(classify(&[250, 250, 250, 0], &t), CellState::Unknown);
        let r = meta(Mode::Raw, false);
        assert_eq!(classify(&[0], &r), CellState::Free);
        assert_eq!(classify(&[100], &r), CellState::Occupied);
        assert_eq!(classify(&[65], &r), CellState::Occupied);
        assert_eq!(classify(&[40], &r), CellState::Unknown);
        assert_eq!(classify(&[255], &r), CellState::Unknown);
    }
}
