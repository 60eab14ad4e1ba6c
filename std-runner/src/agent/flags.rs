//! The hyperparameter flags of `decohere train`, one struct so that each algorithm reads the ones that are
//! its own ([`AlgoFamily::apply_flags`](super::AlgoFamily::apply_flags)) and refuses the others by name, and the
//! command line stays algorithm-agnostic. The optimiser and discount flags are shared by every algorithm.

use crate::bail;
use crate::error::Result;
use clap::Args;
use decohere_core::AdamConfig;

/// Hyperparameter flags of every algorithm; each applies its own and refuses the rest.
#[derive(Args, Debug, Clone, Default)]
pub struct AlgoFlags {
    /// Discount γ (every algorithm).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Learning rate of every parameter group (an MLP has one group; a VQC three: λ, θ, w).
    /// --lr-lambda, --lr-theta and --lr-w override it for one VQC group.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Learning rate of λ (VQC input scaling); overrides --lr for this group.
    #[arg(long)]
    pub lr_lambda: Option<f64>,
    /// Learning rate of θ (VQC rotations); overrides --lr for this group.
    #[arg(long)]
    pub lr_theta: Option<f64>,
    /// Learning rate of w (VQC output weights); overrides --lr for this group.
    #[arg(long)]
    pub lr_w: Option<f64>,
    /// AMSGrad on or off.
    #[arg(long)]
    pub amsgrad: Option<bool>,
    /// Clip the gradient to this L2 norm.
    #[arg(long)]
    pub clip_norm: Option<f64>,

    /// DQN: batch size.
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// DQN: replay memory size.
    #[arg(long)]
    pub memory: Option<usize>,
    /// DQN: environment steps between updates.
    #[arg(long)]
    pub train_every: Option<u64>,
    /// DQN: steps between hard target copies.
    #[arg(long, conflicts_with = "tau")]
    pub target_every: Option<u64>,
    /// DQN: Polyak factor τ of a soft target (instead of hard copies).
    #[arg(long)]
    pub tau: Option<f64>,
    /// DQN: initial ε.
    #[arg(long)]
    pub epsilon_start: Option<f64>,
    /// DQN: floor of ε.
    #[arg(long)]
    pub epsilon_min: Option<f64>,
    /// DQN: multiplicative ε decay per episode.
    #[arg(long)]
    pub epsilon_decay: Option<f64>,
    /// DQN: double DQN.
    #[arg(long)]
    pub double_dqn: bool,
    /// DQN: loss, huber or mse.
    #[arg(long)]
    pub loss: Option<String>,

    /// Policy gradient: inverse temperature β of the softmax policy.
    #[arg(long)]
    pub beta: Option<f64>,
    /// REINFORCE, A2C: episodes per update.
    #[arg(long)]
    pub episodes_per_update: Option<usize>,
    /// REINFORCE, A2C: normalise the returns of a batch to mean 0, std 1.
    #[arg(long)]
    pub normalise_returns: Option<bool>,
    /// REINFORCE: subtract the batch's mean return.
    #[arg(long)]
    pub baseline: Option<bool>,
    /// A2C, PPO: entropy bonus coefficient.
    #[arg(long)]
    pub entropy: Option<f64>,
    /// A2C, PPO: weight of the actor loss.
    #[arg(long)]
    pub actor_weight: Option<f64>,
    /// A2C, PPO: weight of the critic loss.
    #[arg(long)]
    pub critic_weight: Option<f64>,
    /// PPO: GAE λ (1: Monte-Carlo advantages).
    #[arg(long)]
    pub gae_lambda: Option<f64>,
    /// PPO: rollout of this many steps (across episode boundaries).
    #[arg(long, conflicts_with = "rollout_episodes")]
    pub n_steps: Option<usize>,
    /// PPO: rollout of this many whole episodes.
    #[arg(long)]
    pub rollout_episodes: Option<usize>,
    /// PPO: epochs over each rollout.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// PPO: minibatches per epoch.
    #[arg(long)]
    pub minibatches: Option<usize>,
    /// PPO: clip ε of the probability ratio.
    #[arg(long)]
    pub clip: Option<f64>,
    /// PPO: clip of the value loss (0: none).
    #[arg(long)]
    pub value_clip: Option<f64>,
    /// PPO: normalise advantages over the rollout.
    #[arg(long)]
    pub normalise_advantages: Option<bool>,
}

impl AlgoFlags {
    /// The algorithm-specific flags given, by name.
    pub fn given(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        let mut add = |set: bool, name| {
            if set {
                v.push(name)
            }
        };
        add(self.batch_size.is_some(), "--batch-size");
        add(self.memory.is_some(), "--memory");
        add(self.train_every.is_some(), "--train-every");
        add(self.target_every.is_some(), "--target-every");
        add(self.tau.is_some(), "--tau");
        add(self.epsilon_start.is_some(), "--epsilon-start");
        add(self.epsilon_min.is_some(), "--epsilon-min");
        add(self.epsilon_decay.is_some(), "--epsilon-decay");
        add(self.double_dqn, "--double-dqn");
        add(self.loss.is_some(), "--loss");
        add(self.beta.is_some(), "--beta");
        add(self.episodes_per_update.is_some(), "--episodes-per-update");
        add(self.normalise_returns.is_some(), "--normalise-returns");
        add(self.baseline.is_some(), "--baseline");
        add(self.entropy.is_some(), "--entropy");
        add(self.actor_weight.is_some(), "--actor-weight");
        add(self.critic_weight.is_some(), "--critic-weight");
        add(self.gae_lambda.is_some(), "--gae-lambda");
        add(self.n_steps.is_some(), "--n-steps");
        add(self.rollout_episodes.is_some(), "--rollout-episodes");
        add(self.epochs.is_some(), "--epochs");
        add(self.minibatches.is_some(), "--minibatches");
        add(self.clip.is_some(), "--clip");
        add(self.value_clip.is_some(), "--value-clip");
        add(self.normalise_advantages.is_some(), "--normalise-advantages");
        v
    }

    /// Fails naming the first given algorithm-specific flag outside `own`.
    pub fn refuse_others(&self, algo: &str, own: &[&str]) -> Result<()> {
        match self.given().into_iter().find(|f| !own.contains(f)) {
            Some(flag) => bail!("{flag} does not apply to --algo {algo}: its own flags are {}", own.join(", ")),
            None => Ok(()),
        }
    }

    /// Applies the shared flags: `gamma` and the optimiser. `--lr` first, so the per-group flags override it.
    /// A VQC's groups are λ, θ, w (indices 0, 1, 2); an MLP has one group (index 0), so --lr is the only rate
    /// it reads.
    pub fn apply_shared(&self, gamma: &mut f64, adam: &mut AdamConfig) {
        if let Some(g) = self.gamma {
            *gamma = g;
        }
        if let Some(lr) = self.lr {
            adam.learning_rates.fill(lr);
        }
        for (i, lr) in [self.lr_lambda, self.lr_theta, self.lr_w].into_iter().enumerate() {
            if let Some(lr) = lr {
                adam.learning_rates[i] = lr;
            }
        }
        if let Some(a) = self.amsgrad {
            adam.amsgrad = a;
        }
        if let Some(cn) = self.clip_norm {
            adam.clip_norm = Some(cn);
        }
    }
}

/// Sets `*slot` to the flag's value when given.
pub fn set<V: Copy>(slot: &mut V, flag: Option<V>) {
    if let Some(v) = flag {
        *slot = v;
    }
}
