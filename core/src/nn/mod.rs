//! The BBDPS Q-network (Sec. III-C c): its fixed architecture ([`arch`]),
//! the int8 weights file ([`format`]), the int8 inference engine
//! ([`engine`]) and its multiply-accumulate kernels ([`kernels`]).
//!
//! [`QNetwork`] is the interface BBDPS needs from a network: the int8 engine
//! implements it on the MCU and the host, and the simulator's float
//! reference implements it for training and `quant-check`.

pub mod arch;
pub mod engine;
pub mod format;
pub mod kernels;

pub use arch::*;
pub use engine::{EngineError, Int8Net, Int8Q};

/// A Q-network for BBDPS: maps the tensor `T_t` (`channels()` planes of
/// `width × height` bytes, see the policy layer's `tensor::write_tensor_u8`) to a dense
/// Q-map over the grid's cells.
pub trait QNetwork {
    /// Why a forward pass failed.
    type Error;
    /// Input planes the network reads (4 or 5).
    fn channels(&self) -> usize;
    /// Fill `q[..width * height]` from `input`.
    fn q_map(
        &mut self,
        input: &[u8],
        width: u16,
        height: u16,
        q: &mut [f32],
    ) -> Result<(), Self::Error>;
    /// Fill `q[cell]` for every cell in `cells` (other entries of `q` are
    /// unspecified afterwards). BBDPS only reads Q at the selectable
    /// centroids, so a network may skip the rest; the default computes the
    /// dense map.
    fn q_cells(
        &mut self,
        input: &[u8],
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), Self::Error> {
        let _ = cells;
        self.q_map(input, width, height, q)
    }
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
    fn q_map(&mut self, _: &[u8], _: u16, _: u16, _: &mut [f32]) -> Result<(), ()> {
        Err(())
    }
}
