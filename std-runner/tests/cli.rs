//! End-to-end tests of the `decohere` binary on small presets: train → checkpoint → eval → q-values, every
//! kind of bad input, and the sweep's files, resumption, sharding and determinism.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_decohere"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("decohere-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("running decohere")
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(o.status.success(), "decohere {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// A failure: exit status 2, one line on stderr naming `needle`, nothing written to `out` (if given).
fn fails(args: &[&str], needle: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "decohere {args:?} should fail with 2; stderr: {err}");
    assert!(err.contains(needle), "decohere {args:?}: stderr {err:?} should name {needle:?}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected, got {err:?}");
}

#[test]
fn train_checkpoint_eval_q_values_round_trip() {
    let d = tmp("roundtrip");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let summary = ok(&["train", "--preset", "smoke", "--episodes", "3", "--noise", "0.003", "--out", o, "--quiet"]);
    let s: serde_json::Value = serde_json::from_str(summary.trim()).unwrap();
    assert_eq!(s["episodes_trained"], 3);
    for f in ["checkpoint.json", "curve.csv", "curve.svg", "curve.png", "summary.json"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let ck = out.join("checkpoint.json");
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&ck).unwrap()).unwrap();
    assert_eq!(c["format"], "decohere-checkpoint/1");
    assert_eq!(c["model"]["kind"], "vqc");
    assert_eq!(c["params"]["theta"].as_array().unwrap().len(), 3);
    let e = ok(&["eval", "--checkpoint", ck.to_str().unwrap(), "--episodes", "2"]);
    let e: serde_json::Value = serde_json::from_str(e.trim()).unwrap();
    assert_eq!(e["report"]["episodes"], 2);
    let q = ok(&["q-values", "--checkpoint", ck.to_str().unwrap(), "--obs", "0,1,0,1"]);
    let q: serde_json::Value = serde_json::from_str(q.trim()).unwrap();
    let (ex, qv) = (q["expectations"].as_array().unwrap(), q["q_values"].as_array().unwrap());
    assert_eq!((ex.len(), qv.len()), (4, 4));
    // Q_a = (⟨O_a⟩ + 1)/2 · w_a with the checkpoint's w.
    let w = c["params"]["w"].as_array().unwrap();
    for a in 0..4 {
        let want = (ex[a].as_f64().unwrap() + 1.0) / 2.0 * w[a].as_f64().unwrap();
        assert!((qv[a].as_f64().unwrap() - want).abs() < 1e-12);
    }
    // Noisier evaluation changes the expectations; the same seed reproduces them.
    let noisy = ok(&["q-values", "--checkpoint", ck.to_str().unwrap(), "--obs", "0,1,0,1", "--noise", "0.2"]);
    assert_ne!(noisy, ok(&["q-values", "--checkpoint", ck.to_str().unwrap(), "--obs", "0,1,0,1"]));
    let traj = [
        "q-values",
        "--checkpoint",
        ck.to_str().unwrap(),
        "--obs",
        "0,1,0,1",
        "--noise",
        "0.2",
        "--estimator",
        "trajectories:20",
        "--seed",
        "4",
    ];
    assert_eq!(ok(&traj), ok(&traj));
    // An MLP checkpoint written by the same path.
    let m = d.join("mlp");
    ok(&[
        "train",
        "--preset",
        "seed003-cartpole-mlp",
        "--episodes",
        "2",
        "--eval-episodes",
        "1",
        "--out",
        m.to_str().unwrap(),
        "--quiet",
    ]);
    let q =
        ok(&["q-values", "--checkpoint", m.join("checkpoint.json").to_str().unwrap(), "--obs", "0.01,-0.02,0.03,0.0"]);
    assert!(q.contains("\"q_values\""));
    // The HQC under DQN: one Q-value per action (its dense head's outputs), next to the four ⟨Z_i⟩.
    let h = d.join("hqc");
    let h_args = ["train", "--preset", "seed002-dqn", "--episodes", "2", "--eval-episodes", "1", "--quiet", "--out"];
    ok(&[&h_args[..], &[h.to_str().unwrap()]].concat());
    let q: serde_json::Value = serde_json::from_str(&ok(&[
        "q-values",
        "--checkpoint",
        h.join("checkpoint.json").to_str().unwrap(),
        "--obs",
        "0.01,-0.02,0.03,0.0",
    ]))
    .unwrap();
    assert_eq!((q["expectations"].as_array().unwrap().len(), q["q_values"].as_array().unwrap().len()), (4, 2), "{q}");
}

