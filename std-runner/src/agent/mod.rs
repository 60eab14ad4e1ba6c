//! The algorithm axis: an object-safe [`Agent`] every learning algorithm implements (DQN today; REINFORCE,
//! A2C, PPO and C51 next), the [`Algo`] enum that names them, and [`build`], the one place where run-time sizes
//! meet the core's const generics.
//!
//! ```text
//! AgentSpec (algo + model + sizes) ──build──► dispatch (qubits → D = 2^n, precision → T)
//!                                              └─► algorithm file (dqn.rs) ──► Box<dyn Agent>
//! ```
//!
//! To add an algorithm: write `agent/<algo>.rs` (a struct over the core's algorithm implementing [`Agent`],
//! and a `boxed` constructor), add its variant to [`Algo`] and its hyperparameters to [`AlgoSpec`] in
//! `algo.rs`, and one match arm in `dispatch.rs`'s `with_model`. Config and CLI pick it up through `Algo`.

mod algo;
mod dispatch;
pub mod dqn;
mod interface;
mod model_ops;
mod spec;
mod stack;

pub use algo::{Algo, AlgoSpec};
pub use dispatch::build;
pub use interface::{run_episode, Agent, AlgoState, AlgoStats, Mode, Transition};
pub use spec::AgentSpec;
pub use stack::{with_agent_stack, AGENT_STACK};
