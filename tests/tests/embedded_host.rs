//! The Cortex-M4F demo (`tests/embedded-cortex-m`) checked against the host.
//!
//! `tests/embedded-cortex-m/run.sh` runs the firmware on QEMU's mps2-an386, saves what it printed and points
//! `DECOHERE_EMBEDDED_OUTPUT` at that file; then the host repeats the firmware's work with the same code
//! (`scenario.rs` is compiled into this test from the demo's source) and the same parameters (read here
//! from `agent.json` with serde_json, independently of the demo's build script), and every printed number
//! must equal the host's bit for bit: the trained agent's 64 Q-values without and with noise, its greedy
//! walk, every episode of the DQN run under `depolarize(0.0015)` and the 96 final parameters.
//!
//! Bit for bit, because the core's maths is the libm crate's on every target (`decohere_core::Real`): the
//! host's f32 computes sin, cos and tanh exactly as the Cortex-M does. (Before that, the host's came from
//! the platform's C library, and Adam — which divides by the root of the squared gradients — grew its
//! last-bit differences into a 5e-4 drift of the trained parameters over 300 steps.)
//!
//! The QEMU comparison is `#[ignore]`d in a plain `cargo test` (it needs the firmware's output, which
//! `run.sh` provides); the checks that need no firmware output (the lake against the runner's FrozenLake-v1,
//! the committed agent reaching the goal) always run.

#[path = "../embedded-cortex-m/src/scenario.rs"]
#[allow(dead_code)]
mod scenario;

use decohere::envs::{FrozenLake, LakeMap};
use decohere_core::{Environment, EpisodeStats, NoiseModel, Real};
use scenario::{FrozenLake4x4, QTable, Walk, ACTIONS, PARAMS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Names the file with the firmware's semihosting output.
const OUTPUT_VAR: &str = "DECOHERE_EMBEDDED_OUTPUT";

fn demo_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("embedded-cortex-m")
}

