//! Resuming killed training through the binary: `decohere train` killed again and again (SIGKILL at
//! pseudo-random moments, and aborted in the middle of a state write and of a checkpoint write) and continued
//! with `--resume` ends with the parameters, curve and evaluation of a run that never stopped, for DQN, A2C
//! and continuous PPO. A truncated, damaged or foreign state file is refused in one line and changes nothing;
//! a killed sweep continues its interrupted cell from the cell's state.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_decohere"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("decohere-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("running decohere")
}

/// A failure: exit status 2, one line on stderr naming `needle`.
fn fails(args: &[&str], needle: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "decohere {args:?} should fail with 2; stderr: {err}");
    assert!(err.contains(needle), "decohere {args:?}: stderr {err:?} should name {needle:?}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected, got {err:?}");
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// What must not depend on kills: the parameters (and algorithm state), the curve, the evaluation.
fn outcome(dir: &Path) -> (serde_json::Value, serde_json::Value, String, serde_json::Value) {
    let ck = json(&dir.join("checkpoint.json"));
    let summary = json(&dir.join("summary.json"));
    let curve = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    (ck["params"].clone(), ck["algo_state"].clone(), curve, summary["eval"].clone())
}

/// The killed run's outcome equals the uninterrupted one's; a difference is named briefly (the first curve
/// row that differs), not dumped.
fn same_outcome(name: &str, killed: &Path, whole: &Path) {
    let (k, w) = (outcome(killed), outcome(whole));
    if let Some((a, b)) = k.2.lines().zip(w.2.lines()).find(|(a, b)| a != b) {
        panic!("{name}: the resumed curve differs from the uninterrupted one at\n  {a}\n  {b}");
    }
    assert!(k.0 == w.0 && k.1 == w.1, "{name}: the resumed parameters differ from the uninterrupted run's");
    assert_eq!(k, w, "{name}: a killed and resumed run must equal an uninterrupted one");
}

/// Pseudo-random delays in `lo..hi` ms (a fixed LCG: the test is the same on every run).
struct Delays(u64);
impl Delays {
    fn next(&mut self, lo: u64, hi: u64) -> Duration {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        Duration::from_millis(lo + (self.0 >> 33) % (hi - lo))
    }
}

