//! The environment registry: the one list of environments the runner knows. [`registry!`] turns it into the
//! [`EnvSpec`] enum (what configs and results name) and the [`AnyEnv`] enum (what training steps), with
//! every dispatch between the two generated here, once.
//!
//! To add an environment (say a Gymnasium classic-control task), write `envs/<name>.rs` with
//! - the environment type: `impl<T: Real> Environment<T>` (discrete actions) or
//!   `impl<T: Real> ContinuousEnvironment<T>` (a `Box` of actions), and inherent `name`, `observation_len`,
//!   `max_episode_steps`, `reward_threshold`, `solved_criterion`, `observe<T>`, `visit_state` and, for a discrete one,
//!   `action_count` (see `acrobot.rs` and `pendulum.rs`, the smallest), and
//! - its spec type (`Copy + Eq + Hash`) implementing [`EnvKind`](super::EnvKind),
//!
//! then add `pub mod <name>;` to `envs/mod.rs` and one line to the table below, in the list of its kind.

use decohere_core::{ContinuousEnvironment, EnvError, Environment, Real, StateVisitor, Step};
use serde::{Deserialize, Serialize};

use super::acrobot::{Acrobot, AcrobotSpec};
use super::cartpole::{CartPole, CartPoleSpec};
use super::frozen_lake::{FrozenLake, FrozenLakeSpec};
use super::gridworld::{GridWorld, GridWorldSpec};
use super::pendulum::{Pendulum, PendulumSpec};
use super::{Action, ActionKindError, ActionSpace, EnvKind, ParseEnvError, SolvedCriterion};

