//! Pictures of episodes: PNG renders, GIF/APNG replays, captions and labels,
//! and MCAP recordings.

pub mod animation;
pub mod encode;
pub mod record;
pub mod render;
pub mod text;
