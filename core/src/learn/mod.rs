//! Learning: the Adam optimiser, fixed-capacity replay buffers and the agents that train a
//! [`Model`](crate::model::Model) on an [`Environment`](crate::env::Environment).

pub mod adam;
pub mod dqn;
pub mod replay;
