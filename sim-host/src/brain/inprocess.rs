//! A board's firmware application linked into this process ([`InProcess`])
//! behind a simulated serial link, optionally with byte faults.

use crate::brain::faults::corrupt;
use crate::brain::{Board, BrainError, Faults, Wire, DEFAULT_ATTEMPTS};
use objsearch_core::util::rng::Rng;
use objsearch_core::wire::Stats;
use std::collections::VecDeque;

/// A board's firmware server as [`InProcess`] drives it, whatever its
/// capacity: bytes in, reply frames out.
pub(super) trait LinkedFirmware {
    fn push(&mut self, byte: u8) -> Option<&[u8]>;
    fn stats(&self) -> Stats;
}

impl<
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
        const S: usize,
        const MB: usize,
    > LinkedFirmware
    for objsearch_firmware::server::Server<objsearch_firmware::app::App<N, W, C, M, S, MB>>
{
    fn push(&mut self, byte: u8) -> Option<&[u8]> {
        objsearch_firmware::server::Server::push(self, byte)
    }
    fn stats(&self) -> Stats {
        *self.app.stats()
    }
}

/// A board's firmware server on the heap (the m7's is about 1 MiB), with
/// its embedded weights loaded.
pub(super) fn linked_firmware<
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
    const S: usize,
    const MB: usize,
>() -> Result<Box<dyn LinkedFirmware>, BrainError> {
    use objsearch_firmware::{app::App, server::Server, BlobStatus, Platform};
    let mut server: Box<Server<App<N, W, C, M, S, MB>>> =
        Box::new(Server::new(App::new(Platform::NONE)));
    for s in server
        .app
        .load_weights(&objsearch_firmware::blobs::WEIGHTS)
        .iter()
        .flatten()
    {
        if let BlobStatus::Invalid(e) = s {
            return Err(BrainError::Weights(*e));
        }
    }
    Ok(server)
}

/// The firmware application of a [`Board`] linked into this process, behind
/// a simulated serial link: every byte the host sends is fed to the
/// firmware's server (`objsearch_firmware::boards::<board>::Server`) at
/// once, and its replies queue up for the host to read. Synchronous, so a
/// timeout is simply an empty queue.
pub struct InProcess {
    server: Box<dyn LinkedFirmware>,
    rx: VecDeque<u8>,
    faults: Option<(Faults, Rng)>,
    /// Bytes dropped or flipped so far.
    pub faulted: u64,
}

impl InProcess {
    /// The f405's firmware with its embedded weights.
    pub fn new(faults: Option<Faults>) -> Result<Self, BrainError> {
        Self::on(Board::F405, faults)
    }

    /// `board`'s firmware with its embedded weights.
    pub fn on(board: Board, faults: Option<Faults>) -> Result<Self, BrainError> {
        let server = board.linked()?;
        Ok(Self {
            server,
            rx: VecDeque::new(),
            faults: faults.map(|f| {
                (
                    f,
                    Rng::with_stream(f.seed, objsearch_core::util::streams::LINK_FAULTS),
                )
            }),
            faulted: 0,
        })
    }

    /// The firmware's measurements (zero clocks on the host).
    pub fn stats(&self) -> Stats {
        self.server.stats()
    }
}

impl Wire for InProcess {
    fn send(&mut self, bytes: &[u8]) -> Result<(), BrainError> {
        let mut tx = Vec::with_capacity(bytes.len());
        match &mut self.faults {
            Some((f, rng)) => corrupt(bytes, f, rng, &mut tx, &mut self.faulted),
            None => tx.extend_from_slice(bytes),
        }
        let mut replies = Vec::new();
        for b in tx {
            if let Some(frame) = self.server.push(b) {
                replies.extend_from_slice(frame);
            }
        }
        match &mut self.faults {
            Some((f, rng)) => {
                let mut out = Vec::with_capacity(replies.len());
                corrupt(&replies, f, rng, &mut out, &mut self.faulted);
                self.rx.extend(out);
            }
            None => self.rx.extend(replies),
        }
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8]) -> Result<usize, BrainError> {
        let n = buf.len().min(self.rx.len());
        for b in buf.iter_mut().take(n) {
            // n ≤ rx.len()
            *b = self.rx.pop_front().unwrap_or(0);
        }
        Ok(n)
    }

    fn discard(&mut self) {
        self.rx.clear();
    }

    fn attempts(&self) -> u32 {
        self.faults
            .as_ref()
            .map_or(DEFAULT_ATTEMPTS, |(f, _)| f.attempts())
    }
}
