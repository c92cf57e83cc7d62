//! The coupler's library part: the fluid–particle exchange protocol and its transports, used by
//! the solver processes of the `coupler` binary, its tests and the exchange benchmark.
#![warn(missing_docs)]

pub mod exchange;
