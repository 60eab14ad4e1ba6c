//! Learning: the Adam optimiser, fixed-capacity replay and rollout buffers and the agents that train a
//! [`Model`](crate::model::Model) on an [`Environment`](crate::env::Environment): DQN (off-policy) and the
//! policy-gradient family REINFORCE, A2C and PPO (on-policy, sharing `policy_agent` and `pg_loss`).

pub mod a2c;
pub mod adam;
pub mod c51;
pub mod categorical;
pub mod dqn;
pub mod gaussian;
pub mod head;
pub mod off_policy;
pub mod on_policy;
pub mod pg_loss;
pub mod policy_agent;
pub mod ppo;
pub mod prioritized;
pub mod reinforce;
pub mod replay;
pub mod returns;
pub mod rollout;
pub mod sampler;
pub mod state;
pub mod sum_tree;
pub mod value_support;
