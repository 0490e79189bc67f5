//! The perception layer (Sec. III-A, III-B a): temperature-scaled softmax
//! ([`calibration`]), folding the detector's COCO labels into the tracked
//! classes ([`classes`]), pinhole back-projection ([`camera`]), the candidate
//! cells visible from a pose ([`visibility`]) and one camera frame's update
//! of the belief ([`observation`]).
//!
//! Depends on [`crate::map`] and [`crate::belief`].

pub mod calibration;
pub mod camera;
pub mod classes;
pub mod observation;
pub mod visibility;
