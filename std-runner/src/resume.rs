//! The training state file (`decohere-state/1`): everything a run reads again after an episode, so a killed
//! `decohere train` continues to the same bits as one that never stopped.
//!
//! ```text
//! "decohere-state/1"                 16 bytes
//! header length, header              u64 LE, JSON {"name": …, "config": TrainConfig}
//! word count, words                  u64 LE, u64 LE each: the progress walk, then the agent's
//! CRC-32 of every byte before it     u32 LE
//! ```
//!
//! The words are [`Progress::visit_state`] (curve, stop flags, both environments' streams) followed by
//! [`Agent::visit_state`] (parameters, target network, Adam's moments and step, replay ring or rollout, the
//! agent's random streams, counters, ε). A file whose checksum, lengths or walk do not fit is refused whole:
//! the agent and progress are rebuilt from the configuration and only handed out after every word loaded.

use crate::agent::Agent;
use crate::bail;
use crate::config::TrainConfig;
use crate::error::{CliError, Result};
use crate::train::Progress;
use decohere_core::StateVisitor;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The file name inside a training run's directory.
pub const STATE_FILE: &str = "state.bin";

/// The format tag this version writes and reads.
const MAGIC: &[u8; 16] = b"decohere-state/1";

/// What the header names: the run's name (titles of its plots) and its whole configuration.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    name: String,
    config: TrainConfig,
}

/// Collects the words of a walk.
struct Save(Vec<u64>);

impl StateVisitor for Save {
    fn word(&mut self, w: &mut u64) {
        self.0.push(*w);
    }
}

/// Feeds words back; past the end it feeds zeros and counts how many were missing.
struct Load<'a> {
    words: &'a [u64],
    at: usize,
}

impl StateVisitor for Load<'_> {
    fn word(&mut self, w: &mut u64) {
        *w = self.words.get(self.at).copied().unwrap_or(0);
        self.at += 1;
    }
}

/// Writes the state of a run (atomically: a kill during the write leaves the previous state file whole).
pub fn save(path: &Path, name: &str, cfg: &TrainConfig, agent: &mut dyn Agent, progress: &mut Progress) -> Result<()> {
    let header = serde_json::to_vec(&Header { name: name.to_string(), config: cfg.clone() })
        .map_err(|e| CliError(format!("cannot encode the training state header: {e}")))?;
    let mut words = Save(Vec::new());
    let names = stat_names(agent);
    progress.visit_state(&mut words, &names, cfg.episodes)?;
    agent.visit_state(&mut words)?;
    let mut bytes = Vec::with_capacity(16 + 8 + header.len() + 8 + 8 * words.0.len() + 4);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&(header.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&header);
    bytes.extend_from_slice(&(words.0.len() as u64).to_le_bytes());
    words.0.iter().for_each(|w| bytes.extend_from_slice(&w.to_le_bytes()));
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    crate::io::write_atomic(path, &bytes)
}

/// A run restored from its state file: its name, configuration, agent and progress.
pub struct Restored {
    /// The run's name.
    pub name: String,
    /// Its configuration.
    pub config: TrainConfig,
    /// The agent as it was after the last saved episode.
    pub agent: Box<dyn Agent>,
    /// Where training stood.
    pub progress: Progress,
}

/// Reads a state file; any defect is one error naming the file, and nothing of it is used.
pub fn load(path: &Path) -> Result<Restored> {
    let bytes = std::fs::read(path).map_err(|e| CliError(format!("cannot read {}: {e}", path.display())))?;
    parse(&bytes).map_err(|e| CliError(format!("{}: {e}", path.display())))
}

fn parse(bytes: &[u8]) -> Result<Restored> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        let tag = bytes.get(..MAGIC.len()).map(String::from_utf8_lossy).unwrap_or_default();
        if tag.starts_with("decohere-state/") {
            bail!("state format '{tag}' is not supported: expected '{}'", String::from_utf8_lossy(MAGIC));
        }
        bail!("not a decohere training state (it does not start with '{}')", String::from_utf8_lossy(MAGIC));
    }
    let corrupt =
        || CliError("the state file is truncated or corrupted (its checksum does not match): not resumed".into());
    let (body, crc) = bytes.split_at_checked(bytes.len().checked_sub(4).ok_or_else(corrupt)?).ok_or_else(corrupt)?;
    if crc32fast::hash(body) != u32::from_le_bytes(crc.try_into().map_err(|_| corrupt())?) {
        return Err(corrupt());
    }
    let mut at = MAGIC.len();
    let mut take = |n: usize| -> Result<&[u8]> {
        let end = at.checked_add(n).filter(|&e| e <= body.len()).ok_or_else(corrupt)?;
        let s = &body[at..end];
        at = end;
        Ok(s)
    };
    let header_len = u64::from_le_bytes(take(8)?.try_into().map_err(|_| corrupt())?);
    let header: Header = serde_json::from_slice(take(usize::try_from(header_len).map_err(|_| corrupt())?)?)
        .map_err(|e| CliError(format!("invalid state header: {e}")))?;
    let count = u64::from_le_bytes(take(8)?.try_into().map_err(|_| corrupt())?);
    let raw = take(usize::try_from(count).ok().and_then(|c| c.checked_mul(8)).ok_or_else(corrupt)?)?;
    let words: Vec<u64> = raw.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().unwrap_or_default())).collect();
    if at != body.len() {
        return Err(corrupt());
    }
    let cfg = header.config;
    cfg.validate()?;
    let mut agent = crate::agent::build(&cfg.agent_spec())?;
    let mut progress = Progress::start(&cfg);
    let mut load = Load { words: &words, at: 0 };
    let names = stat_names(&*agent);
    let misfit = |e: CliError| CliError(format!("the state does not fit the agent its configuration builds: {e}"));
    progress.visit_state(&mut load, &names, cfg.episodes).map_err(misfit)?;
    agent.visit_state(&mut load).map_err(misfit)?;
    if load.at != words.len() {
        bail!(
            "the state does not fit the agent its configuration builds: it holds {} words, the agent and progress read {}",
            words.len(),
            load.at
        );
    }
    if progress.curve.iter().enumerate().any(|(i, r)| r.episode != i + 1) {
        bail!("the state's learning curve is not numbered 1, 2, …");
    }
    if !progress.finished && progress.curve.len() >= cfg.episodes {
        bail!("the state has trained {} of {} episodes but is not finished", progress.curve.len(), cfg.episodes);
    }
    Ok(Restored { name: header.name, config: cfg, agent, progress })
}

fn stat_names(agent: &dyn Agent) -> Vec<&'static str> {
    agent.stats().into_iter().map(|(n, _)| n).collect()
}
