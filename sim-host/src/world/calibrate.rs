//! Temperature calibration (Sec. III-A): fit the softmax temperature `T` by
//! minimising the negative log-likelihood of the true labels on a labelled
//! validation set of simulated detections, and report the expected
//! calibration error (ECE, 15 equal-width confidence bins) before (`T = 1`)
//! and after.
//!
//! The validation set is drawn from random reachable poses on its own seed
//! stream ([`CALIBRATION_STREAM`]), apart from the evaluation's start poses
//! and episode seeds. False positives are excluded: they have no true label.

use crate::io::files::{self, FileError};
use crate::world::sensor::{observe, partners, SensorConfig};
use crate::world::World;
use objsearch_core::perception::calibration::softmax;
use objsearch_core::perception::classes::NUM_COCO;
use objsearch_core::util::rng::Rng;
use objsearch_core::Pose;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Seed stream of the calibration set.
pub const CALIBRATION_STREAM: u64 = objsearch_core::util::streams::CALIBRATION;

/// Labelled raw logits.
#[derive(Clone, Debug, Default)]
pub struct CalibrationSet {
    /// Raw logits.
    pub logits: Vec<[f32; NUM_COCO]>,
    /// True COCO class.
    pub labels: Vec<u8>,
}

/// Collect `n` labelled detections from random poses in `worlds`.
pub fn collect(worlds: &[World], sensor: &SensorConfig, n: usize, seed: u64) -> CalibrationSet {
    let mut rng = Rng::with_stream(seed, CALIBRATION_STREAM);
    let partner = partners();
    let mut set = CalibrationSet::default();
    let cells: Vec<Vec<usize>> = worlds
        .iter()
        .map(|w| {
            (0..w.grid.len())
                .filter(|&c| w.grid.is_reachable(c))
                .collect()
        })
        .collect();
    let mut tries = 0usize;
    while set.labels.len() < n && tries < 200 * n + 1000 {
        tries += 1;
        let wi = rng.below(worlds.len() as u32) as usize;
        let w = &worlds[wi];
        if cells[wi].is_empty() {
            continue;
        }
        let c = cells[wi][rng.below(cells[wi].len() as u32) as usize];
        let (x, y) = w.grid.center(c);
        let pose = Pose {
            x,
            y,
            yaw: (rng.unit() * 2.0 - 1.0) * std::f32::consts::PI,
        };
        for d in observe(w, &pose, sensor, &partner, &mut rng) {
            if let Some(t) = d.truth {
                if set.labels.len() < n {
                    set.logits.push(d.detection.logits);
                    set.labels.push(t);
                }
            }
        }
    }
    set
}

/// Mean negative log-likelihood of the labels at temperature `t`.
pub fn nll(set: &CalibrationSet, t: f64) -> f64 {
    let mut total = 0.0;
    for (z, &y) in set.logits.iter().zip(&set.labels) {
        let max = z.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v as f64));
        let lse: f64 = z
            .iter()
            .map(|&v| ((v as f64 - max) / t).exp())
            .sum::<f64>()
            .ln();
        total -= (z[y as usize] as f64 - max) / t - lse;
    }
    total / set.labels.len().max(1) as f64
}

/// The NLL-minimising temperature: golden-section search on `ln T` over
/// `[ln 0.05, ln 20]` (NLL is unimodal in `T` here).
pub fn fit_temperature(set: &CalibrationSet) -> f64 {
    let (mut a, mut b) = (0.05f64.ln(), 20.0f64.ln());
    let g = (5.0f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (nll(set, c.exp()), nll(set, d.exp()));
    for _ in 0..80 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = nll(set, c.exp());
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = nll(set, d.exp());
        }
    }
    ((a + b) / 2.0).exp()
}

/// Expected calibration error with `bins` equal-width confidence bins, using
/// the core's softmax.
pub fn ece(set: &CalibrationSet, t: f32, bins: usize) -> f64 {
    let mut conf = vec![0.0f64; bins];
    let mut acc = vec![0.0f64; bins];
    let mut count = vec![0usize; bins];
    let mut p = [0.0f32; NUM_COCO];
    for (z, &y) in set.logits.iter().zip(&set.labels) {
        if softmax(z, t, &mut p).is_err() {
            continue;
        }
        let (arg, &pmax) = p
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        let b = ((pmax as f64 * bins as f64) as usize).min(bins - 1);
        conf[b] += pmax as f64;
        acc[b] += (arg == y as usize) as u8 as f64;
        count[b] += 1;
    }
    let n: usize = count.iter().sum();
    (0..bins)
        .filter(|&b| count[b] > 0)
        .map(|b| {
            (count[b] as f64 / n.max(1) as f64)
                * (acc[b] / count[b] as f64 - conf[b] / count[b] as f64).abs()
        })
        .sum()
}

/// What `objsearch calibrate` writes (`config/calibration.json`). Only
/// `temperature` is needed to read one; the other fields report the fit and
/// default to 0 when absent (a hand-written file with just a temperature).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Calibration {
    /// Fitted temperature `T`, in [[`MIN_TEMPERATURE`], [`MAX_TEMPERATURE`]].
    pub temperature: f32,
    /// Validation detections.
    #[serde(default)]
    pub samples: usize,
    /// Seed of the validation set.
    #[serde(default)]
    pub seed: u64,
    /// ECE at `T = 1`.
    #[serde(default)]
    pub ece_before: f64,
    /// ECE at the fitted `T`.
    #[serde(default)]
    pub ece_after: f64,
    /// NLL at `T = 1`.
    #[serde(default)]
    pub nll_before: f64,
    /// NLL at the fitted `T`.
    #[serde(default)]
    pub nll_after: f64,
}

