//! Room kinds, drawn by a room's size and shape, and the COCO classes each
//! kind holds and how often, and the weighted draw both use.

use objsearch_core::util::rng::Rng;

/// Room kinds; each has its own object frequencies ([`class_weights`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoomKind {
    /// Toilet, sink.
    Bathroom,
    /// Bed, teddy bear.
    Bedroom,
    /// Couch, tv.
    Living,
    /// Refrigerator, cups.
    Kitchen,
    /// Laptops, keyboards.
    Office,
    /// Tv, chairs, table.
    Meeting,
    /// Long and narrow: plants, little else.
    Corridor,
    /// Books, boxes.
    Storage,
}

/// COCO class weights of a room kind: how likely an object of each class
/// is in such a room (tracked classes and distractors alike).
pub fn class_weights(kind: RoomKind) -> &'static [(&'static str, u32)] {
    match kind {
        RoomKind::Bathroom => &[
            ("toilet", 10),
            ("sink", 6),
            ("bottle", 3),
            ("potted plant", 1),
            ("cup", 1),
        ],
        RoomKind::Bedroom => &[
            ("bed", 8),
            ("teddy bear", 5),
            ("laptop", 3),
            ("tv", 2),
            ("book", 4),
            ("clock", 2),
            ("chair", 2),
            ("potted plant", 1),
            ("backpack", 2),
        ],
        RoomKind::Living => &[
            ("couch", 8),
            ("tv", 6),
            ("potted plant", 4),
            ("remote", 3),
            ("book", 3),
            ("vase", 3),
            ("clock", 2),
            ("chair", 3),
            ("laptop", 1),
            ("teddy bear", 1),
        ],
        RoomKind::Kitchen => &[
            ("refrigerator", 5),
            ("microwave", 4),
            ("oven", 3),
            ("sink", 4),
            ("cup", 5),
            ("bottle", 4),
            ("dining table", 3),
            ("chair", 3),
            ("potted plant", 1),
            ("tv", 1),
        ],
        RoomKind::Office => &[
            ("laptop", 6),
            ("keyboard", 5),
            ("mouse", 4),
            ("chair", 5),
            ("book", 3),
            ("cup", 3),
            ("tv", 2),
            ("potted plant", 2),
            ("cell phone", 2),
            ("clock", 1),
        ],
        RoomKind::Meeting => &[
            ("tv", 5),
            ("chair", 6),
            ("dining table", 3),
            ("laptop", 3),
            ("cup", 3),
            ("potted plant", 2),
            ("bottle", 2),
            ("clock", 1),
        ],
        RoomKind::Corridor => &[
            ("potted plant", 3),
            ("clock", 1),
            ("umbrella", 1),
            ("backpack", 1),
            ("chair", 1),
        ],
        RoomKind::Storage => &[
            ("book", 3),
            ("bottle", 2),
            ("backpack", 2),
            ("umbrella", 2),
            ("teddy bear", 1),
            ("vase", 1),
        ],
    }
}

/// A room kind drawn by the room's size and shape (`w × h` cells).
pub(super) fn room_kind(w: usize, h: usize, rng: &mut Rng) -> RoomKind {
    use RoomKind::*;
    let area = w * h;
    let (short, long) = (w.min(h), w.max(h));
    if short <= 4 && long >= 4 * short {
        return Corridor;
    }
    let table: &[(RoomKind, u32)] = if area <= 80 {
        &[(Bathroom, 4), (Storage, 2), (Office, 2), (Bedroom, 2)]
    } else if area <= 250 {
        &[
            (Bedroom, 3),
            (Office, 3),
            (Kitchen, 2),
            (Meeting, 1),
            (Living, 1),
        ]
    } else {
        &[(Living, 7), (Meeting, 5), (Office, 4), (Kitchen, 4)]
    };
    let k = draw(&table.iter().map(|t| t.1).collect::<Vec<_>>(), rng).unwrap_or(0);
    table[k].0
}

/// An index drawn with probability proportional to `weights` (`None` if
/// they sum to 0).
pub(super) fn draw(weights: &[u32], rng: &mut Rng) -> Option<usize> {
    let total: u64 = weights.iter().map(|&w| w as u64).sum();
    if total == 0 || total > u32::MAX as u64 {
        return None;
    }
    let mut r = rng.below(total as u32) as u64;
    for (i, &w) in weights.iter().enumerate() {
        if r < w as u64 {
            return Some(i);
        }
        r -= w as u64;
    }
    None
}
