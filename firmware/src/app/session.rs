//! The session's state machine (the module docs of `crate::app`): what the
//! host has set up so far, the episode it allows and the cached reply, with
//! the public [`Phase`] it is seen as.

use objsearch_core::searcher::{SearchConfig, Step};

/// Where the session stands (see the module docs); [`App::phase`](super::App::phase).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Phase {
    /// Some of the map, the target and the configuration are missing;
    /// an `Observation` is answered `Error(NotReady)`.
    Idle,
    /// Map, target and configuration in place: the next `Observation`
    /// starts the episode at its pose.
    Configured,
    /// An episode is running.
    Running,
    /// The episode ended (`Found` or `GaveUp`): a new `Observation` is
    /// answered `Error(Finished)`, a resent one from the cache.
    Finished,
}

/// What the host has set up towards an episode so far; each part arrives
/// on its own, in any order.
#[derive(Clone, Copy)]
pub(super) struct Setup {
    /// The searcher holds the complete, valid map of the last `MapInit`s.
    pub(super) map: bool,
    /// From `SetTarget`.
    pub(super) target: Option<u8>,
    /// From `Config`: the search configuration and the episode seed.
    pub(super) config: Option<(SearchConfig, u64)>,
}

impl Setup {
    /// Nothing set up (at boot and after `Hello`).
    pub(super) const NONE: Setup = Setup {
        map: false,
        target: None,
        config: None,
    };

    /// The session this setup allows before any observation: `Configured`
    /// once it is complete, else `Idle`.
    pub(super) fn session(self) -> Session {
        match self {
            Setup {
                map: true,
                target: Some(target),
                config: Some((config, seed)),
            } => Session::Configured(Episode {
                config: SearchConfig { target, ..config },
                seed,
            }),
            _ => Session::Idle(self),
        }
    }
}

/// A complete setup: what an episode starts from.
#[derive(Clone, Copy)]
pub(super) struct Episode {
    /// The configuration from `Config`, with the target from `SetTarget`.
    pub(super) config: SearchConfig,
    pub(super) seed: u64,
}

/// The step that answered the last fused observation, under its `seq`, for
/// resends (kept as a `Step`: 8 bytes, where an `McuMsg` takes the size of
/// its `Stats` variant).
#[derive(Clone, Copy)]
pub(super) struct Cached {
    pub(super) seq: u16,
    pub(super) step: Step,
}

/// The session state behind [`Phase`], with the data each phase has.
#[derive(Clone, Copy)]
pub(super) enum Session {
    /// Setting up.
    Idle(Setup),
    /// Waiting for the first observation.
    Configured(Episode),
    /// Started by an observation; `last` is `None` until one is answered
    /// (the first may fail after the searcher's reset).
    Running {
        episode: Episode,
        last: Option<Cached>,
    },
    /// Ended with `last`.
    Finished { episode: Episode, last: Cached },
}

impl Session {
    /// The setup this session was built from.
    pub(super) fn setup(&self) -> Setup {
        match *self {
            Session::Idle(s) => s,
            Session::Configured(e)
            | Session::Running { episode: e, .. }
            | Session::Finished { episode: e, .. } => Setup {
                map: true,
                target: Some(e.config.target),
                config: Some((e.config, e.seed)),
            },
        }
    }

    /// The episode's parameters, once the setup is complete.
    pub(super) fn episode(&self) -> Option<Episode> {
        match *self {
            Session::Idle(_) => None,
            Session::Configured(e)
            | Session::Running { episode: e, .. }
            | Session::Finished { episode: e, .. } => Some(e),
        }
    }

    /// The cached reply, in an episode.
    pub(super) fn last(&self) -> Option<Cached> {
        match *self {
            Session::Running { last, .. } => last,
            Session::Finished { last, .. } => Some(last),
            Session::Idle(_) | Session::Configured(_) => None,
        }
    }
}
