//! The BBDPS Q-network (Sec. III-C c): its fixed architecture ([`arch`]),
//! the int8 weights file ([`format`]), the int8 inference engine
//! ([`engine`]) and its multiply-accumulate kernels ([`kernels`]). Inside
//! the engine: its layers as it runs them (`layers`), which outputs a
//! decision needs (`demand`), and the plain reference pass that defines
//! the integers it computes (`reference`, [`Int8Net::forward_reference`]).
//!
//! [`QNetwork`] is the interface BBDPS needs from a network: the int8 engine
//! implements it on the MCU and the host, and the simulator's float
//! reference implements it for training and `quant-check`.

pub mod arch;
mod demand;
pub mod engine;
pub mod format;
pub mod kernels;
mod layers;
mod reference;

pub use arch::*;
pub use engine::{EngineError, InputRows, Int8Net, Int8Q, Planes};

/// A Q-network for BBDPS: maps the tensor `T_t` (`channels()` channels
/// over a `width × height` grid, see the policy layer's
/// `tensor::TensorRows`) to Q values at the cells BBDPS asks for (the
/// selectable centroids).
///
/// The input is given as rows ([`InputRows`]), so that a network that
/// streams it (the int8 engine, [`Int8Net::forward_rows`]) never needs the
/// whole `C × N`-byte tensor in memory; one that wants it whole reads every
/// row ([`read_planes`]).
pub trait QNetwork {
    /// Why a forward pass failed.
    type Error;
    /// Input channels the network reads (4 or 5).
    fn channels(&self) -> usize;
    /// Fill `q[i]` with the Q value at `cells[i]` for every `i`.
    fn q_cells(
        &mut self,
        input: &dyn InputRows,
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), Self::Error>;
}

/// Read every row of `input` into `out` as channel-major planes (`channels`
/// planes of `width × height` bytes), the layout of
/// [`Int8Net::forward`]. `row` is a caller buffer of `width · channels`
/// bytes. Returns `false` (writing nothing) if a buffer is too short.
pub fn read_planes(
    input: &dyn InputRows,
    width: usize,
    height: usize,
    channels: usize,
    row: &mut [i8],
    out: &mut [u8],
) -> bool {
    let n = width * height;
    if row.len() < width * channels || out.len() < channels * n || channels == 0 {
        return false;
    }
    for y in 0..height {
        input.row(y, &mut row[..width * channels]);
        for (x, px) in row.chunks_exact(channels).enumerate().take(width) {
            for (ch, &b) in px.iter().enumerate() {
                out[ch * n + y * width + x] = b as u8;
            }
        }
    }
    true
}

/// A [`QNetwork`] that always fails: for builds without a trained network.
/// BBDPS with it falls back to the nearest admissible centroid.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoNetwork;

impl QNetwork for NoNetwork {
    type Error = ();
    fn channels(&self) -> usize {
        4
    }
    fn q_cells(
        &mut self,
        _: &dyn InputRows,
        _: u16,
        _: u16,
        _: &[u16],
        _: &mut [f32],
    ) -> Result<(), ()> {
        Err(())
    }
}
