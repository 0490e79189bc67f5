//! BBDPS's DQN training (Sec. III-C d, IV-C): the replay buffer, the
//! training loop, and int8 quantisation and export.

pub mod buffer;
pub mod quant;
pub mod train;
