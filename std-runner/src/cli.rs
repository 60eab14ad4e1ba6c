//! Command-line interface: `decohere train | eval | q-values | sweep | merge | bench`.

use crate::agent::{with_agent_stack, Algo, AlgoFlags};
use crate::bail;
use crate::checkpoint::Checkpoint;
use crate::config::{StopRule, TrainConfig};
use crate::error::{CliError, Result};
use crate::eval::evaluate_in;
use crate::model::{ModelFlags, ModelKind, ModelSpec};
use crate::resume::STATE_FILE;
use crate::spec::{ChannelKind, EstimatorSpec, NoiseSpec, Placement, Precision};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Noise-aware quantum reinforcement learning: train, evaluate and sweep agents (DQN) on VQC and MLP models.
#[derive(Parser, Debug)]
#[command(name = "decohere", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
    /// Vector instructions of the compiled engines' kernels: `auto` (the widest this CPU runs), or one of
    /// `baseline` (the build's target, SSE2 on x86-64), `avx2`, `avx512`. Every path gives the same bits;
    /// only speed differs.
    #[arg(long, global = true, value_name = "PATH", default_value = "auto",
          value_parser = ["auto", "baseline", "avx2", "avx512"])]
    pub isa: String,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Train an agent; writes a checkpoint, a learning-curve CSV and plots.
    Train(Box<TrainArgs>),
    /// Evaluate a checkpoint with greedy episodes.
    Eval(EvalArgs),
    /// Print a checkpoint's expectations and Q-values for one observation as JSON.
    QValues(QValuesArgs),
    /// Print a policy checkpoint's expectations, action probabilities and value for one observation as JSON.
    Policy(QValuesArgs),
    /// Run a noise sweep (the main job): train and evaluate every cell of a grid.
    Sweep(crate::sweep::cli::SweepArgs),
    /// Merge the results of sharded sweeps into one directory.
    Merge(crate::sweep::cli::MergeArgs),
    /// Measure the simulator and training speed.
    Bench(crate::bench::BenchArgs),
}

/// Noise flags shared by the commands.
#[derive(Args, Debug, Clone, Default)]
pub struct NoiseArgs {
    /// Noise probability p of the channel (0.003 = 0.3 %); under --placement hardware, the factor scaling
    /// every channel of the hardware-like model (1 = Skolik et al.'s defaults).
    #[arg(long, allow_negative_numbers = true)]
    pub noise: Option<f64>,
    /// Where the noise goes: per-moment (Cirq's with_noise), per-gate, or hardware (gate errors, idling
    /// decay and readout flips together; --channel does not apply).
    #[arg(long)]
    pub placement: Option<Placement>,
    /// The channel: depolarize, amplitude-damp, phase-damp, bit-flip.
    #[arg(long)]
    pub channel: Option<ChannelKind>,
}

impl NoiseArgs {
    fn apply(&self, base: NoiseSpec) -> NoiseSpec {
        NoiseSpec {
            p: self.noise.unwrap_or(base.p),
            placement: self.placement.unwrap_or(base.placement),
            channel: self.channel.unwrap_or(base.channel),
        }
    }
    fn given(&self) -> bool {
        self.noise.is_some() || self.placement.is_some() || self.channel.is_some()
    }
}

