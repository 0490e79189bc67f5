//! Every PCG32 stream id of the project, in one registry ([`ALL`]).
//!
//! A [`crate::util::rng::Rng`] is a (seed, stream) pair; two generators on
//! the same seed must not share a stream, or their draws repeat each other
//! (an episode's sensor noise equal to its start draw, say). Each consumer
//! of randomness, in the core, the simulator, training or the Python
//! package, takes its stream from here, and a test checks that no two
//! overlap. A stream that is a base plus an index (one per episode, per
//! attempt) reserves `span` ids from its base.
//!
//! The values are history: changing one changes every result drawn from
//! it (the committed evaluation tables, the trained networks' data), so a
//! new consumer gets a new id, never an old one.

/// One stream: who draws from it, its first id and how many ids it
/// reserves (1 for a fixed stream; base + index streams reserve their
/// index range).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stream {
    /// The consumer (module path and what it draws).
    pub name: &'static str,
    /// The first id.
    pub id: u64,
    /// Ids reserved from `id` on.
    pub span: u64,
}

/// The searcher's RNG ([`crate::util::rng::Rng::new`]: ε-greedy, RWS).
pub const SEARCHER: u64 = 0x5851_f42d_4c95_7f2d;
/// The float network's initial weights (sim-host `net::qnet`).
pub const NET_INIT: u64 = 0x1e77;
/// Labelled detections for temperature calibration (sim-host `world::calibrate`).
pub const CALIBRATION: u64 = 0xca1b;
/// The protocol's start poses (sim-host `eval`).
pub const EVAL_STARTS: u64 = 0x57a7;
/// An episode's sensor noise (sim-host `episode`).
pub const SENSOR: u64 = 0x5e50;
/// A training episode's target and start (sim-host `episode::env`).
pub const TRAINING_START: u64 = 0x5ea7;
/// Link faults of the in-process firmware link (sim-host `brain`).
pub const LINK_FAULTS: u64 = 0xfa17;
/// Object placement on ROS maps (sim-host `maps`).
pub const OBJECT_PLACEMENT: u64 = 0x0b1e;
/// A start for a named target class (Python package).
pub const NAMED_TARGET_START: u64 = 0x7a76;
/// Replay-buffer sampling from a (resumed) run's first episode, base +
/// episode (sim-host `learn::train`). It was `0x7a1e ^ episode`, which
/// for runs past 1 000 episodes reached the ids of the fixed streams.
pub const REPLAY_SAMPLE: u64 = 0x7a1e_0000;
/// ε-exploration during training (sim-host `learn::train`).
pub const EXPLORE: u64 = 0xe9_5100;
/// Per training episode, base + episode (sim-host `learn::train`).
pub const TRAINING_EPISODE: u64 = 0x5eed_0000;
/// Per training episode's world, base + episode (sim-host `learn::train`).
pub const TRAINING_WORLD: u64 = 0x3041_0000;
/// Per calibration episode of int8 export, base + episode (sim-host `learn`).
pub const EXPORT_CALIBRATION: u64 = 0xca1_0000;
/// Per generator attempt of a floor plan, base + attempt (sim-host `maps::generate`).
pub const FLOOR_PLAN: u64 = 0x6e_f100_0000;
/// Indices a base + index stream may number (episodes, attempts).
pub const INDEX_SPAN: u64 = 1 << 16;

/// The registry: every stream above, and how many ids it reserves.
///
/// Not listed, by design: the evaluation's per-episode seed
/// (sim-host `eval::episode_seed`) draws on stream = episode index from
/// the seed `eval seed ^ (world << 32)`, a seed no other consumer uses; it
/// is a derivation of a seed, not a stream of its own.
pub const ALL: [Stream; 15] = [
    fixed("core searcher", SEARCHER),
    fixed("net::qnet initial weights", NET_INIT),
    fixed("world::calibrate detections", CALIBRATION),
    fixed("eval start poses", EVAL_STARTS),
    fixed("episode sensor noise", SENSOR),
    fixed("episode::env training start", TRAINING_START),
    fixed("brain link faults", LINK_FAULTS),
    fixed("maps object placement", OBJECT_PLACEMENT),
    fixed("python named-target start", NAMED_TARGET_START),
    indexed("learn::train replay sampling", REPLAY_SAMPLE),
    fixed("learn::train exploration", EXPLORE),
    indexed("learn::train episodes", TRAINING_EPISODE),
    indexed("learn::train episode worlds", TRAINING_WORLD),
    indexed("learn export calibration episodes", EXPORT_CALIBRATION),
    indexed("maps::generate attempts", FLOOR_PLAN),
];

const fn fixed(name: &'static str, id: u64) -> Stream {
    Stream { name, id, span: 1 }
}

const fn indexed(name: &'static str, id: u64) -> Stream {
    Stream {
        name,
        id,
        span: INDEX_SPAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_two_streams_overlap() {
        for (i, a) in ALL.iter().enumerate() {
            assert!(a.span >= 1, "{}", a.name);
            for b in &ALL[i + 1..] {
                let apart = a.id + a.span <= b.id || b.id + b.span <= a.id;
                assert!(
                    apart,
                    "{} ({:#x}) overlaps {} ({:#x})",
                    a.name, a.id, b.name, b.id
                );
                assert_ne!(a.name, b.name);
            }
        }
    }

    #[test]
    fn the_searcher_rng_is_the_registered_stream() {
        use crate::util::rng::Rng;
        let mut a = Rng::new(7);
        let mut b = Rng::with_stream(7, SEARCHER);
        assert_eq!(a.next_u32(), b.next_u32());
    }
}
