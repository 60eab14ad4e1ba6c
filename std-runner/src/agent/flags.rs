//! The hyperparameter flags of `decohere train`, one struct so that each algorithm reads the ones that are
//! its own ([`AlgoFamily::apply_flags`](super::AlgoFamily::apply_flags)) and refuses the others by name, and the
//! command line stays algorithm-agnostic. The optimiser and discount flags are shared by every algorithm.

use crate::bail;
use crate::error::Result;
use clap::Args;
use decohere_core::{AdamConfig, Exploration, PrioritizedConfig, TargetUpdate};

/// Hyperparameter flags of every algorithm; each applies its own and refuses the rest.
#[derive(Args, Debug, Clone, Default)]
pub struct AlgoFlags {
    /// Discount γ (every algorithm).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Learning rate of every parameter group (an MLP has one, `weights`; a VQC or softmax-PQC three: λ, θ,
    /// w; an HQC four: λ, φ, θ, head). --lr-lambda, --lr-phi, --lr-theta, --lr-w and --lr-head override it
    /// for the group of that name.
    #[arg(long, allow_negative_numbers = true)]
    pub lr: Option<f64>,
    /// Learning rate of λ (input scaling of a circuit); overrides --lr for this group.
    #[arg(long, allow_negative_numbers = true)]
    pub lr_lambda: Option<f64>,
    /// Learning rate of φ (the HQC's trainable CZ phases); overrides --lr for this group.
    #[arg(long, allow_negative_numbers = true)]
    pub lr_phi: Option<f64>,
    /// Learning rate of θ (a circuit's rotations); overrides --lr for this group.
    #[arg(long, allow_negative_numbers = true)]
    pub lr_theta: Option<f64>,
    /// Learning rate of w (VQC / softmax-PQC output weights); overrides --lr for this group.
    #[arg(long, allow_negative_numbers = true)]
    pub lr_w: Option<f64>,
    /// Learning rate of the HQC's dense head; overrides --lr for this group.
    #[arg(long, allow_negative_numbers = true)]
    pub lr_head: Option<f64>,
    /// The model's parameter groups in the optimiser's order (set from the model, not a flag): the per-group
    /// flags find their learning-rate slot here by name.
    #[arg(skip)]
    pub groups: &'static [&'static str],
    /// AMSGrad on or off.
    #[arg(long)]
    pub amsgrad: Option<bool>,
    /// Clip the gradient to this L2 norm.
    #[arg(long, allow_negative_numbers = true)]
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
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// DQN: initial ε.
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon_start: Option<f64>,
    /// DQN: floor of ε.
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon_min: Option<f64>,
    /// DQN: multiplicative ε decay per episode.
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon_decay: Option<f64>,
    /// DQN: double DQN.
    #[arg(long)]
    pub double_dqn: bool,
    /// DQN: loss, huber or mse.
    #[arg(long)]
    pub loss: Option<String>,
    /// DQN, C51: prioritized replay (Schaul et al.: α 0.6, β 0.4 annealed to 1).
    #[arg(long)]
    pub prioritized: bool,
    /// DQN, C51: prioritized replay's α (implies --prioritized).
    #[arg(long, allow_negative_numbers = true)]
    pub per_alpha: Option<f64>,
    /// DQN, C51: prioritized replay's β at the start, annealed to 1 (implies --prioritized).
    #[arg(long, allow_negative_numbers = true)]
    pub per_beta: Option<f64>,

    /// C51: number of return atoms.
    #[arg(long)]
    pub atoms: Option<usize>,
    /// C51: the smallest return on the support.
    #[arg(long, allow_negative_numbers = true)]
    pub v_min: Option<f64>,
    /// C51: the largest return on the support.
    #[arg(long, allow_negative_numbers = true)]
    pub v_max: Option<f64>,

    /// Policy gradient: inverse temperature β of the softmax policy.
    #[arg(long, allow_negative_numbers = true)]
    pub beta: Option<f64>,
    /// REINFORCE, A2C: episodes per update.
    #[arg(long)]
    pub episodes_per_update: Option<usize>,
    /// REINFORCE, A2C, PPO: normalise the returns of a batch to mean 0, std 1 (PPO: needs --gae-lambda 1).
    #[arg(long)]
    pub normalise_returns: Option<bool>,
    /// REINFORCE: subtract the batch's mean return.
    #[arg(long)]
    pub baseline: Option<bool>,
    /// A2C, PPO: entropy bonus coefficient.
    #[arg(long, allow_negative_numbers = true)]
    pub entropy: Option<f64>,
    /// A2C, PPO: weight of the actor loss.
    #[arg(long, allow_negative_numbers = true)]
    pub actor_weight: Option<f64>,
    /// A2C, PPO: weight of the critic loss.
    #[arg(long, allow_negative_numbers = true)]
    pub critic_weight: Option<f64>,
    /// PPO: GAE λ (1: Monte-Carlo advantages).
    #[arg(long, allow_negative_numbers = true)]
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
    #[arg(long, allow_negative_numbers = true)]
    pub clip: Option<f64>,
    /// PPO: clip of the value loss (0: none).
    #[arg(long, allow_negative_numbers = true)]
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
        add(self.prioritized, "--prioritized");
        add(self.per_alpha.is_some(), "--per-alpha");
        add(self.per_beta.is_some(), "--per-beta");
        add(self.atoms.is_some(), "--atoms");
        add(self.v_min.is_some(), "--v-min");
        add(self.v_max.is_some(), "--v-max");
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

    /// Applies the shared flags: `gamma` and the optimiser. `--lr` first, so the per-group flags override it;
    /// each of those finds its slot by name in [`groups`](Self::groups) (an HQC's θ is its third group, a
    /// VQC's its second) and is refused, naming the model's groups, where the model has no such group.
    pub fn apply_shared(&self, gamma: &mut f64, adam: &mut AdamConfig) -> Result<()> {
        if let Some(g) = self.gamma {
            *gamma = g;
        }
        if let Some(lr) = self.lr {
            adam.learning_rates.fill(lr);
        }
        let per_group = [
            ("lambda", self.lr_lambda),
            ("phi", self.lr_phi),
            ("theta", self.lr_theta),
            ("w", self.lr_w),
            ("head", self.lr_head),
        ];
        for (group, lr) in per_group {
            let Some(lr) = lr else { continue };
            match self.groups.iter().position(|g| *g == group) {
                Some(i) if i < adam.learning_rates.len() => adam.learning_rates[i] = lr,
                _ => bail!(
                    "--lr-{group}: this model has no {group} parameters (its groups: {}); use --lr for every group",
                    self.groups.join(", ")
                ),
            }
        }
        if let Some(a) = self.amsgrad {
            adam.amsgrad = a;
        }
        if let Some(cn) = self.clip_norm {
            adam.clip_norm = Some(cn);
        }
        Ok(())
    }
}

