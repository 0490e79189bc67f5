//! The detector's label set and its folding into the `K` tracked classes.
//!
//! The detector (YOLO in the paper, Sec. III-A) scores the 80 MS COCO classes.
//! The belief tracks only `K` of them plus background (Sec. III-B). A
//! [`ClassMap`] names the COCO id of each tracked class.
//!
//! **Rule for untracked mass.** The probability that a detection is one of the
//! `80 - K` untracked classes is *not* renormalised over the tracked classes:
//! a box that is 90% "chair" must not become strong evidence for whichever
//! tracked class holds the remaining 10%. Instead that mass is evidence that the
//! cell holds none of the tracked classes, so it is added to background in
//! [`crate::belief::evidence::Evidence::from_detection`]:
//! `o_k = p_k K/(K+1)`, `o_bg = 1/(K+1) + p_untracked K/(K+1)`.
//! When every class is tracked this is exactly the paper's eq. (obs_from_det).

/// Number of MS COCO detection classes.
pub const NUM_COCO: usize = 80;

/// COCO ids of the classes the paper searches for (Sec. IV-C), by name:
/// the detector's output index of each ([`COCO_CLASSES`]).
pub mod coco {
    /// couch
    pub const COUCH: u8 = 57;
    /// potted plant
    pub const POTTED_PLANT: u8 = 58;
    /// toilet
    pub const TOILET: u8 = 61;
    /// tv
    pub const TV: u8 = 62;
    /// laptop
    pub const LAPTOP: u8 = 63;
    /// teddy bear
    pub const TEDDY_BEAR: u8 = 77;
    /// The paper's training targets in the office (Sec. IV-C), the default
    /// training targets of maps that name none.
    pub const TRAINING_TARGETS: [u8; 3] = [POTTED_PLANT, LAPTOP, TEDDY_BEAR];
    /// The office's evaluation target, the default target of a search.
    pub const EVAL_TARGET: u8 = TV;
}

/// The 80 MS COCO class names, in the detector's output order.
pub const COCO_CLASSES: [&str; NUM_COCO] = [
    "person",
    "bicycle",
    "car",
    "motorcycle",
    "airplane",
    "bus",
    "train",
    "truck",
    "boat",
    "traffic light",
    "fire hydrant",
    "stop sign",
    "parking meter",
    "bench",
    "bird",
    "cat",
    "dog",
    "horse",
    "sheep",
    "cow",
    "elephant",
    "bear",
    "zebra",
    "giraffe",
    "backpack",
    "umbrella",
    "handbag",
    "tie",
    "suitcase",
    "frisbee",
    "skis",
    "snowboard",
    "sports ball",
    "kite",
    "baseball bat",
    "baseball glove",
    "skateboard",
    "surfboard",
    "tennis racket",
    "bottle",
    "wine glass",
    "cup",
    "fork",
    "knife",
    "spoon",
    "bowl",
    "banana",
    "apple",
    "sandwich",
    "orange",
    "broccoli",
    "carrot",
    "hot dog",
    "pizza",
    "donut",
    "cake",
    "chair",
    "couch",
    "potted plant",
    "bed",
    "dining table",
    "toilet",
    "tv",
    "laptop",
    "mouse",
    "remote",
    "keyboard",
    "cell phone",
    "microwave",
    "oven",
    "toaster",
    "sink",
    "refrigerator",
    "book",
    "clock",
    "vase",
    "scissors",
    "teddy bear",
    "hair drier",
    "toothbrush",
];

/// COCO id of a class name (exact, lowercase), or `None`.
pub fn coco_id(name: &str) -> Option<u8> {
    COCO_CLASSES
        .iter()
        .position(|&n| n == name)
        .map(|i| i as u8)
}

/// Why a class map could not be built.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ClassMapError {
    /// A COCO id is 80 or more.
    BadId(u8),
    /// The same COCO id is tracked twice.
    Duplicate(u8),
}

impl core::fmt::Display for ClassMapError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ClassMapError::BadId(id) => write!(f, "COCO id {id} is not one of the 80 classes"),
            ClassMapError::Duplicate(id) => write!(f, "COCO id {id} is tracked twice"),
        }
    }
}

impl core::error::Error for ClassMapError {}

/// The `K` tracked classes, as COCO ids. Tracked index `k` is `tracked()[k]`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ClassMap<const K: usize> {
    tracked: [u8; K],
}

impl<const K: usize> ClassMap<K> {
    /// Track these COCO ids, in this order.
    pub const fn new(tracked: [u8; K]) -> Result<Self, ClassMapError> {
        // Index loops: this is a `const fn` (firmware statics use it).
        let mut i = 0;
        while i < K {
            let id = tracked[i];
            if id as usize >= NUM_COCO {
                return Err(ClassMapError::BadId(id));
            }
            let mut j = 0;
            while j < i {
                if tracked[j] == id {
                    return Err(ClassMapError::Duplicate(id));
                }
                j += 1;
            }
            i += 1;
        }
        Ok(Self { tracked })
    }

    /// The tracked COCO ids.
    pub fn tracked(&self) -> &[u8; K] {
        &self.tracked
    }

    /// Tracked index of a COCO id, if tracked.
    pub fn tracked_index(&self, coco: u8) -> Option<usize> {
        self.tracked.iter().position(|&t| t == coco)
    }

    /// Fold an 80-class distribution into `(p_tracked, p_untracked)`, where
    /// `p_tracked[k] = p[tracked[k]]` and `p_untracked = 1 - Σ p_tracked`
    /// (clamped to `[0, 1]`).
    pub fn fold(&self, p: &[f32; NUM_COCO]) -> ([f32; K], f32) {
        let mut out = [0.0f32; K];
        let mut tracked_sum = 0.0f32;
        for (o, &id) in out.iter_mut().zip(&self.tracked) {
            *o = p[id as usize];
            tracked_sum += *o;
        }
        let untracked = (1.0 - tracked_sum).clamp(0.0, 1.0);
        (out, untracked)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_ids() {
        assert_eq!(coco_id("tv"), Some(62));
        for (name, id) in [
            ("couch", coco::COUCH),
            ("potted plant", coco::POTTED_PLANT),
            ("toilet", coco::TOILET),
            ("tv", coco::TV),
            ("laptop", coco::LAPTOP),
            ("teddy bear", coco::TEDDY_BEAR),
        ] {
            assert_eq!(coco_id(name), Some(id), "{name}");
        }
        assert_eq!(coco_id("laptop"), Some(63));
        assert_eq!(coco_id("potted plant"), Some(58));
        assert_eq!(coco_id("teddy bear"), Some(77));
        assert_eq!(coco_id("nothing"), None);
    }

    #[test]
    fn fold_keeps_untracked_mass_apart() {
        let m = ClassMap::new([62, 63]).unwrap();
        let mut p = [0.0f32; NUM_COCO];
        p[56] = 0.9; // chair, untracked
        p[62] = 0.05;
        p[63] = 0.05;
        let (t, u) = m.fold(&p);
        assert_eq!(t, [0.05, 0.05]);
        assert!((u - 0.9).abs() < 1e-6);
        assert_eq!(ClassMap::new([62, 62]), Err(ClassMapError::Duplicate(62)));
        assert_eq!(ClassMap::new([80]), Err(ClassMapError::BadId(80)));
    }
}
