//! The four policies of Sec. IV-B side by side, selected by the `Config`
//! message's method code without moving any large buffer.
//!
//! The simulator uses `objsearch_core::policy::AnyPolicy`, an enum; swapping
//! its variant on the MCU would build a 19 KiB `Bbdps` temporary on the stack.
//! `Policies` keeps one of each and dispatches on [`Policies::method`], so a
//! method switch is a byte write. The decisions are the same as `AnyPolicy`'s
//! (the HIL parity test in `tests/tests/hil.rs` checks it).

use crate::capacity::K;
use objsearch_core::nn::{EngineError, InputRows, Int8Net};
use objsearch_core::policy::{Bbdps, Bbums, Choice, Context, Method, Pcss, Policy, QNetwork, Rws};
use objsearch_core::util::rng::Rng;

/// Why the firmware's network could not run.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum NetError {
    /// No validated weights are selected.
    NoNetwork,
    /// The engine refused its buffers.
    Engine(EngineError),
}

impl core::fmt::Display for NetError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            NetError::NoNetwork => f.write_str("BBDPS has no validated weights selected"),
            NetError::Engine(e) => write!(f, "the int8 engine refused its buffers: {e}"),
        }
    }
}

impl core::error::Error for NetError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            NetError::NoNetwork => None,
            NetError::Engine(e) => Some(e),
        }
    }
}

/// The int8 BBDPS network with its own scratch of `S` bytes (the board's
/// `capacity::*::SCRATCH`, sized for the 5-channel variant on its largest
/// square grid) and `M` Q accumulators (one per cluster), timed with the
/// platform clock.
pub struct FwNet<const M: usize, const S: usize> {
    /// The selected network (`None`: BBDPS is refused at `Config`).
    pub net: Option<Int8Net<'static>>,
    scratch: [i8; S],
    acc: [i32; M],
    now: fn() -> u64,
    /// Clock ticks of the last forward pass.
    pub last_ticks: u64,
}

impl<const M: usize, const S: usize> FwNet<M, S> {
    /// An empty network slot.
    pub const fn new(now: fn() -> u64) -> Self {
        Self {
            net: None,
            scratch: [0; S],
            acc: [0; M],
            now,
            last_ticks: 0,
        }
    }
}

impl<const M: usize, const S: usize> QNetwork for FwNet<M, S> {
    type Error = NetError;
    fn channels(&self) -> usize {
        self.net.map_or(4, |n| n.variant().channels())
    }
    fn q_cells(
        &mut self,
        input: &dyn InputRows,
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), NetError> {
        let net = self.net.ok_or(NetError::NoNetwork)?;
        if cells.len() > M {
            return Err(NetError::Engine(EngineError::BadBuffer));
        }
        let t0 = (self.now)();
        let (w, h) = (width as usize, height as usize);
        let acc = &mut self.acc[..cells.len()];
        let r = net.forward_rows(input, w, h, &mut self.scratch, cells, acc);
        let s = net.q_scale();
        for (v, &a) in q.iter_mut().zip(acc.iter()) {
            *v = a as f32 * s;
        }
        self.last_ticks = (self.now)().wrapping_sub(t0);
        r.map_err(NetError::Engine)
    }
}

/// One of each policy; [`Policies::method`] picks the one that decides.
/// Sized by the board: `M` clusters, `S` bytes of DQN scratch.
pub struct Policies<const M: usize, const S: usize> {
    /// The active method.
    pub method: Method,
    /// BBUMS (its default weights, Sec. IV-B c).
    pub bbums: Bbums<M>,
    /// BBDPS with the firmware's int8 network.
    pub bbdps: Bbdps<FwNet<M, S>, M>,
}

impl<const M: usize, const S: usize> Policies<M, S> {
    /// PCSS active; BBDPS over `net`.
    pub const fn new(net: FwNet<M, S>) -> Self {
        Self {
            method: Method::Pcss,
            bbums: Bbums::DEFAULT,
            bbdps: Bbdps::new(net),
        }
    }
}

impl<const M: usize, const S: usize> Policy<K> for Policies<M, S> {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        match self.method {
            Method::Rws => Rws.choose(ctx, rng),
            Method::Pcss => Pcss.choose(ctx, rng),
            Method::Bbums => self.bbums.choose(ctx, rng),
            Method::Bbdps => self.bbdps.choose(ctx, rng),
        }
    }

    fn uses_goals(&self) -> bool {
        // RWS returns primitives (as `Rws::uses_goals` says); the rest goals.
        self.method != Method::Rws
    }

    fn reads_robot_field(&self) -> bool {
        self.method == Method::Bbdps
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use objsearch_core::nn::Planes;
    use std::string::ToString;

    #[test]
    fn without_weights_the_network_refuses_with_a_readable_error() {
        let mut net = FwNet::<4, 64>::new(|| 0);
        let mut q = [0.0f32; 16];
        let input = Planes::new(&[0; 64], 4, 4, 4).unwrap();
        let r = net.q_cells(&input, 4, 4, &[0, 1], &mut q);
        assert_eq!(r, Err(NetError::NoNetwork));
        let e: &dyn core::error::Error = &NetError::NoNetwork;
        assert_eq!(e.to_string(), "BBDPS has no validated weights selected");
        let e = NetError::Engine(EngineError::BadBuffer);
        let engine = EngineError::BadBuffer.to_string();
        assert_eq!(
            e.to_string(),
            std::format!("the int8 engine refused its buffers: {engine}")
        );
        let source = core::error::Error::source(&e).map(|s| s.to_string());
        assert_eq!(source, Some(engine));
    }
}