/// Training through each kernel path this CPU runs (`--isa`) writes the same parameters; a path it cannot run
/// is refused in one line.
#[test]
fn every_kernel_path_trains_to_the_same_bits() {
    let d = tmp("isa");
    let mut params = Vec::new();
    for path in ["baseline", "avx2", "avx512", "auto"] {
        let out = d.join(path);
        let args = ["--isa", path, "train", "--preset", "smoke", "--episodes", "6", "--noise", "0", "--quiet"];
        let o = run(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
        if !o.status.success() {
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2));
            assert!(err.contains(&format!("cannot run the {path} kernels")) && err.lines().count() == 1, "{err}");
            assert!(!out.exists(), "a refused run wrote {out:?}");
            continue;
        }
        let c: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap()).unwrap();
        params.push((path, c["params"].to_string()));
    }
    assert!(params.len() >= 2, "baseline and auto always run");
    for (path, p) in &params[1..] {
        assert_eq!(p, &params[0].1, "{path} trained to other parameters than baseline");
    }
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let d = tmp("bad");
    let out = d.join("never");
    let o = out.to_str().unwrap();
    fails(&["train", "--preset", "nope", "--out", o], "unknown preset 'nope'");
    fails(&["train", "--preset", "smoke", "--isa", "sse9", "--out", o], "sse9");
    fails(&["train", "--env", "CartPole-v9", "--out", o], "CartPole-v9");
    fails(&["train", "--preset", "smoke", "--noise", "0.8", "--out", o], "p = 0.8");
    fails(&["train", "--preset", "smoke", "--estimator", "shots:0", "--out", o], "shots:0");
    fails(&["train", "--preset", "smoke", "--layers", "0", "--out", o], "layers = 0");
    fails(&["train", "--env", "GridWorld-40x40", "--out", o], "GridWorld-40x40");
    fails(&["train", "--env", "GridWorld-16x16:onehot", "--agent", "vqc", "--out", o], "256 qubits");
    let toml = d.join("bad.toml");
    std::fs::write(&toml, "env = \"CartPole-v1\"\nepisodes = [\n").unwrap();
    fails(&["train", "--config", toml.to_str().unwrap(), "--out", o], "invalid config");
    let json = d.join("bad.json");
    std::fs::write(&json, "{\"format\": \"decohere-checkpoint/1\", ").unwrap();
    fails(&["eval", "--checkpoint", json.to_str().unwrap()], "not valid JSON");
    std::fs::write(&json, "{\"format\": \"other/9\"}").unwrap();
    fails(&["eval", "--checkpoint", json.to_str().unwrap()], "other/9");
    fails(&["eval", "--checkpoint", d.join("missing.json").to_str().unwrap()], "missing.json");
    assert!(!out.exists(), "a failed run must not leave files");
    // A valid checkpoint with the wrong observation.
    let ck = d.join("ck");
    ok(&[
        "train",
        "--preset",
        "smoke",
        "--episodes",
        "1",
        "--eval-episodes",
        "1",
        "--out",
        ck.to_str().unwrap(),
        "--quiet",
    ]);
    let c = ck.join("checkpoint.json");
    fails(&["q-values", "--checkpoint", c.to_str().unwrap(), "--obs", "1,2"], "--obs has 2 values");
    fails(&["q-values", "--checkpoint", c.to_str().unwrap(), "--obs", "0,0,0,0", "--noise", "-1"], "p = -1");
    fails(&["eval", "--checkpoint", c.to_str().unwrap(), "--env", "CartPole-v1"], "CartPole-v1");
    // A checkpoint whose arrays do not match its model.
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&c).unwrap()).unwrap();
    v["params"]["w"] = serde_json::json!([1.0]);
    std::fs::write(&json, v.to_string()).unwrap();
    fails(&["eval", "--checkpoint", json.to_str().unwrap()], "params.w");
    fails(&["sweep", "--preset", "nope", "--out", o], "unknown sweep preset 'nope'");
    fails(&["sweep", "--preset", "tiny", "--shard", "3/2", "--out", o], "--shard '3/2'");
    // Refused values are quoted with their line breaks escaped: still one line (ours and clap's messages).
    fails(&["train", "--preset", "smoke", "--estimator", "shots:\n1", "--out", o], "shots:\\n1");
    fails(&["train", "--env", "CartPole\r\n-v1", "--out", o], "CartPole\\r\\n-v1");
    fails(&["train", "--preset", "sm\noke", "--out", o], "sm\\noke");
    fails(&["train", "--preset", "smoke", "--episodes", "1\n2", "--out", o], "1\\n2");
}

