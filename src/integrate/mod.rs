//! Time integration and the compression protocol.

pub mod langevin;
pub mod protocol;
pub mod step_size;

pub use langevin::Langevin;
pub use protocol::{HoldResult, Phase, Protocol, ProtocolState, StepEvent};
pub use step_size::{SimClock, StepSize};