/// `decohere train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// A named configuration (see --list-presets).
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML configuration file (the fields of a preset).
    #[arg(long, conflicts_with = "preset")]
    pub config: Option<PathBuf>,
    /// List the presets and exit.
    #[arg(long)]
    pub list_presets: bool,
    /// Environment, e.g. CartPole-v1, FrozenLake-v1, GridWorld-5x5, Acrobot-v1.
    #[arg(long)]
    pub env: Option<String>,
    /// Environment for the final evaluation (e.g. train on CartPole-v0, evaluate on CartPole-v1).
    #[arg(long)]
    pub eval_env: Option<String>,
    /// Learning algorithm: dqn.
    #[arg(long)]
    pub algo: Option<Algo>,
    /// Model: vqc or mlp (--agent is the old name of this flag and still accepted).
    #[arg(long, visible_alias = "agent")]
    pub model: Option<ModelKind>,
    /// The model's shape flags (`--layers`, `--encoding`, `--observables`, `--hidden`, `--activation`).
    #[command(flatten)]
    pub shape: ModelFlags,
    /// The noise flags (`--noise`, `--placement`, `--channel`).
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// Estimator: exact, trajectories:R, shots:S[:readout=r].
    #[arg(long)]
    pub estimator: Option<EstimatorSpec>,
    /// Precision: f64 or f32.
    #[arg(long)]
    pub precision: Option<Precision>,
    /// Training episodes.
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// The hyperparameter flags (shared: `--gamma`, `--lr…`, `--amsgrad`, `--clip-norm`; then each
    /// algorithm's own).
    #[command(flatten)]
    pub hyper: AlgoFlags,
    /// Greedy evaluation episodes after training.
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    /// Train every episode of the budget (ignore the preset's stopping rule).
    #[arg(long)]
    pub no_early_stop: bool,
    /// Output directory (default results/train/<name>-seed<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Save the checkpoint and the training state (`state.bin`, which `--resume` continues from) every this
    /// many episodes while training (0: only at the end).
    #[arg(long, default_value_t = 100)]
    pub checkpoint_every: usize,
    /// Continue the run in DIR (killed, preempted or finished) from its `state.bin` to the results an
    /// uninterrupted run gives; its configuration comes from the file, so no configuration flag is taken.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "preset", "config", "list_presets"])]
    pub resume: Option<PathBuf>,
}

impl TrainArgs {
    /// The configuration the flags describe.
    pub fn config(&self) -> Result<(String, TrainConfig)> {
        let (name, mut c) = if let Some(p) = &self.preset {
            (p.clone(), crate::presets::train_preset(p)?)
        } else if let Some(path) = &self.config {
            let text = crate::io::read_text(path)?;
            let c = TrainConfig::from_toml(&text).map_err(|e| CliError(format!("{}: {e}", path.display())))?;
            (path.file_stem().and_then(|s| s.to_str()).unwrap_or("config").to_string(), c)
        } else {
            let env_name = self.env.as_deref().ok_or_else(|| {
                CliError("train needs --preset NAME, --config FILE.toml or --env NAME (see --list-presets)".into())
            })?;
            let mut c = crate::presets::train_preset("seed003-frozenlake")?;
            c.env = env_name.parse()?;
            c.stop = StopRule::Never;
            c.episodes = 500;
            (env_name.to_string(), c)
        };
        if let Some(e) = &self.env {
            c.env = e.parse()?;
        }
        if let Some(e) = &self.eval_env {
            c.eval_env = Some(e.parse()?);
        }
        if let Some(a) = self.algo {
            c.algo = a;
        }
        // Another kind replaces the shape by that kind's default; the same kind keeps the preset's shape.
        if let Some(kind) = self.model {
            if c.model.kind() != kind {
                c.model = ModelSpec::default_for(kind);
            }
        }
        c.model.apply_flags(&self.shape)?;
        c.noise = self.noise.apply(c.noise);
        if let Some(e) = self.estimator {
            c.estimator = e;
        }
        if let Some(p) = self.precision {
            c.precision = p;
        }
        if let Some(e) = self.episodes {
            c.episodes = e;
        }
        if let Some(s) = self.seed {
            c.seed = s;
        }
        if let Some(e) = self.eval_episodes {
            c.eval_episodes = e;
        }
        if self.no_early_stop {
            c.stop = StopRule::Never;
        }
        let mut algo = c.algo_spec();
        let hyper = AlgoFlags { groups: c.model.param_groups(), ..self.hyper.clone() };
        algo.apply_flags(&hyper)?;
        c.set_algo_spec(algo);
        c.validate()?;
        Ok((name, c))
    }
}

