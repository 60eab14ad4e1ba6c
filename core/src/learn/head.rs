//! The policy head: how a model's outputs become a distribution over actions. The categorical head (discrete
//! actions, π = softmax(β·z)) and the diagonal Gaussian head (continuous actions, mean from the model,
//! state-independent log-std parameters the agent trains with the model's) share the agents' code through it.

use crate::error::{Error, Result};
use crate::learn::categorical::Categorical;
use crate::learn::gaussian::Gaussian;
use crate::learn::pg_loss::{categorical_sample_loss, gaussian_sample_loss, LossSpec, SampleTargets};
use crate::learn::state::StateWords;
use crate::model::MAX_OUTPUTS;
use crate::sim::rng::DefaultRng;
use crate::Real;

/// The most action dimensions of a continuous head.
pub const MAX_ACTION_DIM: usize = MAX_OUTPUTS;

/// A distribution over actions computed from the policy outputs `z` of a model (and the head's own parameters
/// `hp`, which the agent stores after the model's and trains with them).
pub trait PolicyHead<T: Real> {
    /// An action.
    type Action: Copy + Default + PartialEq + core::fmt::Debug + StateWords;
    /// Checks that the model gives the head `outputs` policy outputs.
    fn check_outputs(&self, outputs: usize) -> Result<()>;
    /// Number of the head's own parameters.
    fn param_len(&self) -> usize;
    /// The head's initial parameters.
    fn init(&self, hp: &mut [T]);
    /// Checks an action a caller passes (its range, or that it is finite).
    fn check_action(&self, action: &Self::Action, outputs: usize) -> Result<()>;
    /// A sampled action and its log-probability.
    fn sample(&self, z: &[T], hp: &[T], rng: &mut DefaultRng) -> Result<(Self::Action, T)>;
    /// log π(action).
    fn log_prob(&self, z: &[T], hp: &[T], action: &Self::Action) -> Result<T>;
    /// The most probable action.
    fn mode(&self, z: &[T], hp: &[T]) -> Result<Self::Action>;
    /// One sample's loss ([`crate::learn::pg_loss`]) from the model outputs `out` (policy outputs, then the
    /// value when `critic`): writes `∂loss/∂out` into `dout` and adds `∂loss/∂hp` to `dhp`.
    #[allow(clippy::too_many_arguments)]
    fn sample_loss(
        &self,
        out: &[T],
        hp: &[T],
        critic: bool,
        action: &Self::Action,
        t: &SampleTargets<T>,
        spec: &LossSpec<T>,
        dout: &mut [T],
        dhp: &mut [T],
    ) -> Result<T>;
}

impl<T: Real> PolicyHead<T> for Categorical<T> {
    type Action = usize;
    fn check_outputs(&self, outputs: usize) -> Result<()> {
        if outputs == 0 {
            return Err(Error::ZeroCount);
        }
        Ok(())
    }
    fn param_len(&self) -> usize {
        0
    }
    fn init(&self, _hp: &mut [T]) {}
    fn check_action(&self, action: &usize, outputs: usize) -> Result<()> {
        if *action >= outputs {
            return Err(Error::IndexOutOfRange { index: *action, len: outputs });
        }
        Ok(())
    }
    fn sample(&self, z: &[T], _hp: &[T], rng: &mut DefaultRng) -> Result<(usize, T)> {
        let a = Categorical::sample(self, z, rng)?;
        Ok((a, Categorical::log_prob(self, z, a)?))
    }
    fn log_prob(&self, z: &[T], _hp: &[T], action: &usize) -> Result<T> {
        Categorical::log_prob(self, z, *action)
    }
    fn mode(&self, z: &[T], _hp: &[T]) -> Result<usize> {
        self.greedy(z)
    }
    fn sample_loss(
        &self,
        out: &[T],
        _hp: &[T],
        critic: bool,
        action: &usize,
        t: &SampleTargets<T>,
        spec: &LossSpec<T>,
        dout: &mut [T],
        _dhp: &mut [T],
    ) -> Result<T> {
        let actions = out.len().saturating_sub(usize::from(critic));
        categorical_sample_loss(self, actions, critic, out, *action, t, spec, dout)
    }
}

/// The diagonal Gaussian head of `dim` action dimensions; its parameters are the `dim` log-stds, initialised
/// to `log_std_init` (CleanRL: 0). They form one Adam group after the model's, so their learning rate is
/// `learning_rates[model.groups().len()]` (index 1 after an MLP, 3 after a VQC); after a model that takes
/// every group (the HQC's four) they join its last group (the HQC's dense head) and train at its rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussianHead {
    dim: usize,
    log_std_init: f64,
}

impl GaussianHead {
    /// A head of `dim` dimensions (1..=[`MAX_ACTION_DIM`]).
    pub fn new(dim: usize, log_std_init: f64) -> Result<Self> {
        if dim == 0 {
            return Err(Error::ZeroCount);
        }
        if dim > MAX_ACTION_DIM {
            return Err(Error::CapacityExceeded { capacity: MAX_ACTION_DIM });
        }
        if !log_std_init.is_finite() {
            return Err(Error::InvalidHyperparameter { name: "log_std_init", value: log_std_init, allowed: "finite" });
        }
        Ok(GaussianHead { dim, log_std_init })
    }
    /// The action dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
}

impl<T: Real> PolicyHead<T> for GaussianHead {
    /// The first `dim` entries are the action.
    type Action = [T; MAX_ACTION_DIM];
    fn check_outputs(&self, outputs: usize) -> Result<()> {
        if outputs != self.dim {
            return Err(Error::LengthMismatch { got: outputs, expected: self.dim });
        }
        Ok(())
    }
    fn param_len(&self) -> usize {
        self.dim
    }
    fn init(&self, hp: &mut [T]) {
        hp.iter_mut().for_each(|l| *l = T::of(self.log_std_init));
    }
    fn check_action(&self, action: &Self::Action, _outputs: usize) -> Result<()> {
        if action[..self.dim].iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite);
        }
        Ok(())
    }
    fn sample(&self, z: &[T], hp: &[T], rng: &mut DefaultRng) -> Result<(Self::Action, T)> {
        let mut a = [T::zero(); MAX_ACTION_DIM];
        let d = self.dim;
        Gaussian::sample(&z[..d.min(z.len())], hp, rng, &mut a[..d])?;
        Ok((a, Gaussian::log_prob(&z[..d], hp, &a[..d])?))
    }
    fn log_prob(&self, z: &[T], hp: &[T], action: &Self::Action) -> Result<T> {
        Gaussian::log_prob(&z[..self.dim.min(z.len())], hp, &action[..self.dim])
    }
    fn mode(&self, z: &[T], _hp: &[T]) -> Result<Self::Action> {
        let mut a = [T::zero(); MAX_ACTION_DIM];
        let d = self.dim.min(z.len());
        a[..d].copy_from_slice(&z[..d]);
        Ok(a)
    }
    fn sample_loss(
        &self,
        out: &[T],
        hp: &[T],
        critic: bool,
        action: &Self::Action,
        t: &SampleTargets<T>,
        spec: &LossSpec<T>,
        dout: &mut [T],
        dhp: &mut [T],
    ) -> Result<T> {
        gaussian_sample_loss(hp, critic, out, &action[..self.dim], t, spec, dout, dhp)
    }
}
