//! BBDPS's DQN training (Sec. III-C d, IV-C): the replay buffer, the
//! training loop, int8 quantisation, and export into a weights store.

pub mod buffer;
pub mod export;
pub mod quant;
pub mod train;