/// One attempt: the first (`train` + `args`) if no state file exists yet, else `--resume`; optionally with the
/// write-crash hook, optionally SIGKILLed after `kill_after`. Whether it ran to completion.
fn attempt(args: &[&str], dir: &Path, crash_in_write: Option<usize>, kill_after: Option<Duration>) -> bool {
    let d = dir.to_str().unwrap();
    let mut cmd = bin();
    if dir.join("state.bin").exists() {
        cmd.args(["train", "--resume", d, "--quiet", "--checkpoint-every", "1"]);
    } else {
        cmd.args(["train", "--quiet", "--checkpoint-every", "1", "--out", d]).args(args);
    }
    if let Some(n) = crash_in_write {
        cmd.env("DECOHERE_CRASH_IN_WRITE", n.to_string());
    }
    let mut child = cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    if let Some(t) = kill_after {
        let start = Instant::now();
        while start.elapsed() < t {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill();
    }
    let o = child.wait_with_output().unwrap();
    if crash_in_write.is_none() && kill_after.is_none() {
        assert!(o.status.success(), "decohere failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    o.status.success()
}

/// Trains `args` once without interruption and once through kills and resumes; the outcomes must be equal.
fn survives_kills(name: &str, args: &[&str], seed: u64) {
    let d = tmp(name);
    let (whole, killed) = (d.join("whole"), d.join("killed"));
    let start = Instant::now();
    assert!(attempt(args, &whole, None, None));
    let t = start.elapsed();

    // The 4th atomic write of a process is the state after its 2nd episode (checkpoint.json and state.bin
    // alternate), the 5th the checkpoint after its 3rd: an abort in the middle of each leaves the previous
    // file whole.
    assert!(!attempt(args, &killed, Some(4), None), "the crash hook did not fire");
    assert!(killed.join("state.bin").exists());
    assert!(!attempt(args, &killed, Some(5), None), "the crash hook did not fire");
    // SIGKILL after 5–25 % of the uninterrupted run's time, until a run gets through.
    let mut delays = Delays(seed);
    let mut kills = 0;
    while !attempt(args, &killed, None, Some(t.mul_f64(0.05) + delays.next(0, 1 + t.as_millis() as u64 / 5))) {
        kills += 1;
        assert!(kills < 50, "{name}: never got through");
    }
    assert!(kills >= 2, "{name}: only {kills} SIGKILLs hit a running process (the run takes {t:?})");
    same_outcome(name, &killed, &whole);
    // Resuming a finished run redoes its evaluation and outputs, identically.
    assert!(attempt(args, &killed, None, None));
    same_outcome(name, &killed, &whole);
    let left: Vec<_> = std::fs::read_dir(&killed)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporaries left behind: {left:?}");
}

#[test]
fn killed_dqn_training_resumes_to_the_same_bits() {
    survives_kills("dqn", &["--preset", "smoke", "--episodes", "200", "--noise", "0.01"], 1);
}

#[test]
fn killed_policy_gradient_training_resumes_to_the_same_bits() {
    survives_kills("a2c", &["--preset", "seed002-a2c-mlp", "--episodes", "600"], 2);
    // Continuous PPO: the Gaussian head's log-stds, a rollout spanning episodes, Pendulum's stream.
    survives_kills("ppo", &["--preset", "pendulum-ppo", "--episodes", "150", "--eval-episodes", "2"], 3);
}

#[test]
fn damaged_state_files_are_refused_in_one_line() {
    let d = tmp("damaged");
    let run_dir = d.join("run");
    let r = run_dir.to_str().unwrap();
    assert!(attempt(&["--preset", "smoke", "--episodes", "3"], &run_dir, None, None));
    let state = run_dir.join("state.bin");
    let good = std::fs::read(&state).unwrap();
    let checkpoint = std::fs::read(run_dir.join("checkpoint.json")).unwrap();
    let mut cases: Vec<(Vec<u8>, &str)> = vec![
        (good[..good.len() - 1].to_vec(), "truncated or corrupted"),
        (good[..good.len() / 2].to_vec(), "truncated or corrupted"),
        (b"{\"format\": \"decohere-checkpoint/1\"}".to_vec(), "not a decohere training state"),
        (Vec::new(), "not a decohere training state"),
    ];
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x10;
    cases.push((flipped, "truncated or corrupted"));
    let mut other_version = good.clone();
    other_version[15] = b'9';
    cases.push((other_version, "'decohere-state/9' is not supported"));
    for (bytes, needle) in cases {
        std::fs::write(&state, &bytes).unwrap();
        fails(&["train", "--resume", r], needle);
        assert_eq!(std::fs::read(run_dir.join("checkpoint.json")).unwrap(), checkpoint, "a refused resume wrote");
        assert_eq!(std::fs::read(&state).unwrap(), bytes, "a refused resume rewrote the state");
    }
    std::fs::write(&state, &good).unwrap();
    fails(&["train", "--resume", r, "--episodes", "5"], "--resume takes the run's configuration");
    fails(&["train", "--resume", d.join("nothing").to_str().unwrap()], "cannot read");
    fails(&["train", "--resume", r, "--preset", "smoke"], "--preset");
}

fn signal(child: &std::process::Child, sig: &str) {
    let ok = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill {sig} failed");
}

/// Two cells long enough (40 episodes each, about a second apiece in a debug build) to be caught mid-training.
const SWEEP: &str = r#"
name = "resume"
noise = [0.003]
channel = "depolarize"
placements = ["per-moment"]
estimators = ["exact"]
seeds = [0, 1]

[[tasks]]
preset = "smoke"
episodes = 40
eval_episodes = 2
"#;

#[test]
fn a_killed_sweep_continues_its_interrupted_cell() {
    let d = tmp("sweep");
    let config = d.join("resume.toml");
    std::fs::write(&config, SWEEP).unwrap();
    let (whole, killed) = (d.join("whole"), d.join("killed"));
    let sweep_args = |dir: &Path| -> Vec<String> {
        ["sweep", "--config", config.to_str().unwrap(), "--quiet", "--jobs", "1", "--cell-state-every", "0", "--out"]
            .iter()
            .map(|s| s.to_string())
            .chain([dir.to_str().unwrap().to_string()])
            .collect()
    };
    assert!(bin().args(sweep_args(&whole)).output().unwrap().status.success());
    let mut child = bin().args(sweep_args(&killed)).stderr(std::process::Stdio::null()).spawn().unwrap();
    // Freeze the sweep at a moment a cell is mid-training (its state file exists), then kill it.
    let start = Instant::now();
    loop {
        assert!(start.elapsed() < Duration::from_secs(300), "no cell state appeared");
        assert!(child.try_wait().unwrap().is_none(), "the sweep finished before a cell state was seen");
        std::thread::sleep(Duration::from_millis(20));
        signal(&child, "-STOP");
        let states = std::fs::read_dir(killed.join("cells"))
            .map(|r| r.flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".state.bin")).count())
            .unwrap_or(0);
        if states > 0 {
            break;
        }
        signal(&child, "-CONT");
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let o = bin().args(sweep_args(&killed)).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("continues after episode"), "the interrupted cell started over: {err}");
    assert_eq!(
        std::fs::read_to_string(killed.join("runs.jsonl")).unwrap(),
        std::fs::read_to_string(whole.join("runs.jsonl")).unwrap()
    );
    assert_eq!(std::fs::read_dir(killed.join("cells")).unwrap().count(), 0, "finished cells keep no state");
}
