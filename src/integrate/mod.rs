//! Time integration and the compression protocol.

pub mod langevin;
pub mod protocol;

pub use langevin::Langevin;
pub use protocol::{HoldResult, Phase, Protocol, ProtocolState, StepEvent};