/// Generates [`EnvSpec`], [`AnyEnv`] and their dispatch from `Variant(SpecType) => EnvType` entries.
macro_rules! registry {
    (
        discrete { $($(#[$ddoc:meta])* $dvariant:ident($dspec:ty) => $denv:ty,)+ }
        continuous { $($(#[$cdoc:meta])* $cvariant:ident($cspec:ty) => $cenv:ty,)+ }
    ) => {
        registry!(@all
            [$($(#[$ddoc])* $dvariant($dspec) => $denv,)+ $($(#[$cdoc])* $cvariant($cspec) => $cenv,)+]
            [$($dvariant => $denv,)+]
            [$($cvariant => $cenv,)+]
        );
    };
    (@all
        [$($(#[$doc:meta])* $variant:ident($spec:ty) => $env:ty,)+]
        [$($dvariant:ident => $denv:ty,)+]
        [$($cvariant:ident => $cenv:ty,)+]
    ) => {
        /// Which environment to build, by Gymnasium id plus options; parsed from and (de)serialised as its name,
        /// e.g. `"CartPole-v1"`, `"FrozenLake8x8-v1:slippery"`, `"GridWorld-5x5:onehot"` (see
        /// [`EnvSpec::name_patterns`]), so configuration files and results say what a user would type.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(try_from = "String", into = "String")]
        pub enum EnvSpec {
            $($(#[$doc])* $variant($spec),)+
        }

        impl EnvSpec {
            /// The family's own description, which answers every question about it.
            pub fn kind(&self) -> &dyn EnvKind {
                match self {
                    $(EnvSpec::$variant(spec) => spec,)+
                }
            }

            /// The accepted name forms of every family, in registry order.
            pub fn name_patterns() -> &'static [&'static str] {
                static PATTERNS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
                PATTERNS.get_or_init(|| {
                    let mut all = Vec::new();
                    $(all.extend_from_slice(<$spec as EnvKind>::name_patterns());)+
                    all
                })
            }

            /// Every environment's name with default options, in a stable order.
            pub fn all_names() -> Vec<String> {
                let mut all = Vec::new();
                $(all.extend(<$spec as EnvKind>::default_names());)+
                all
            }

            /// Asks each family in turn; `None` when none claims the base name.
            pub(super) fn parse_registered(
                name: &str,
                base: &str,
                options: &[&str],
            ) -> Option<Result<Self, ParseEnvError>> {
                $(
                    if let Some(parsed) = <$spec as EnvKind>::parse(name, base, options) {
                        return Some(parsed.map(EnvSpec::$variant));
                    }
                )+
                None
            }
        }

        $(
            impl From<$spec> for EnvSpec {
                fn from(spec: $spec) -> Self {
                    EnvSpec::$variant(spec)
                }
            }
        )+

        /// Any of the environments, dispatching statically (an enum, not a `Box<dyn Environment>`), so the
        /// training loop is monomorphised once per scalar type and an environment is chosen at run time.
        #[derive(Clone, Debug)]
        pub enum AnyEnv {
            $($(#[$doc])* $variant($env),)+
        }

        impl AnyEnv {
            /// The name the environment parses from (its Gymnasium id plus options).
            pub fn name(&self) -> String {
                match self {
                    $(AnyEnv::$variant(env) => env.name().to_string(),)+
                }
            }

            /// Length of the observation vector.
            pub fn observation_len(&self) -> usize {
                match self {
                    $(AnyEnv::$variant(env) => env.observation_len(),)+
                }
            }

            /// What `step` takes.
            pub fn action_space(&self) -> ActionSpace {
                match self {
                    $(AnyEnv::$dvariant(env) => ActionSpace::Discrete(env.action_count()),)+
                    $(AnyEnv::$cvariant(env) => {
                        let (low, high) = ContinuousEnvironment::<f64>::action_bounds(env);
                        ActionSpace::Continuous { dim: ContinuousEnvironment::<f64>::action_dim(env), low, high }
                    })+
                }
            }

            /// Number of discrete actions; 0 for a continuous environment.
            pub fn action_count(&self) -> usize {
                match self.action_space() {
                    ActionSpace::Discrete(n) => n,
                    ActionSpace::Continuous { .. } => 0,
                }
            }

            /// Applies an action of either kind; an action of the other kind than the environment's space is an
            /// [`ActionKindError`] (the outer error), a refusal by the environment the inner one.
            pub fn step_action<T: Real>(
                &mut self,
                action: &Action,
                obs: &mut [T],
            ) -> Result<Result<Step<T>, EnvError>, ActionKindError> {
                match (self, action) {
                    $((AnyEnv::$dvariant(env), Action::Discrete(a)) => Ok(Environment::<T>::step(env, *a, obs)),)+
                    $((AnyEnv::$cvariant(env), Action::Continuous(v)) => {
                        let a: Vec<T> = v.iter().map(|&x| T::of(x)).collect();
                        Ok(ContinuousEnvironment::<T>::step(env, &a, obs))
                    })+
                    (env, _) => Err(ActionKindError { env: env.name(), space: env.action_space() }),
                }
            }

            /// Steps after which an episode is truncated.
            pub fn max_episode_steps(&self) -> usize {
                match self {
                    $(AnyEnv::$variant(env) => env.max_episode_steps(),)+
                }
            }

            /// The registry's reward threshold.
            pub fn reward_threshold(&self) -> f64 {
                match self {
                    $(AnyEnv::$variant(env) => env.reward_threshold(),)+
                }
            }

            /// When the task counts as solved.
            pub fn solved_criterion(&self) -> SolvedCriterion {
                match self {
                    $(AnyEnv::$variant(env) => env.solved_criterion(),)+
                }
            }

            /// Walks the environment's state (its random stream, and the episode in progress), for resuming.
            pub fn visit_state(&mut self, v: &mut dyn StateVisitor) -> decohere_core::Result<()> {
                match self {
                    $(AnyEnv::$variant(env) => env.visit_state(v),)+
                }
            }

            /// Writes the current observation without stepping.
            pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
                match self {
                    $(AnyEnv::$variant(env) => env.observe(obs),)+
                }
            }
        }

        impl<T: Real> Environment<T> for AnyEnv {
            fn observation_len(&self) -> usize {
                AnyEnv::observation_len(self)
            }

            fn action_count(&self) -> usize {
                AnyEnv::action_count(self)
            }

            fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
                match self {
                    $(AnyEnv::$dvariant(env) => Environment::<T>::reset(env, seed, obs),)+
                    $(AnyEnv::$cvariant(env) => ContinuousEnvironment::<T>::reset(env, seed, obs),)+
                }
            }

            /// A continuous environment has no action indices: every index is refused (count 0).
            fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
                match self {
                    $(AnyEnv::$dvariant(env) => Environment::<T>::step(env, action, obs),)+
                    $(AnyEnv::$cvariant(_) => Err(EnvError::InvalidAction { action, count: 0 }),)+
                }
            }
        }

        impl<T: Real> ContinuousEnvironment<T> for AnyEnv {
            fn observation_len(&self) -> usize {
                AnyEnv::observation_len(self)
            }

            /// 0 for a discrete environment.
            fn action_dim(&self) -> usize {
                match self.action_space() {
                    ActionSpace::Discrete(_) => 0,
                    ActionSpace::Continuous { dim, .. } => dim,
                }
            }

            /// `(0, 0)` for a discrete environment.
            fn action_bounds(&self) -> (f64, f64) {
                match self.action_space() {
                    ActionSpace::Discrete(_) => (0.0, 0.0),
                    ActionSpace::Continuous { low, high, .. } => (low, high),
                }
            }

            fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
                Environment::<T>::reset(self, seed, obs)
            }

            /// A discrete environment takes no vectors: every one is refused (dimension 0).
            fn step(&mut self, action: &[T], obs: &mut [T]) -> Result<Step<T>, EnvError> {
                match self {
                    $(AnyEnv::$dvariant(_) => Err(EnvError::ActionLength { got: action.len(), expected: 0 }),)+
                    $(AnyEnv::$cvariant(env) => ContinuousEnvironment::<T>::step(env, action, obs),)+
                }
            }
        }

        $(
            impl From<$env> for AnyEnv {
                fn from(env: $env) -> Self {
                    AnyEnv::$variant(env)
                }
            }
        )+
    };
}

// The table: discrete-action families, then continuous ones. Order is the order of help texts, error messages
// and `all_names`.
registry! {
    discrete {
        /// `CartPole-v0` or `CartPole-v1`; option `:centre-reward`.
        CartPole(CartPoleSpec) => CartPole,
        /// `FrozenLake-v1` (4×4) or `FrozenLake8x8-v1`; options `:slippery`, `:onehot`.
        FrozenLake(FrozenLakeSpec) => FrozenLake,
        /// `GridWorld-LxL` for L in 3..=16; option `:onehot`.
        GridWorld(GridWorldSpec) => GridWorld,
        /// `Acrobot-v1`.
        Acrobot(AcrobotSpec) => Acrobot,
    }
    continuous {
        /// `Pendulum-v1`.
        Pendulum(PendulumSpec) => Pendulum,
    }
}
