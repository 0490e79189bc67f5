//! The networks behind the host's BBDPS: the float reference network, the
//! host int8 network, and the weights store that names, loads and embeds them.

pub mod qnet;
pub mod store;