/// The committed checkpoint's parameters in the core's flat layout `[λ, θ, w]`, rounded to f32 — the same
/// numbers build.rs compiles into the firmware, read here without it.
fn agent_params() -> Vec<f32> {
    let path = demo_dir().join("agent.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let v: serde_json::Value = serde_json::from_str(&text).expect("agent.json is JSON");
    assert_eq!(v["format"], "decohere-checkpoint/1");
    assert_eq!(v["model"]["kind"], "vqc");
    assert_eq!(v["model"]["qubits"], scenario::QUBITS);
    assert_eq!(v["model"]["layers"], scenario::LAYERS);
    assert_eq!(v["model"]["encoding"], "tanh");
    assert_eq!(v["model"]["observables"], serde_json::json!(["Z0", "Z1", "Z2", "Z3"]));
    let p = &v["params"];
    let nums = |x: &serde_json::Value| -> Vec<f64> {
        let mut out = Vec::new();
        let mut stack = vec![x];
        // Depth-first in order: the nested arrays flatten row-major, as `Checkpoint::flat_params` does.
        while let Some(x) = stack.pop() {
            match x {
                serde_json::Value::Array(a) => stack.extend(a.iter().rev()),
                other => out.push(other.as_f64().expect("a number")),
            }
        }
        out
    };
    let mut flat: Vec<f64> = nums(&p["lambda"]);
    flat.extend(nums(&p["theta"]));
    flat.extend(nums(&p["w"]));
    assert_eq!(flat.len(), PARAMS);
    flat.into_iter().map(|x| x as f32).collect()
}

/// The host's part (a) in scalar `T`: a fresh model, the trained parameters, no noise and then
/// `depolarize(NOISE_P)`.
fn host_tables<T: Real>(params: &[f32]) -> (QTable<T>, Walk<T>, QTable<T>) {
    let params: Vec<T> = params.iter().map(|&p| T::of(p as f64)).collect();
    let mut model = Box::new(scenario::model::<T>(NoiseModel::Noiseless).unwrap());
    scenario::trained_agent(&mut model, &params).unwrap()
}

/// What the host's part (b) produced.
struct Run {
    episodes: Vec<(u64, EpisodeStats, f64)>,
    steps: u64,
    total_episodes: u64,
    params: Vec<f32>,
}

/// The host's part (b) in scalar `T`, on a model that has just done part (a) (as the firmware's has).
fn host_run<T: Real>(params: &[f32]) -> Run {
    let params: Vec<T> = params.iter().map(|&p| T::of(p as f64)).collect();
    let mut model = Box::new(scenario::model::<T>(NoiseModel::Noiseless).unwrap());
    scenario::trained_agent(&mut model, &params).unwrap();
    let mut agent = Box::new(scenario::agent(&mut model).unwrap());
    let mut episodes = Vec::new();
    scenario::train(&mut agent, |n, s, eps| episodes.push((n, *s, eps))).unwrap();
    Run {
        episodes,
        steps: agent.steps(),
        total_episodes: agent.episodes(),
        params: agent.params().iter().map(|p| p.as_f64() as f32).collect(),
    }
}

#[test]
fn demo_lake_matches_the_runners_frozen_lake() {
    let mut ours = FrozenLake4x4::new();
    let mut theirs = FrozenLake::new(LakeMap::Map4x4, false, 0);
    let (mut a, mut b) = ([0.0_f32; 4], [0.0_f32; 4]);
    ours.reset(None, &mut a).unwrap();
    Environment::<f32>::reset(&mut theirs, None, &mut b).unwrap();
    assert_eq!(a, b);
    for position in 0..16 {
        for action in 0..ACTIONS {
            ours.set_position(position);
            theirs.set_state(position).unwrap();
            let (x, y) = (ours.step(action, &mut a), Environment::<f32>::step(&mut theirs, action, &mut b));
            assert_eq!(x, y, "position {position}, action {action}");
            if x.is_ok() {
                assert_eq!(a, b, "observation after position {position}, action {action}");
            }
        }
    }
    // The time limit: 100 steps against the left wall.
    ours.reset(None, &mut a).unwrap();
    Environment::<f32>::reset(&mut theirs, None, &mut b).unwrap();
    for _ in 0..100 {
        assert_eq!(ours.step(0, &mut a), Environment::<f32>::step(&mut theirs, 0, &mut b));
    }
    assert_eq!(ours.step(0, &mut a), Environment::<f32>::step(&mut theirs, 0, &mut b));
}

#[test]
fn committed_agent_reaches_the_goal_in_f32() {
    let (_, walk, _) = host_tables::<f32>(&agent_params());
    assert!(walk.reached_goal, "greedy walk {:?} did not reach the goal", &walk.path[..=walk.steps]);
    assert_eq!(walk.steps, 6, "the shortest path on FrozenLake-v1 is 6 steps");
}

/// What the firmware printed, by line kind.
#[derive(Default)]
struct Output {
    fields: BTreeMap<String, Vec<BTreeMap<String, String>>>,
    /// `(tag, s, a) → value` for Q and QN lines.
    q: BTreeMap<(String, usize, usize), f32>,
    /// `i → value` for P lines.
    params: BTreeMap<usize, f32>,
}

/// Reads `decimal (hex bits)`: the bits are exact; the decimal must agree with them.
fn value(text: &str, line: &str) -> f32 {
    let (decimal, bits) = text.split_once(" (").unwrap_or_else(|| panic!("no bits in {line:?}"));
    let bits = u32::from_str_radix(bits.trim_end_matches(')'), 16).unwrap_or_else(|e| panic!("{line:?}: {e}"));
    let x = f32::from_bits(bits);
    let d: f64 = decimal.parse().unwrap_or_else(|e| panic!("{line:?}: {e}"));
    assert!((d - x as f64).abs() <= 1e-7 * (x as f64).abs().max(1e-30), "{line:?}: {d} vs bits {x}");
    x
}

fn parse(text: &str) -> Output {
    let mut out = Output::default();
    for line in text.lines().map(str::trim_end) {
        let Some((tag, rest)) = line.split_once(' ') else { continue };
        match tag {
            "Q" | "QN" => {
                let mut it = rest.splitn(3, ' ');
                let s = it.next().and_then(|x| x.strip_prefix("s=")).and_then(|x| x.parse().ok());
                let a = it.next().and_then(|x| x.strip_prefix("a=")).and_then(|x| x.parse().ok());
                let (Some(s), Some(a), Some(v)) = (s, a, it.next()) else { panic!("bad line {line:?}") };
                out.q.insert((tag.to_string(), s, a), value(v, line));
            }
            "P" => {
                let (i, v) = rest.split_once(' ').unwrap_or_else(|| panic!("bad line {line:?}"));
                let i = i.strip_prefix("i=").and_then(|x| x.parse().ok()).unwrap_or_else(|| panic!("{line:?}"));
                out.params.insert(i, value(v, line));
            }
            "AGENT" | "WALK" | "WALK_END" | "EP" | "TRAIN" | "STACK" | "RESULT" | "SIZE" | "ERROR" => {
                let mut map = BTreeMap::new();
                // `k=v` pairs; a value may be `decimal (bits)`, which the next token closes.
                let mut tokens = rest.split(' ').peekable();
                let mut bare = 0;
                while let Some(tok) = tokens.next() {
                    let (k, v) = match tok.split_once('=') {
                        Some((k, v)) => (k.to_string(), v.to_string()),
                        None => {
                            bare += 1;
                            (format!("_{bare}"), tok.to_string())
                        }
                    };
                    let v = match tokens.peek() {
                        Some(next) if next.starts_with('(') => format!("{v} {}", tokens.next().unwrap()),
                        _ => v,
                    };
                    map.insert(k, v);
                }
                out.fields.entry(tag.to_string()).or_default().push(map);
            }
            _ => {}
        }
    }
    out
}

/// The largest firmware–host difference seen per kind of value, and every value whose bits differ.
#[derive(Default)]
struct Agreement {
    worst: BTreeMap<&'static str, (f32, String)>,
    failures: Vec<String>,
    compared: usize,
}

impl Agreement {
    fn check(&mut self, kind: &'static str, what: String, target: f32, host: f32) {
        let d = (target - host).abs();
        self.compared += 1;
        let worst = self.worst.entry(kind).or_insert((0.0, String::new()));
        if d > worst.0 || worst.1.is_empty() {
            *worst = (d, what.clone());
        }
        // Bits, not a tolerance: the same code and the same libm on both sides (a NaN fails too).
        if target.to_bits() != host.to_bits() {
            self.failures
                .push(format!("{what}: Cortex-M printed {target:e}, the host computes {host:e} (|Δ| = {d:e})"));
        }
    }

    fn report(&self) {
        for (kind, (d, what)) in &self.worst {
            println!("  {kind}: largest |Δ| {d:e} ({what})");
        }
        assert!(
            self.failures.is_empty(),
            "{} of {} values differ from the host's bits:\n{}",
            self.failures.len(),
            self.compared,
            self.failures.join("\n")
        );
    }
}

/// Ignored in a plain `cargo test`, which has no firmware output to compare; `run.sh` runs the firmware,
/// sets the variable and runs this with `--include-ignored`. Without the variable it fails rather than pass
/// having compared nothing.
#[test]
#[ignore = "needs the firmware's QEMU output: tests/embedded-cortex-m/run.sh runs it"]
fn qemu_output_matches_the_host() {
    let Some(path) = std::env::var_os(OUTPUT_VAR) else {
        panic!("{OUTPUT_VAR} is not set: tests/embedded-cortex-m/run.sh runs the firmware and sets it");
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", Path::new(&path).display()));
    let out = parse(&text);
    let one = |key: &str| -> &BTreeMap<String, String> {
        match out.fields.get(key).map(Vec::as_slice) {
            Some([m]) => m,
            other => panic!("expected one {key} line, found {}", other.map_or(0, <[_]>::len)),
        }
    };
    let field = |m: &BTreeMap<String, String>, k: &str| -> String {
        m.get(k).unwrap_or_else(|| panic!("no {k}= in {m:?}")).clone()
    };
    let num = |m: &BTreeMap<String, String>, k: &str| -> f32 {
        let v = field(m, k);
        value(&v, &v)
    };
    let int = |m: &BTreeMap<String, String>, k: &str| -> u64 {
        field(m, k).parse().unwrap_or_else(|e| panic!("{k} in {m:?}: {e}"))
    };
    if let Some(errors) = out.fields.get("ERROR") {
        panic!("the firmware reported an error: {errors:?}");
    }
    assert_eq!(field(one("RESULT"), "_1"), "ok", "the firmware reported failure");
    assert_eq!(int(one("AGENT"), "params"), PARAMS as u64);

    // (a) The trained agent, against the host's f32.
    let params = agent_params();
    let (table, walk, noisy) = host_tables::<f32>(&params);
    let mut agree = Agreement::default();
    for (tag, host) in [("Q", &table), ("QN", &noisy)] {
        for (s, row) in host.iter().enumerate() {
            for (a, &want) in row.iter().enumerate() {
                let got = *out.q.get(&(tag.to_string(), s, a)).unwrap_or_else(|| panic!("no {tag} s={s} a={a}"));
                let kind = if tag == "Q" { "Q-values without noise" } else { "Q-values under noise" };
                agree.check(kind, format!("{tag} s={s} a={a}"), got, want);
            }
        }
    }
    let steps = out.fields.get("WALK").map_or(&[][..], Vec::as_slice);
    assert_eq!(steps.len(), walk.steps, "greedy walk length");
    for (k, m) in steps.iter().enumerate() {
        assert_eq!(int(m, "step"), k as u64);
        assert_eq!(int(m, "s"), walk.path[k] as u64, "walk step {k}");
        assert_eq!(int(m, "a"), walk.actions[k] as u64, "walk step {k}");
        assert_eq!(int(m, "next"), walk.path[k + 1] as u64, "walk step {k}");
    }
    let end = one("WALK_END");
    assert_eq!(int(end, "goal"), 1, "the firmware's greedy walk did not reach the goal");
    assert!(walk.reached_goal);
    agree.check("walk return", "walk return".into(), num(end, "return"), walk.episode_return);

    // (b) The DQN run under noise, repeated on the host with the same seed.
    let run = host_run::<f32>(&params);
    let printed = out.fields.get("EP").map_or(&[][..], Vec::as_slice);
    assert_eq!(printed.len(), run.episodes.len(), "number of training episodes");
    for (m, (n, s, eps)) in printed.iter().zip(&run.episodes) {
        let what = format!("episode {n}");
        assert_eq!(int(m, "n"), *n, "{what}");
        assert_eq!(int(m, "steps"), s.steps as u64, "{what}: steps");
        assert_eq!(int(m, "updates"), s.updates as u64, "{what}: updates");
        agree.check("episode returns", format!("{what}: return"), num(m, "return"), s.episode_return as f32);
        agree.check("episode mean losses", format!("{what}: mean loss"), num(m, "loss"), s.mean_loss as f32);
        agree.check("epsilon", format!("{what}: epsilon"), num(m, "eps"), *eps as f32);
    }
    let train = one("TRAIN");
    assert_eq!(int(train, "steps"), run.steps);
    assert_eq!(int(train, "episodes"), run.total_episodes);
    assert_eq!(out.params.len(), PARAMS, "final parameters printed");
    for (i, host) in run.params.iter().enumerate() {
        agree.check("final parameters", format!("final parameter {i}"), out.params[&i], *host);
    }
    let stack = out.fields.get("STACK").and_then(|v| v.last()).expect("a STACK line");
    println!(
        "Cortex-M output vs host: {} values compared — 128 Q-values, a {}-step greedy walk, {} episodes ({} steps), \
         {PARAMS} final parameters; peak stack {} bytes",
        agree.compared,
        walk.steps,
        run.episodes.len(),
        run.steps,
        field(stack, "peak")
    );
    agree.report();
}