/// The replay loop's settings DQN and C51 both have, borrowed from either's configuration.
pub struct ReplayLoop<'a> {
    /// Transitions per update.
    pub batch_size: &'a mut usize,
    /// Updates start once the buffer holds this many (raised to the batch size).
    pub learning_starts: &'a mut usize,
    /// Replay memory size.
    pub memory: &'a mut usize,
    /// Steps between updates.
    pub train_every: &'a mut u64,
    /// Target network schedule.
    pub target: &'a mut TargetUpdate,
    /// ε schedule.
    pub exploration: &'a mut Exploration,
    /// Double DQN.
    pub double_dqn: &'a mut bool,
    /// Prioritized replay.
    pub prioritized: &'a mut Option<PrioritizedConfig>,
}

impl AlgoFlags {
    /// The replay loop's flags (DQN, C51): batch, memory, update period, target, ε, Double DQN, priorities.
    pub fn apply_replay_loop(&self, l: ReplayLoop<'_>) {
        if let Some(b) = self.batch_size {
            *l.batch_size = b;
            *l.learning_starts = (*l.learning_starts).max(b);
        }
        set(l.memory, self.memory);
        set(l.train_every, self.train_every);
        if let Some(t) = self.target_every {
            *l.target = TargetUpdate::Hard { every: t };
        }
        if let Some(tau) = self.tau {
            *l.target = TargetUpdate::Polyak { tau };
        }
        self.apply_exploration(l.exploration);
        self.apply_prioritized(l.prioritized);
        if self.double_dqn {
            *l.double_dqn = true;
        }
    }

    /// The ε flags onto a schedule (DQN, C51): any of them makes it multiplicative from the values given and
    /// the schedule's own.
    fn apply_exploration(&self, e: &mut Exploration) {
        if self.epsilon_start.is_some() || self.epsilon_min.is_some() || self.epsilon_decay.is_some() {
            let (mut s, mut floor, mut k) = match *e {
                Exploration::Multiplicative { start, floor, decay } => (start, floor, decay),
                Exploration::Linear { start, end, .. } => (start, end, 0.99),
            };
            set(&mut s, self.epsilon_start);
            set(&mut floor, self.epsilon_min);
            set(&mut k, self.epsilon_decay);
            *e = Exploration::Multiplicative { start: s, floor, decay: k };
        }
    }

    /// Prioritized replay (DQN, C51): `--prioritized` switches it on with Schaul et al.'s values (or keeps the
    /// configuration's), `--per-alpha` and `--per-beta` set them and imply it.
    fn apply_prioritized(&self, slot: &mut Option<PrioritizedConfig>) {
        if self.prioritized || self.per_alpha.is_some() || self.per_beta.is_some() {
            let mut c = slot.unwrap_or(PrioritizedConfig::SCHAUL);
            set(&mut c.alpha, self.per_alpha);
            set(&mut c.beta_start, self.per_beta);
            *slot = Some(c);
        }
    }
}

/// Sets `*slot` to the flag's value when given.
pub fn set<V: Copy>(slot: &mut V, flag: Option<V>) {
    if let Some(v) = flag {
        *slot = v;
    }
}