/// `decohere eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Checkpoint file.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Environment (default: the one trained on).
    #[arg(long)]
    pub env: Option<String>,
    /// Episodes.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Draw actions from the policy instead of taking its most probable one (seed 002's evaluation; a DQN
    /// checkpoint acts greedily either way).
    #[arg(long)]
    pub sample: bool,
    /// The noise flags (`--noise`, `--placement`, `--channel`).
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// Estimator.
    #[arg(long)]
    pub estimator: Option<EstimatorSpec>,
    /// Seed of the environment, of stochastic estimators and of sampled actions.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `decohere q-values`.
#[derive(Args, Debug)]
pub struct QValuesArgs {
    /// Checkpoint file.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// The observation, comma-separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, required = true)]
    pub obs: Vec<f64>,
    /// The noise flags (`--noise`, `--placement`, `--channel`).
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// Estimator.
    #[arg(long)]
    pub estimator: Option<EstimatorSpec>,
    /// Seed of stochastic estimators.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs a parsed command line; the error is the one line to print.
pub fn run(cli: Cli) -> Result<()> {
    // `auto` selects the detected path too: a process that runs several commands (Python's `decohere.cli`)
    // must not keep an earlier command's `--isa`.
    use decohere_core::fast::isa;
    isa::select(isa::Isa::from_name(&cli.isa).unwrap_or_else(isa::detect))?;
    match cli.command {
        Command::Train(a) => with_agent_stack(move || train_cmd(*a)),
        Command::Eval(a) => with_agent_stack(move || eval_cmd(a)),
        Command::QValues(a) => with_agent_stack(move || q_values_cmd(a)),
        Command::Policy(a) => with_agent_stack(move || policy_cmd(a)),
        Command::Sweep(a) => crate::sweep::cli::sweep_cmd(a),
        Command::Merge(a) => crate::sweep::cli::merge_cmd(a),
        Command::Bench(a) => with_agent_stack(move || crate::bench::bench_cmd(a)),
    }
}

/// Whether any flag besides `--resume`, `--quiet` and `--checkpoint-every` was given.
fn configuration_flags_given(a: &TrainArgs) -> bool {
    let Ok(Cli { command: Command::Train(mut bare), .. }) = Cli::try_parse_from(["decohere", "train"]) else {
        return true;
    };
    bare.resume.clone_from(&a.resume);
    bare.quiet = a.quiet;
    bare.checkpoint_every = a.checkpoint_every;
    format!("{bare:?}") != format!("{a:?}")
}

fn train_cmd(a: TrainArgs) -> Result<()> {
    if a.list_presets {
        for (n, d) in crate::presets::TRAIN_PRESETS {
            println!("{n:24} {d}");
        }
        return Ok(());
    }
    let (name, cfg, mut agent, progress, out) = match &a.resume {
        Some(dir) => {
            if configuration_flags_given(&a) {
                bail!(
                    "--resume takes the run's configuration from {}: pass only --quiet and --checkpoint-every with it",
                    dir.join(STATE_FILE).display()
                );
            }
            let r = crate::resume::load(&dir.join(STATE_FILE))?;
            eprintln!(
                "resuming {} after episode {} of {}{} -> {}",
                r.name,
                r.progress.curve.len(),
                r.config.episodes,
                if r.progress.finished { " (training finished: evaluating and writing the outputs)" } else { "" },
                dir.display()
            );
            (r.name, r.config, r.agent, r.progress, dir.clone())
        }
        None => {
            let (name, cfg) = a.config()?;
            let out = a.out.clone().unwrap_or_else(|| PathBuf::from(format!("results/train/{name}-seed{}", cfg.seed)));
            let agent = crate::agent::build(&cfg.agent_spec())?;
            let progress = crate::train::Progress::start(&cfg);
            (name, cfg, agent, progress, out)
        }
    };
    crate::io::remove_temporaries(&out);
    eprintln!(
        "training {} {} on {} ({} parameters), noise p = {} {}, estimator {}, {} episodes, seed {} -> {}",
        cfg.algo,
        cfg.model.kind(),
        cfg.env,
        agent.param_len(),
        cfg.noise.p,
        cfg.noise.placement,
        cfg.estimator,
        cfg.episodes,
        cfg.seed,
        out.display()
    );
    let bar = if a.quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(cfg.episodes as u64) };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} episodes [{elapsed_precise} < {eta_precise}] {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(progress.curve.len() as u64);
    let mut recent: std::collections::VecDeque<f64> =
        progress.curve.iter().rev().take(10).rev().map(|r| r.episode_return).collect();
    let every = a.checkpoint_every;
    let outcome = crate::train::train_from(&mut *agent, &cfg, progress, &mut |agent, p| {
        let Some(r) = p.curve.last() else { return Ok(()) };
        recent.push_back(r.episode_return);
        if recent.len() > 10 {
            recent.pop_front();
        }
        let mean = recent.iter().sum::<f64>() / recent.len() as f64;
        bar.set_position(r.episode as u64);
        let stats: String = r.stats.iter().map(|(n, v)| format!(" {n} {v:.3}")).collect();
        bar.set_message(format!("return {:.1} (last 10: {mean:.1}){stats}", r.episode_return));
        // A crash or kill loses at most `every` episodes: the state to continue from is on disk, and the
        // latest parameters as a checkpoint. The finished state lets `--resume` redo the final outputs.
        let episode = r.episode;
        if every > 0 && episode % every == 0 {
            let m = serde_json::json!({"episodes_trained": episode, "partial": true});
            Checkpoint::capture(agent, &cfg, Some(m))?.save(&out.join("checkpoint.json"))?;
        }
        if p.finished || (every > 0 && episode % every == 0) {
            crate::resume::save(&out.join(STATE_FILE), &name, &cfg, agent, p)?;
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let metrics = serde_json::json!({
        "episodes_trained": outcome.curve.len(),
        "episodes_to_solve": outcome.episodes_to_solve,
        "wall_seconds": outcome.wall_seconds,
        "eval": outcome.eval,
    });
    Checkpoint::capture(&*agent, &cfg, Some(metrics.clone()))?.save(&out.join("checkpoint.json"))?;
    crate::io::write_atomic(&out.join("curve.csv"), outcome.curve_csv().as_bytes())?;
    let returns: Vec<f64> = outcome.curve.iter().map(|r| r.episode_return).collect();
    crate::plot::learning_curves(
        &out.join("curve"),
        &format!("{} {} {} on {} (p = {})", cfg.algo, cfg.model.kind(), name, cfg.env, cfg.noise.p),
        &[(format!("seed {}", cfg.seed), returns)],
        10,
    )?;
    crate::io::write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&metrics).unwrap_or_default().as_bytes(),
    )?;
    println!("{}", serde_json::to_string(&metrics).unwrap_or_default());
    Ok(())
}

fn eval_cmd(a: EvalArgs) -> Result<()> {
    let ck = Checkpoint::load(&a.checkpoint)?;
    let env_spec = match &a.env {
        Some(e) => e.parse()?,
        None => ck.env.ok_or_else(|| CliError("checkpoint names no environment: pass --env".into()))?,
    };
    let (inputs, _) = ck.io_shape();
    let space = ck.action_space()?;
    if env_spec.observation_len() != inputs || env_spec.action_space() != space {
        bail!(
            "--env {env_spec} has {} observations and action space {}, the checkpoint's agent takes {inputs} and {space}",
            env_spec.observation_len(),
            env_spec.action_space()
        );
    }
    let noise = a.noise.given().then(|| a.noise.apply(ck.noise.unwrap_or(NoiseSpec::NONE)));
    let mut agent = ck.restore(noise, a.estimator, None, a.seed)?;
    let mut env = env_spec.make(crate::seeds::eval_env_seed(a.seed));
    let mode = if a.sample { crate::agent::Mode::Sample } else { crate::agent::Mode::Greedy };
    let report = evaluate_in(&mut *agent, &mut env, &env_spec, a.episodes, mode)?;
    let actions = if a.sample { "sampled" } else { "greedy" };
    let out = serde_json::json!({"env": env_spec.to_string(), "actions": actions, "report": report});
    println!("{}", serde_json::to_string(&out).unwrap_or_default());
    Ok(())
}

/// The checkpoint `a` names, restored with its flags, after checking `--obs` against it.
fn restore_for_query(a: &QValuesArgs) -> Result<(Checkpoint, Box<dyn crate::agent::Agent>)> {
    let ck = Checkpoint::load(&a.checkpoint)?;
    let (inputs, _) = ck.io_shape();
    if a.obs.len() != inputs {
        bail!("--obs has {} values but the checkpoint's model takes {inputs}", a.obs.len());
    }
    if let Some((i, x)) = a.obs.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        bail!("--obs value {} is {x}: every value must be a finite number", i + 1);
    }
    let noise = a.noise.given().then(|| a.noise.apply(ck.noise.unwrap_or(NoiseSpec::NONE)));
    let agent = ck.restore(noise, a.estimator, None, a.seed)?;
    Ok((ck, agent))
}

