//! The algorithm axis: an object-safe [`Agent`] every learning algorithm implements (DQN, REINFORCE,
//! A2C, PPO and C51), the [`Algo`] registry that names them, and [`build`], where run-time sizes
//! meet the core's const generics.
//!
//! ```text
//! AgentSpec (algo + model + sizes) ──build──► model registry: ModelSpec::build (qubits → D = 2^n, precision → T)
//!                                              └─► AlgoVisitor (dispatch.rs) ──► AlgoSpec::boxed ──► Box<dyn Agent>
//! ```
//!
//! To add an algorithm: write `agent/<algo>.rs` ([`AlgoFamily`] on its hyperparameter type, and a struct over
//! the core's algorithm implementing [`Agent`]), add one line to the table below, and its
//! hyperparameter section to `TrainConfig`. Config, CLI and sweeps pick it up through [`Algo`].

mod a2c;
mod algo;
pub mod c51;
mod dispatch;
pub mod dqn;
mod flags;
mod interface;
mod policy;
mod ppo;
mod reinforce;
mod spec;
mod stack;

pub use algo::AlgoFamily;
pub use flags::AlgoFlags;

// The registry's table: `Variant(HyperparameterType) = "name"`, in the order help texts list them. It
// generates `Algo` and `AlgoSpec` here (see `algo.rs`).
algo::algos! {
    /// Deep Q-learning with a replay buffer and a target network (Mnih et al. 2015; the TFQ tutorial's loop).
    Dqn(decohere_core::DqnConfig) = "dqn",
    /// REINFORCE over batches of whole episodes (Williams 1992; the TFQ softmax-PQC tutorial, seed 002).
    Reinforce(decohere_core::ReinforceConfig) = "reinforce",
    /// Advantage actor-critic with Monte-Carlo returns (seed 002).
    A2c(decohere_core::A2cConfig) = "a2c",
    /// Proximal policy optimisation, clipped surrogate with GAE (Schulman et al. 2017; seeds 000, 002, 004).
    Ppo(decohere_core::PpoConfig) = "ppo",
    /// Categorical (distributional) DQN, 51 atoms (Bellemare et al. 2017; TF-Agents, seed 001).
    C51(decohere_core::C51Config) = "c51",
}
pub use dispatch::build;
pub use interface::{run_episode, Agent, AlgoState, AlgoStats, Mode, Transition};
pub use spec::AgentSpec;
pub use stack::{with_agent_stack, AGENT_STACK};

#[cfg(test)]
mod tests {
    use super::{Algo, AlgoSpec};
    use crate::checkpoint::Checkpoint;
    use crate::model::{ModelKind, ModelSpec};

    /// Every algorithm trains every model kind on noisy CartPole (DQN on the HQC, PPO on the softmax-PQC, …)
    /// or refuses the pair with one line, and a trained agent's checkpoint restores the same parameters and
    /// outputs.
    #[test]
    fn every_algorithm_trains_every_model_and_restores() {
        let refused = super::with_agent_stack(|| {
            let mut refused = Vec::new();
            for &algo in Algo::ALL {
                for &kind in ModelKind::ALL {
                    let mut c = crate::presets::train_preset("seed002-reinforce").unwrap();
                    c.set_algo_spec(AlgoSpec::default_for(algo));
                    c.model = ModelSpec::default_for(kind);
                    c.noise.p = 0.01;
                    let built = c.validate().and_then(|()| super::build(&c.agent_spec()));
                    let mut agent = match built {
                        Ok(a) => a,
                        Err(e) => {
                            assert_eq!(e.0.lines().count(), 1, "{algo} {kind}: {e}");
                            refused.push(format!("{algo} {kind}: {e}"));
                            continue;
                        }
                    };
                    let mut env = c.make_env();
                    for _ in 0..2 {
                        agent.train_episode(&mut env).unwrap();
                    }
                    let text = serde_json::to_string(&Checkpoint::capture(&*agent, &c, None).unwrap()).unwrap();
                    let mut r = Checkpoint::parse(&text).unwrap().restore(None, None, None, 0).unwrap();
                    let obs = [0.1, -0.2, 0.03, 0.4];
                    assert_eq!(r.params(), agent.params(), "{algo} {kind}");
                    assert_eq!(r.outputs(&obs).unwrap(), agent.outputs(&obs).unwrap(), "{algo} {kind}");
                    assert_eq!(r.value(&obs).unwrap(), agent.value(&obs).unwrap(), "{algo} {kind}");
                }
            }
            refused
        });
        assert!(refused.is_empty(), "{refused:#?}");
    }

    /// The continuous path: PPO's Gaussian policy trains every model kind on noisy Pendulum-v1 and its
    /// checkpoint restores the same parameters, log-stds, means and value; every discrete-only algorithm is
    /// refused with one line naming the one that can.
    #[test]
    fn ppo_trains_every_model_on_pendulum_and_restores() {
        super::with_agent_stack(|| {
            for &kind in ModelKind::ALL {
                let mut c = crate::presets::train_preset("pendulum-ppo").unwrap();
                c.model = ModelSpec::default_for(kind);
                c.noise.p = 0.01;
                if let AlgoSpec::Ppo(p) = &mut c.algo_spec() {
                    p.horizon = decohere_core::Horizon::Steps(64);
                    p.minibatches = 4;
                    c.set_algo_spec(AlgoSpec::Ppo(*p));
                }
                c.validate().unwrap_or_else(|e| panic!("{kind}: {e}"));
                let mut agent = super::build(&c.agent_spec()).unwrap_or_else(|e| panic!("{kind}: {e}"));
                let mut env = c.make_env();
                let before = agent.log_std().unwrap();
                agent.train_episode(&mut env).unwrap();
                assert_ne!(agent.log_std().unwrap(), before, "{kind}: the log-std trains");
                let text = serde_json::to_string(&Checkpoint::capture(&*agent, &c, None).unwrap()).unwrap();
                let mut r = Checkpoint::parse(&text).unwrap().restore(None, None, None, 0).unwrap();
                let obs = [0.6, -0.8, 1.5];
                assert_eq!(r.params(), agent.params(), "{kind}");
                assert_eq!(r.log_std(), agent.log_std(), "{kind}");
                assert_eq!(r.outputs(&obs).unwrap(), agent.outputs(&obs).unwrap(), "{kind}");
                assert_eq!(r.value(&obs).unwrap(), agent.value(&obs).unwrap(), "{kind}");
                let a = agent.act(&obs, super::Mode::Greedy).unwrap();
                assert_eq!(a.values().unwrap(), &agent.outputs(&obs).unwrap()[..], "{kind}: greedy acts the mean");
            }
            for &algo in Algo::ALL.iter().filter(|&&a| a != Algo::Ppo) {
                let mut c = crate::presets::train_preset("pendulum-ppo").unwrap();
                c.set_algo_spec(AlgoSpec::default_for(algo));
                let e = c.validate().unwrap_err();
                assert_eq!(
                    e.0,
                    format!(
                        "--algo {algo} learns discrete actions, but Pendulum-v1 has action space Box(-2, 2, (1,)): \
                         allowed for it are ppo"
                    )
                );
            }
        });
    }
}
