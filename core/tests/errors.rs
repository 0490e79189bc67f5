//! Every public error type of the core implements `Display` and
//! `core::error::Error`, and says what went wrong in words.

use core::error::Error;
use objsearch_core::belief::fusion::FusionError;
use objsearch_core::map::cluster::ClusterError;
use objsearch_core::nn::format::{Mismatch, WeightsError};
use objsearch_core::nn::EngineError;
use objsearch_core::perception::calibration::CalibrationError;
use objsearch_core::perception::camera::ProjectionError;
use objsearch_core::perception::classes::ClassMapError;
use objsearch_core::policy::tensor::TensorError;
use objsearch_core::wire::{ErrorCode, FrameError};
use objsearch_core::{BeliefError, DropReason, GridError, SearchError, UpdateError};

fn words(e: &dyn Error) -> String {
    let s = e.to_string();
    assert!(s.len() > 8 && s.contains(' '), "{s:?} is not a sentence");
    s
}

#[test]
fn every_error_has_a_message() {
    let all: Vec<Box<dyn Error>> = vec![
        Box::new(GridError::TooLarge {
            cells: 36_036,
            capacity: 4096,
        }),
        Box::new(GridError::BadOrigin),
        Box::new(BeliefError::Fusion(FusionError::InvalidEvidence)),
        Box::new(ClusterError::NoFreeCells),
        Box::new(UpdateError::PoseNotFree),
        Box::new(SearchError::Update(UpdateError::BadPose)),
        Box::new(SearchError::TargetNotTracked),
        Box::new(WeightsError::BadCrc),
        Box::new(Mismatch::World),
        Box::new(EngineError::ScratchTooSmall),
        Box::new(CalibrationError::BadTemperature),
        Box::new(ProjectionError::BadDepth),
        Box::new(ClassMapError::Duplicate(62)),
        Box::new(TensorError::BadChannels),
        Box::new(FrameError::BadCrc),
        Box::new(ErrorCode::BadMap),
        Box::new(DropReason::OffMap),
    ];
    for e in &all {
        words(e.as_ref());
    }
    // Sizes and causes are in the message, not only in the variant name.
    let big = words(&GridError::TooLarge {
        cells: 36_036,
        capacity: 4096,
    });
    assert!(big.contains("36036") && big.contains("4096"), "{big}");
    let nested = words(&SearchError::Update(UpdateError::PoseNotFree));
    assert!(nested.contains("not in a free cell"), "{nested}");
}