fn sweep(dir: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["sweep", "--preset", "tiny", "--quiet", "--out", dir.to_str().unwrap()];
    a.extend_from_slice(extra);
    run(&a)
}

fn runs(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("runs.jsonl")).unwrap()
}

/// Cells a sweep directory has executed: `timings.jsonl` gains one complete line per executed cell and is
/// never de-duplicated (`runs.jsonl` is, so its lines cannot tell a re-run from a skipped cell).
fn executed(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("timings.jsonl")).unwrap_or_default().matches('\n').count()
}

#[test]
fn sweep_writes_parseable_results_and_is_independent_of_jobs() {
    let d = tmp("sweep");
    let (a, b) = (d.join("j1"), d.join("j2"));
    assert!(sweep(&a, &["--jobs", "1"]).status.success());
    assert!(sweep(&b, &["--jobs", "2"]).status.success());
    assert_eq!(runs(&a), runs(&b), "--jobs must not change results");
    let lines: Vec<serde_json::Value> = runs(&a).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    // 1 quantum task × 2 p × 2 seeds + 1 reference task × 2 seeds.
    assert_eq!(lines.len(), 6);
    let csv = std::fs::read_to_string(a.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3);
    assert!(std::fs::read_to_string(a.join("summary.md")).unwrap().contains("| smoke |"));
    let plots: Vec<_> = std::fs::read_dir(a.join("plots")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(plots.iter().any(|p| p.to_string_lossy() == "solved-FrozenLake-v1.png"), "{plots:?}");
    assert!(plots.iter().any(|p| p.to_string_lossy().starts_with("curves-")));
    assert_eq!(executed(&a), 6);
    // Running again executes nothing and changes nothing.
    assert!(sweep(&a, &["--jobs", "2"]).status.success());
    assert_eq!(executed(&a), 6, "a finished sweep must not re-run its cells");
    assert_eq!(runs(&a), runs(&b));
    // Both invocations are in the provenance table, finished (each also wrote a start line).
    let prov = provenance_rows(&a);
    assert_eq!(prov.len(), 2, "{prov:?}");
    assert!(prov.iter().all(|r| !r.contains("no end recorded") && r.contains("--jobs")), "{prov:?}");
    assert_eq!(std::fs::read_to_string(a.join("provenance.jsonl")).unwrap().lines().count(), 4);
}

/// The rows of summary.md's provenance table.
fn provenance_rows(dir: &Path) -> Vec<String> {
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    let section = md.split("## Provenance").nth(1).expect("a provenance section").to_string();
    section.lines().filter(|l| l.starts_with("| sweep |") || l.starts_with("| merge |")).map(String::from).collect()
}

#[test]
fn sharded_then_merged_equals_unsharded() {
    let d = tmp("shard");
    let whole = d.join("whole");
    assert!(sweep(&whole, &[]).status.success());
    let parts: Vec<PathBuf> = (1..=3).map(|k| d.join(format!("part{k}"))).collect();
    for (k, p) in parts.iter().enumerate() {
        assert!(sweep(p, &["--shard", &format!("{}/3", k + 1)]).status.success());
    }
    let merged = d.join("merged");
    let mut args = vec!["merge", "--out", merged.to_str().unwrap()];
    args.extend(parts.iter().map(|p| p.to_str().unwrap()));
    ok(&args);
    assert_eq!(runs(&merged), runs(&whole));
    assert_eq!(
        std::fs::read_to_string(merged.join("summary.csv"))
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').map(|x| x.0).unwrap_or(l).to_string())
            .collect::<Vec<_>>(),
        std::fs::read_to_string(whole.join("summary.csv"))
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').map(|x| x.0).unwrap_or(l).to_string())
            .collect::<Vec<_>>(),
        "summaries equal up to wall time"
    );
}

#[test]
fn killed_sweep_resumes_to_the_same_results() {
    let d = tmp("kill");
    let whole = d.join("whole");
    assert!(sweep(&whole, &["--jobs", "1"]).status.success());
    let killed = d.join("killed");
    let mut child = bin()
        .args(["sweep", "--preset", "tiny", "--quiet", "--jobs", "1", "--out", killed.to_str().unwrap()])
        .spawn()
        .unwrap();
    // Wait for a first finished cell, then kill mid-sweep.
    let start = std::time::Instant::now();
    while std::fs::read_to_string(killed.join("runs.jsonl")).map(|s| s.lines().count()).unwrap_or(0) < 1 {
        assert!(start.elapsed().as_secs() < 120, "no cell finished");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // Simulate a kill in the middle of a write: a truncated last line.
    let mut partial = std::fs::read_to_string(killed.join("runs.jsonl")).unwrap();
    let done_before = partial.lines().count();
    partial.push_str("{\"key\":{\"task\":\"smo");
    std::fs::write(killed.join("runs.jsonl"), partial).unwrap();
    let executed_before = executed(&killed);
    assert!(sweep(&killed, &["--jobs", "2"]).status.success());
    assert_eq!(runs(&killed), runs(&whole));
    assert!(done_before >= 1);
    // The resumed run executed exactly the cells without a result line, none of the finished ones.
    assert_eq!(executed(&killed) - executed_before, 6 - done_before, "resume re-ran finished cells");
    // The killed invocation left its start line: the summary names it, with its command, as killed.
    let prov = provenance_rows(&killed);
    assert_eq!(prov.len(), 2, "{prov:?}");
    assert!(prov[0].contains("killed (no end recorded)") && prov[0].contains("--jobs 1"), "{prov:?}");
    assert!(!prov[1].contains("no end recorded") && prov[1].contains("--jobs 2"), "{prov:?}");
}

/// Policy-gradient checkpoints through the binary: a softmax policy prints probabilities, a Gaussian one
/// (continuous PPO on Pendulum-v1) its mean and log-std over the environment's torques, both restore for
/// `eval`; and the policy-gradient bad inputs are one line, exit 2.
#[test]
fn policy_checkpoints_round_trip_and_bad_policy_input_is_refused() {
    let d = tmp("policy");
    let short = ["--episodes", "2", "--eval-episodes", "1", "--quiet", "--out"];
    let r = d.join("reinforce");
    ok(&[&["train", "--preset", "seed002-reinforce-mlp"], &short[..], &[r.to_str().unwrap()]].concat());
    let rc = r.join("checkpoint.json");
    let p: serde_json::Value =
        serde_json::from_str(&ok(&["policy", "--checkpoint", rc.to_str().unwrap(), "--obs", "0.01,-0.02,0.03,0"]))
            .unwrap();
    let probs: Vec<f64> = p["probabilities"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(probs.len(), 2, "{p}");
    assert!((probs.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p}");
    assert!(p.get("value").is_none() && p.get("mean").is_none(), "REINFORCE has no critic: {p}");
    // Seed 002 evaluates by sampling the policy: `--sample`, reproducible by its seed.
    let sampled = ["eval", "--checkpoint", rc.to_str().unwrap(), "--episodes", "3", "--sample", "--seed", "2"];
    let e: serde_json::Value = serde_json::from_str(&ok(&sampled)).unwrap();
    assert_eq!(e["actions"], "sampled", "{e}");
    assert_eq!(ok(&sampled), ok(&sampled));

    let g = d.join("pendulum");
    ok(&[&["train", "--preset", "pendulum-ppo"], &short[..], &[g.to_str().unwrap()]].concat());
    let gc = g.join("checkpoint.json");
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&gc).unwrap()).unwrap();
    let stored = c["algo_state"]["log_std"].as_array().unwrap()[0].as_f64().unwrap();
    let p: serde_json::Value =
        serde_json::from_str(&ok(&["policy", "--checkpoint", gc.to_str().unwrap(), "--obs", "1,0,0"])).unwrap();
    assert_eq!(p["mean"].as_array().unwrap().len(), 1, "{p}");
    assert!(p.get("probabilities").is_none() && p["value"].is_number(), "{p}");
    // The policy acts in [−1, 1], mapped onto Pendulum's ±2: σ doubles, log σ gains ln 2.
    let log_std = p["log_std"].as_array().unwrap()[0].as_f64().unwrap();
    assert!((log_std - (stored + std::f64::consts::LN_2)).abs() < 1e-12, "{p} vs stored {stored}");
    let e: serde_json::Value =
        serde_json::from_str(&ok(&["eval", "--checkpoint", gc.to_str().unwrap(), "--episodes", "2"])).unwrap();
    assert_eq!(e["report"]["mean_length"], 200.0, "Pendulum never terminates: {e}");

    let o = d.join("never");
    let o = o.to_str().unwrap();
    for algo in ["dqn", "reinforce", "a2c"] {
        fails(
            &["train", "--env", "Pendulum-v1", "--algo", algo, "--out", o],
            &format!("--algo {algo} learns discrete actions, but Pendulum-v1 has action space Box(-2, 2, (1,))"),
        );
    }
    fails(&["train", "--preset", "pendulum-ppo", "--epochs", "0", "--out", o], "epochs");
    fails(&["train", "--preset", "pendulum-ppo", "--n-steps", "5001", "--out", o], "n_steps = 5001");
    fails(&["train", "--preset", "pendulum-ppo", "--algo", "ppo2", "--out", o], "unknown algorithm 'ppo2'");
    fails(&["eval", "--checkpoint", gc.to_str().unwrap(), "--env", "CartPole-v1"], "action space");
    fails(&["eval", "--checkpoint", rc.to_str().unwrap(), "--env", "Pendulum-v1"], "action space");
    fails(&["policy", "--checkpoint", gc.to_str().unwrap(), "--obs", "1,0"], "--obs has 2 values");
    // A tampered log-std is named.
    let mut v = c.clone();
    v["algo_state"]["log_std"] = serde_json::json!([0.1, 0.2]);
    let bad = d.join("bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    fails(&["policy", "--checkpoint", bad.to_str().unwrap(), "--obs", "1,0,0"], "log_std has 2 values");
    assert!(!Path::new(o).exists(), "a failed run must not leave files");
}

/// C51 trains from the command line (an MLP's logits; a VQC under its categorical head), its checkpoint
/// evaluates and answers Q-values, and its bad inputs are one line with exit 2: atoms < 2, v_min ≥ v_max,
/// α < 0, β outside [0, 1], more layers than compiled.
#[test]
fn c51_trains_checkpoints_and_refuses_bad_hyperparameters() {
    let d = tmp("c51");
    for (model, extra) in [("mlp", &["--hidden", "16,16"][..]), ("vqc", &["--layers", "2"][..])] {
        let out = d.join(model);
        let o = out.to_str().unwrap();
        let mut args = vec!["train", "--env", "CartPole-v1", "--algo", "c51", "--model", model];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--episodes", "3", "--v-min", "0", "--v-max", "100", "--prioritized", "--out", o]);
        args.extend_from_slice(&["--quiet", "--eval-episodes", "2"]);
        let s: serde_json::Value = serde_json::from_str(ok(&args).trim()).unwrap();
        assert_eq!(s["episodes_trained"], 3, "{model}");
        let ck = out.join("checkpoint.json");
        let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&ck).unwrap()).unwrap();
        assert_eq!(c["algo"], "c51");
        assert_eq!(c["algo_state"]["support"], serde_json::json!([51.0, 0.0, 100.0]));
        assert_eq!(c["algo_state"].get("categorical_head").is_some(), model == "vqc");
        let q = ok(&["q-values", "--checkpoint", ck.to_str().unwrap(), "--obs", "0.01,0.02,0.03,0.04"]);
        let q: serde_json::Value = serde_json::from_str(q.trim()).unwrap();
        let qv = q["q_values"].as_array().unwrap();
        assert_eq!(qv.len(), 2, "{model}: one mean return per action");
        assert!(qv.iter().all(|v| (0.0..=100.0).contains(&v.as_f64().unwrap())), "{model}: {qv:?}");
        ok(&["eval", "--checkpoint", ck.to_str().unwrap(), "--episodes", "1"]);
    }
    let c51 = ["train", "--preset", "seed001-acrobot-c51", "--episodes", "1", "--quiet"];
    let with = |extra: &[&'static str]| [&c51[..], extra].concat();
    fails(&with(&["--atoms", "1"]), "atoms = 1 is not allowed: atoms must be an integer in 2..=101");
    fails(&with(&["--v-min", "0", "--v-max", "0"]), "v_max = 0 is not allowed: v_max must be finite and > v_min");
    fails(&with(&["--per-alpha", "-0.5"]), "alpha = -0.5 is not allowed");
    fails(&with(&["--per-beta", "1.5"]), "beta_start = 1.5 is outside the allowed range [0, 1]");
    fails(&with(&["--loss", "mse"]), "--loss does not apply to --algo c51");
    fails(
        &["train", "--preset", "seed001-acrobot-vqc", "--layers", "15", "--episodes", "1", "--quiet"],
        "layers = 15 is not allowed: use 1..=14",
    );
    fails(
        &["train", "--preset", "seed001-acrobot-vqc", "--atoms", "11", "--quiet"],
        "--atoms does not apply to --algo dqn",
    );
}