fn policy_cmd(a: QValuesArgs) -> Result<()> {
    let (ck, mut agent) = restore_for_query(&a)?;
    if ck.algo.is_value_based() {
        bail!(
            "the checkpoint was trained by {}, which has no policy: use q-values (policy answers for reinforce, a2c, ppo)",
            ck.algo
        );
    }
    // With a sampled estimator (trajectories, shots) each of the three is its own draw.
    let e = agent.expectations(&a.obs)?.unwrap_or_default();
    let p = agent.outputs(&a.obs)?;
    // A continuous policy answers with its Gaussian over the environment's actions (before clipping).
    let mut out = match agent.log_std() {
        Some(log_std) => serde_json::json!({"expectations": e, "mean": p, "log_std": log_std}),
        None => serde_json::json!({"expectations": e, "probabilities": p}),
    };
    if let Some(v) = agent.value(&a.obs)? {
        out["value"] = v.into();
    }
    println!("{}", serde_json::to_string(&out).unwrap_or_default());
    Ok(())
}

fn q_values_cmd(a: QValuesArgs) -> Result<()> {
    let (ck, mut agent) = restore_for_query(&a)?;
    if !ck.algo.is_value_based() {
        bail!("the checkpoint was trained by {}, whose outputs are a policy: use policy", ck.algo);
    }
    // The VQC's Q-values are its rescaled expectations, Q_a = (⟨O_a⟩ + 1)/2 · w_a, so one draw gives both and
    // a stochastic estimator stays consistent. Any other quantum model (the HQC's dense head) is asked for
    // its outputs apart: with a sampled estimator those are a second draw. C51's Q-values are the means of
    // its distributions, its outputs too.
    let (e, q) = match agent.expectations(&a.obs)? {
        Some(e) if ck.algo == Algo::Dqn && ck.model.spec().0.kind() == ModelKind::Vqc => {
            let flat = ck.flat_params()?;
            let w = &flat[flat.len() - e.len()..];
            let q: Vec<f64> = e.iter().zip(w).map(|(e, w)| (e + 1.0) * 0.5 * w).collect();
            (e, q)
        }
        e => (e.unwrap_or_default(), agent.outputs(&a.obs)?),
    };
    let out = serde_json::json!({"expectations": e, "q_values": q});
    println!("{}", serde_json::to_string(&out).unwrap_or_default());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(args: &[&str]) -> Result<TrainConfig> {
        let mut argv = vec!["decohere", "train"];
        argv.extend_from_slice(args);
        match Cli::try_parse_from(argv).map_err(|e| CliError(e.to_string()))?.command {
            Command::Train(a) => a.config().map(|(_, c)| c),
            _ => unreachable!("parsed a train command"),
        }
    }

    #[test]
    fn lr_sets_every_group_and_per_group_flags_override_it() {
        let c = config(&["--preset", "smoke", "--lr", "0.02"]).unwrap();
        assert_eq!(c.dqn.adam.learning_rates, [0.02; 4]);
        let c = config(&["--preset", "smoke", "--lr", "0.02", "--lr-theta", "0.3", "--lr-w", "0.4"]).unwrap();
        assert_eq!(c.dqn.adam.learning_rates, [0.02, 0.3, 0.4, 0.02]);
        let c = config(&["--preset", "smoke", "--lr-lambda", "0.7"]).unwrap();
        assert_eq!(c.dqn.adam.learning_rates, [0.7, 0.05, 0.1, 0.01], "the preset's other rates stay");
        // The HQC's θ is its third group and its head the fourth: the flags find them by name.
        let c = config(&["--preset", "seed002-ppo", "--lr", "0.1", "--lr-theta", "0.3", "--lr-head", "0.4"]).unwrap();
        assert_eq!(c.ppo.adam.learning_rates, [0.1, 0.1, 0.3, 0.4]);
        let c = config(&["--preset", "seed002-reinforce", "--lr-phi", "0.2"]).unwrap();
        assert_eq!(c.reinforce.adam.learning_rates, [0.009, 0.2, 0.009, 0.009]);
        let e = config(&["--preset", "seed002-ppo", "--lr-w", "0.4"]).unwrap_err();
        assert!(e.0.contains("--lr-w") && e.0.contains("lambda, phi, theta, head"), "{e}");
        let e = config(&["--preset", "seed002-ppo-mlp", "--lr-theta", "0.4"]).unwrap_err();
        assert!(e.0.contains("--lr-theta") && e.0.contains("(its groups: weights)"), "{e}");
    }

    #[test]
    fn model_and_algo_flags_are_typed() {
        let c = config(&["--preset", "smoke", "--model", "mlp", "--algo", "dqn"]).unwrap();
        assert_eq!((c.algo, c.model.kind()), (Algo::Dqn, ModelKind::Mlp));
        // The old flag name still works, and the same kind keeps the preset's shape (smoke's 2 layers).
        let c = config(&["--preset", "smoke", "--agent", "vqc"]).unwrap();
        assert!(matches!(c.model, ModelSpec::Vqc(crate::model::vqc::VqcSpec { layers: 2, .. })));
        let e = config(&["--preset", "smoke", "--model", "cnn"]).unwrap_err();
        assert!(e.0.contains("unknown model 'cnn': allowed are vqc, mlp, softmax-pqc, hqc"), "{e}");
        let e = config(&["--preset", "smoke", "--algo", "ppo9"]).unwrap_err();
        assert!(e.0.contains("unknown algorithm 'ppo9': allowed are dqn, reinforce, a2c, ppo"), "{e}");
        let e = config(&["--preset", "smoke", "--model", "mlp", "--algo", "ppo", "--epochs", "0"]).unwrap_err();
        assert!(e.0.contains("epochs") && e.0.contains("0"), "{e}");
        let e = config(&["--preset", "smoke", "--model", "mlp", "--algo", "ppo", "--n-steps", "6000"]).unwrap_err();
        assert!(e.0.contains("n_steps = 6000") && e.0.contains("5000"), "{e}");
        let e = config(&["--preset", "smoke", "--algo", "reinforce", "--epochs", "3"]).unwrap_err();
        assert!(e.0.starts_with("--epochs does not apply to --algo reinforce: its own flags are --beta"), "{e}");
        let e = config(&["--preset", "smoke", "--batch-size", "8", "--algo", "a2c"]).unwrap_err();
        assert!(e.0.contains("--batch-size does not apply to --algo a2c"), "{e}");
        let c = config(&["--preset", "smoke", "--model", "mlp", "--algo", "ppo", "--epochs", "3", "--lr", "0.005"])
            .unwrap();
        assert_eq!((c.ppo.epochs, c.ppo.adam.learning_rates[0]), (3, 0.005));
        assert_eq!(c.dqn, crate::presets::train_preset("smoke").unwrap().dqn, "another algorithm's section stays");
        let e = config(&["--preset", "smoke", "--algo", "a2c"]).unwrap_err();
        assert!(e.0.contains("5 outputs (one per action, plus a value for an actor-critic) on 4 qubits"), "{e}");
        let e = config(&["--preset", "smoke", "--hidden", "4"]).unwrap_err();
        assert!(e.0.contains("--hidden does not apply to --model vqc"), "{e}");
    }
}
