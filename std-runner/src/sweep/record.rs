//! The rows a sweep writes, `runs.jsonl` and `timings.jsonl`, and the key that names a cell in both. Running
//! writes them, merging and summarising read them; this module depends on neither.

use crate::agent::Algo;
use crate::model::ModelKind;
use crate::spec::{EstimatorSpec, Placement};
use serde::{Deserialize, Serialize};

/// What identifies a cell: the key under which its result is stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellKey {
    /// The task's label.
    pub task: String,
    /// Environment trained on.
    pub env: String,
    /// The learning algorithm (rows written before the axis existed have none: they are DQN's).
    #[serde(default)]
    pub algo: Algo,
    /// The model (rows written before the axis existed call it `agent`).
    #[serde(alias = "agent")]
    pub model: ModelKind,
    /// Noise probability.
    pub p: f64,
    /// Noise placement.
    pub placement: Placement,
    /// Estimator.
    pub estimator: EstimatorSpec,
    /// Seed.
    pub seed: u64,
}

impl CellKey {
    /// A canonical string for lookups (serde_json writes fields in declaration order).
    pub fn id(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// What a cell measured. Deterministic given its key: wall time is kept apart in `timings.jsonl`, so
/// `runs.jsonl` is identical whatever the number of jobs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// The evaluation met the environment's solve criterion.
    pub solved: bool,
    /// Training episodes run.
    pub episodes_trained: usize,
    /// The episode at which the stop rule first held (convergence), if it did.
    pub episodes_to_solve: Option<usize>,
    /// Evaluation environment.
    pub eval_env: String,
    /// Evaluation episodes.
    pub eval_episodes: usize,
    /// Fraction of evaluation episodes that succeeded.
    pub success_rate: f64,
    /// Mean evaluation return.
    pub mean_return: f64,
    /// Standard deviation of evaluation returns.
    pub std_return: f64,
    /// Mean evaluation episode length.
    pub mean_length: f64,
    /// Mean length of successful evaluation episodes (path length), if any.
    pub mean_success_length: Option<f64>,
    /// Median of the evaluation's per-step rewards (seed 002's policy statistic; absent in rows written
    /// before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_reward_median: Option<f64>,
    /// Interquartile range of those rewards.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_reward_iqr: Option<f64>,
    /// Trainable parameters.
    pub params: usize,
    /// Training returns, episode by episode (the learning curve).
    pub curve: Vec<f64>,
}

/// One line of `runs.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunLine {
    /// The cell.
    pub key: CellKey,
    /// Its result.
    pub result: CellResult,
}

/// One line of `timings.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingLine {
    /// The cell.
    pub key: CellKey,
    /// Wall time of training and evaluation, seconds.
    pub wall_seconds: f64,
    /// The source commit of the invocation that ran the cell ([`Provenance::commit_label`]); absent in rows
    /// written before it was recorded.
    ///
    /// [`Provenance::commit_label`]: crate::provenance::Provenance::commit_label
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commit: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A results directory from before the algorithm axis resumes: its rows load, as DQN's, and re-encode
    /// under the key a new plan gives the same cell.
    #[test]
    fn rows_without_algo_load_as_dqn() {
        let old = r#"{"task":"smoke","env":"FrozenLake-v1","agent":"vqc","p":0.003,"placement":"per-moment","estimator":"exact","seed":1}"#;
        let key: CellKey = serde_json::from_str(old).unwrap();
        assert_eq!((key.algo, key.model), (Algo::Dqn, ModelKind::Vqc));
        assert_eq!(
            key.id(),
            r#"{"task":"smoke","env":"FrozenLake-v1","algo":"dqn","model":"vqc","p":0.003,"placement":"per-moment","estimator":"exact","seed":1}"#
        );
        assert_eq!(serde_json::from_str::<CellKey>(&key.id()).unwrap(), key);
        let bad = old.replace("\"vqc\"", "\"cnn\"");
        assert!(serde_json::from_str::<CellKey>(&bad).is_err());
    }
}