/// Fewest labelled detections a temperature is fitted on.
pub const MIN_SAMPLES: usize = 50;
/// Most labelled detections collected (a bound on the collection's work).
pub const MAX_SAMPLES: usize = 1_000_000;
/// Smallest temperature a calibration file may hold: below it the softmax is
/// a hard argmax (every detection fully confident).
pub const MIN_TEMPERATURE: f32 = 0.05;
/// Largest temperature a calibration file may hold: above it every class
/// posterior is near uniform and no search succeeds.
pub const MAX_TEMPERATURE: f32 = 100.0;

/// Why no temperature was fitted, or a calibration file was refused.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// The worlds gave too few labelled detections (too few samples asked,
    /// or worlds where the camera sees no object).
    #[error("only {collected} labelled detections collected; need at least {MIN_SAMPLES}")]
    TooFew {
        /// Detections collected.
        collected: usize,
    },
    /// The file could not be read, parsed or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The `--samples` asked for is out of range.
    #[error("--samples {asked}: must be in [{MIN_SAMPLES}, {MAX_SAMPLES}]")]
    Samples {
        /// Samples asked for.
        asked: usize,
    },
    /// The file's temperature is outside [MIN_TEMPERATURE, MAX_TEMPERATURE].
    #[error(
        "{}: field `temperature`: must be in [{MIN_TEMPERATURE}, {MAX_TEMPERATURE}], found {found:e}",
        path.display()
    )]
    BadTemperature {
        /// The file.
        path: PathBuf,
        /// The value in it.
        found: f32,
    },
}

/// The committed calibration (`config/calibration.json`), compiled in.
pub const EMBEDDED: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/calibration.json"
));

/// The name the built-in calibration goes by in messages.
pub const EMBEDDED_NAME: &str = "<built-in>/config/calibration.json";

/// Variable naming a calibration file to use instead of the built-in one
/// (the CLI's `--calibration` overrides it).
pub const CALIBRATION_VAR: &str = "OBJSEARCH_CALIBRATION";

impl Calibration {
    /// Read a calibration file; `Ok(None)` if there is none.
    pub fn load(path: &Path) -> Result<Option<Calibration>, CalibrateError> {
        let c: Calibration = match files::read_json(path) {
            Ok(c) => c,
            Err(e) if e.is_not_found() => return Ok(None),
            Err(e) => return Err(e.into()),
        };
        c.checked(path).map(Some)
    }

    /// The built-in calibration: the committed `config/calibration.json`.
    pub fn embedded() -> Calibration {
        let path = Path::new(EMBEDDED_NAME);
        files::parse_json::<Calibration>(path, EMBEDDED.as_bytes())
            .map_err(CalibrateError::from)
            .and_then(|c| c.checked(path))
            .expect("the committed calibration parses and is in range")
    }

    /// `path` if given, else `$OBJSEARCH_CALIBRATION` if set and not empty
    /// (a file that must exist), else the built-in calibration. Returns it
    /// with the name of where it came from.
    pub fn from_option(path: Option<&Path>) -> Result<(Calibration, PathBuf), CalibrateError> {
        let path = match path {
            Some(p) => p.to_path_buf(),
            None => match std::env::var_os(CALIBRATION_VAR).filter(|v| !v.is_empty()) {
                Some(p) => PathBuf::from(p),
                None => return Ok((Self::embedded(), PathBuf::from(EMBEDDED_NAME))),
            },
        };
        let c: Calibration = files::read_json(&path)?;
        Ok((c.checked(&path)?, path))
    }

    fn checked(self, path: &Path) -> Result<Calibration, CalibrateError> {
        if !(MIN_TEMPERATURE..=MAX_TEMPERATURE).contains(&self.temperature) {
            return Err(CalibrateError::BadTemperature {
                path: path.to_path_buf(),
                found: self.temperature,
            });
        }
        Ok(self)
    }

    /// The file's text (what [`Calibration::save`] writes).
    pub fn to_json(&self) -> Result<String, CalibrateError> {
        Ok(files::to_json_pretty(Path::new("calibration"), self)? + "\n")
    }

    /// Write as indented JSON with a final newline, creating the directory.
    pub fn save(&self, path: &Path) -> Result<(), CalibrateError> {
        files::create_parent(path)?;
        files::write_atomic(path, files::to_json_pretty(path, self)? + "\n")?;
        Ok(())
    }
}

/// Collect, fit and report.
pub fn calibrate(
    worlds: &[World],
    sensor: &SensorConfig,
    n: usize,
    seed: u64,
) -> Result<Calibration, CalibrateError> {
    if !(MIN_SAMPLES..=MAX_SAMPLES).contains(&n) {
        return Err(CalibrateError::Samples { asked: n });
    }
    let set = collect(worlds, sensor, n, seed);
    if set.labels.len() < MIN_SAMPLES {
        return Err(CalibrateError::TooFew {
            collected: set.labels.len(),
        });
    }
    let t = fit_temperature(&set);
    Ok(Calibration {
        temperature: t as f32,
        samples: set.labels.len(),
        seed,
        ece_before: ece(&set, 1.0, 15),
        ece_after: ece(&set, t as f32, 15),
        nll_before: nll(&set, 1.0),
        nll_after: nll(&set, t),
    })
}
