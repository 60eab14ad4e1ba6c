//! Where a result came from: the source commit (and whether the tree had uncommitted changes), the command
//! line, the machine, the start and end times and the CPU time. A sweep appends one [`Provenance`] line per
//! invocation (run, resume, shard or merge) to `provenance.jsonl` beside its results, and its summaries cite
//! them, so a reviewer can tell which code on which machine produced every number.
//!
//! The commit is read at run time from the source tree the binary was built from (its path is compiled in):
//! embedding it at build time would rebuild the whole library on every commit. `None` when that tree is gone
//! or is not a git checkout (an installed wheel).

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::Command;
use std::time::{Instant, SystemTime};

/// One invocation's record (a line of `provenance.jsonl`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// What ran: `sweep` or `merge`.
    pub action: String,
    /// `decohere`'s version.
    pub version: String,
    /// The source tree's commit, `None` if unknown.
    pub commit: Option<String>,
    /// Whether tracked files differed from that commit, `None` if unknown.
    pub dirty: Option<bool>,
    /// The command line.
    pub command: Vec<String>,
    /// The CPU model (`/proc/cpuinfo`), `None` where it cannot be read.
    pub cpu: Option<String>,
    /// Cores available to the process.
    pub cores: usize,
    /// Operating system and architecture.
    pub os: String,
    /// The vector path of the compiled engines' kernels (`--isa`); `None` in lines from before it was
    /// recorded. Results do not depend on it, times do.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub isa: Option<String>,
    /// Start, UTC (RFC 3339).
    pub started: String,
    /// End, UTC (RFC 3339).
    pub ended: String,
    /// Wall time, seconds.
    pub wall_seconds: f64,
    /// CPU time of the process, user + system, seconds (`/proc/self/stat`); `None` where it cannot be read.
    pub cpu_seconds: Option<f64>,
    /// `false` for the line an invocation writes as it starts (its end, wall and CPU time are then those of
    /// the start); the finished line follows it, unless the invocation was killed. Lines written before
    /// starts were recorded are finished ones.
    #[serde(default = "finished_by_default")]
    pub finished: bool,
    /// Names the invocation, so its start line and finished line pair up: the process id and the start in
    /// nanoseconds. `None` in lines from before start lines were written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub invocation: Option<String>,
}

fn finished_by_default() -> bool {
    true
}

impl Provenance {
    /// The commit as one token: the hash, with `+dirty` when the tree had changes; `unknown` without git.
    pub fn commit_label(&self) -> String {
        match (&self.commit, self.dirty) {
            (Some(c), Some(true)) => format!("{c}+dirty"),
            (Some(c), _) => c.clone(),
            (None, _) => "unknown".into(),
        }
    }

    /// Whether `other` is the same invocation (its start line and its finished line).
    pub fn same_invocation(&self, other: &Provenance) -> bool {
        self.invocation.is_some() && self.invocation == other.invocation
    }
}

/// An invocation under way: [`start`](Self::start) it first, [`finish`](Self::finish) it when done.
pub struct Started {
    action: String,
    started: SystemTime,
    clock: Instant,
    commit: Option<String>,
    dirty: Option<bool>,
}

impl Started {
    /// Notes the start time and the source commit.
    pub fn start(action: &str) -> Self {
        let (commit, dirty) = source_commit();
        Started { action: action.into(), started: SystemTime::now(), clock: Instant::now(), commit, dirty }
    }

    /// The commit label of this invocation (see [`Provenance::commit_label`]).
    pub fn commit_label(&self) -> String {
        self.record().commit_label()
    }

    /// The record, ended now.
    pub fn finish(&self) -> Provenance {
        self.record()
    }

    /// The line written as the invocation starts, so that a killed one still leaves its command, commit and
    /// machine behind.
    pub fn begun(&self) -> Provenance {
        let r = self.record();
        Provenance { ended: r.started.clone(), wall_seconds: 0.0, finished: false, ..r }
    }

    fn record(&self) -> Provenance {
        Provenance {
            action: self.action.clone(),
            version: env!("CARGO_PKG_VERSION").into(),
            commit: self.commit.clone(),
            dirty: self.dirty,
            command: std::env::args().collect(),
            cpu: cpu_model(),
            cores: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
            isa: Some(decohere_core::fast::isa::selected().name().into()),
            started: humantime::format_rfc3339_seconds(self.started).to_string(),
            ended: humantime::format_rfc3339_seconds(SystemTime::now()).to_string(),
            wall_seconds: self.clock.elapsed().as_secs_f64(),
            cpu_seconds: process_cpu_seconds(),
            finished: true,
            invocation: Some(format!(
                "{}-{}",
                std::process::id(),
                self.started.duration_since(SystemTime::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
            )),
        }
    }
}

/// The commit and dirtiness of the source tree this binary was built from, by asking git.
fn source_commit() -> (Option<String>, Option<bool>) {
    let tree = Path::new(env!("CARGO_MANIFEST_DIR"));
    let git = |args: &[&str]| -> Option<String> {
        let out = Command::new("git").arg("-C").arg(tree).args(args).output().ok()?;
        out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let Some(commit) = git(&["rev-parse", "HEAD"]) else { return (None, None) };
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty());
    (Some(commit), dirty)
}

fn cpu_model() -> Option<String> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
}

/// User + system CPU time of this process from `/proc/self/stat` (fields 14 and 15, in clock ticks of 1/100 s,
/// the value Linux reports to user space on every common architecture).
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is parenthesised and may hold spaces: count fields after its closing ')'.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let (utime, stime): (f64, f64) = (fields.get(11)?.parse().ok()?, fields.get(12)?.parse().ok()?);
    Some((utime + stime) / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_names_the_commit_the_machine_and_the_times() {
        let p = Started::start("sweep").finish();
        assert_eq!(p.action, "sweep");
        assert!(p.cores >= 1);
        assert!(p.started.ends_with('Z') && p.ended >= p.started, "{} {}", p.started, p.ended);
        assert!(p.wall_seconds >= 0.0);
        if cfg!(target_os = "linux") {
            assert!(p.cpu_seconds.is_some_and(|s| s >= 0.0), "{:?}", p.cpu_seconds);
        }
        // This test runs from a checkout: the commit is a 40-digit hash (CI clones the repository).
        if let Some(c) = &p.commit {
            assert!(c.len() == 40 && c.chars().all(|x| x.is_ascii_hexdigit()), "{c}");
        }
        let line = serde_json::to_string(&p).unwrap();
        assert_eq!(serde_json::from_str::<Provenance>(&line).unwrap(), p);
        // A start line is the same invocation, unfinished; lines from before start lines existed are finished.
        let s = Started::start("sweep");
        let (begun, done) = (s.begun(), s.finish());
        assert!(!begun.finished && done.finished && begun.same_invocation(&done) && !begun.same_invocation(&p.clone()));
        let old: serde_json::Value = serde_json::from_str(&line).unwrap();
        let old: serde_json::Map<String, serde_json::Value> = old
            .as_object()
            .unwrap()
            .iter()
            .filter(|(k, _)| *k != "finished" && *k != "invocation")
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let old: Provenance = serde_json::from_value(serde_json::Value::Object(old)).unwrap();
        assert!(old.finished && old.invocation.is_none() && !old.same_invocation(&old.clone()));
        let unknown = Provenance { commit: None, dirty: None, ..p.clone() };
        assert_eq!(unknown.commit_label(), "unknown");
        let dirty = Provenance { commit: Some("ab".into()), dirty: Some(true), ..p };
        assert_eq!(dirty.commit_label(), "ab+dirty");
    }
}
