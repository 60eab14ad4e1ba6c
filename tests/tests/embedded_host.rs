//! The Cortex-M4F firmwares (`tests/embedded-cortex-m`) checked against the host.
//!
//! `tests/embedded-cortex-m/run.sh` runs each firmware on QEMU's mps2-an386, saves what it printed and points
//! `DECOHERE_EMBEDDED_OUTPUT` (the DQN firmware) and `DECOHERE_EMBEDDED_REINFORCE_OUTPUT` (the REINFORCE
//! firmware) at those files; then the host repeats the firmware's work with the same code (`scenario.rs` and
//! `chain.rs` are compiled into this test from the demo's source) and the same parameters (read here from
//! `agent.json` with serde_json, independently of the demo's build script), and every printed number must
//! equal the host's bit for bit: the trained agent's 64 Q-values without and with noise and its greedy walk;
//! every episode of the two DQN agents that learn the lake on the device (noiseless and under
//! `depolarize(0.0015)`), the episode each solved it, its learned walk and its 96 parameters; every episode,
//! policy and parameter of the two REINFORCE runs. The defmt builds print the same lines (decoded by
//! `defmt-print`), so the same checks read them.
//!
//! Bit for bit, because the core's maths is the libm crate's on every target (`decohere_core::Real`): the
//! host's f32 computes sin, cos and tanh exactly as the Cortex-M does. (Before that, the host's came from
//! the platform's C library, and Adam — which divides by the root of the squared gradients — grew its
//! last-bit differences into a 5e-4 drift of the trained parameters over 300 steps.)
//!
//! The QEMU comparisons are `#[ignore]`d in a plain `cargo test` (they need the firmware's output, which
//! `run.sh` provides); the checks that need no firmware output (the lake against the runner's FrozenLake-v1,
//! the committed agent reaching the goal, the chain against the core's) always run.

#[path = "../embedded-cortex-m/src/scenario.rs"]
#[allow(dead_code)]
mod scenario;

#[path = "../embedded-cortex-m/src/chain.rs"]
#[allow(dead_code)]
mod chain;

use decohere::envs::{FrozenLake, LakeMap};
use decohere_core::{Environment, EpisodeStats, NoiseModel, Real};
use scenario::{FrozenLake4x4, QTable, Walk, ACTIONS, PARAMS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Names the file with the DQN firmware's semihosting output.
const OUTPUT_VAR: &str = "DECOHERE_EMBEDDED_OUTPUT";
/// Names the file with the REINFORCE firmware's output.
const REINFORCE_VAR: &str = "DECOHERE_EMBEDDED_REINFORCE_OUTPUT";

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

/// What one of the host's learning runs produced.
struct Run {
    /// `(episode, stats, ε after it or the greedy walk's steps after it, whether the walk solved it)`.
    episodes: Vec<(u64, EpisodeStats, f64, bool)>,
    solved: Option<u64>,
    steps: u64,
    params: Vec<f32>,
    /// The learned greedy walk (DQN) or π(right | position) (REINFORCE).
    walk: Vec<(u8, u8, u8)>,
    right: Vec<f32>,
    /// REINFORCE: the greedy walk's steps before training (0: none).
    before: usize,
}

/// The host's part (b) in scalar `T`: the firmware's model after part (a), then one fresh agent per noise
/// level in [`scenario::TRAIN_NOISE`], in order, on that same model (as the firmware does).
fn host_dqn_runs<T: Real>(params: &[f32]) -> Vec<Run> {
    let params: Vec<T> = params.iter().map(|&p| T::of(p as f64)).collect();
    let mut model = Box::new(scenario::model::<T>(NoiseModel::Noiseless).unwrap());
    scenario::trained_agent(&mut model, &params).unwrap();
    let mut runs = Vec::new();
    for p in scenario::TRAIN_NOISE {
        let mut agent = Box::new(scenario::agent(&mut model, p).unwrap());
        let mut episodes = Vec::new();
        let solved = scenario::train(&mut agent, |n, s, eps, goal| episodes.push((n, *s, eps, goal))).unwrap();
        let walk = scenario::agent_walk(&mut agent).unwrap();
        runs.push(Run {
            episodes,
            solved,
            steps: agent.steps(),
            params: agent.params().iter().map(|p| p.as_f64() as f32).collect(),
            walk: (0..walk.steps).map(|k| (walk.path[k], walk.actions[k], walk.path[k + 1])).collect(),
            right: Vec::new(),
            before: 0,
        });
    }
    runs
}

/// The host's REINFORCE runs in scalar `T`, one per noise level in [`chain::TRAIN_NOISE`].
fn host_reinforce_runs<T: Real>() -> Vec<Run> {
    chain::TRAIN_NOISE
        .iter()
        .map(|&p| {
            let mut policy = Box::new(chain::policy::<T>(p).unwrap());
            let mut agent = Box::new(chain::agent(&mut policy).unwrap());
            let before = chain::greedy_steps(&mut agent).unwrap().unwrap_or(0);
            let mut episodes = Vec::new();
            let solved = chain::train(&mut agent, |n, s, walk| episodes.push((n, *s, walk as f64, walk == 3))).unwrap();
            Run {
                episodes,
                solved,
                steps: agent.steps(),
                params: agent.params().iter().map(|p| p.as_f64() as f32).collect(),
                walk: Vec::new(),
                right: chain::right_probabilities(&mut agent).unwrap().iter().map(|p| p.as_f64() as f32).collect(),
                before,
            }
        })
        .collect()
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

#[test]
fn demo_chain_matches_the_core_tests_chain() {
    // The core's policy-gradient tests' chain (core/tests/common): right moves up, left down (not below 0),
    // reward 1 and termination at 3, truncation after 12 steps. Checked here by its rules.
    let mut env = chain::Chain::new();
    let mut obs = [0.0_f32; 2];
    Environment::<f32>::reset(&mut env, None, &mut obs).unwrap();
    assert_eq!(obs, [0.0, 0.0]);
    let s = Environment::<f32>::step(&mut env, 0, &mut obs).unwrap();
    assert_eq!((env.position(), s.reward, s.terminated, s.truncated), (0, 0.0, false, false));
    for (k, want) in [[0.0, 1.0], [1.0, 0.0], [1.0, 1.0]].iter().enumerate() {
        let s = Environment::<f32>::step(&mut env, 1, &mut obs).unwrap();
        assert_eq!(&obs, want);
        assert_eq!(s.terminated, k == 2);
        assert_eq!(s.reward, if k == 2 { 1.0 } else { 0.0 });
    }
    assert!(Environment::<f32>::step(&mut env, 1, &mut obs).is_err(), "stepping a finished episode");
    Environment::<f32>::reset(&mut env, None, &mut obs).unwrap();
    for k in 1..=12 {
        let s = Environment::<f32>::step(&mut env, 0, &mut obs).unwrap();
        assert_eq!(s.truncated, k == 12, "step {k}");
    }
    assert!(Environment::<f32>::step(&mut env, 2, &mut obs).is_err(), "action 2 of 2");
}

/// What a firmware printed: each line's tag and its `key=value` fields (bare tokens as `_1`, `_2`, …; a
/// value may be `decimal (bits)`).
#[derive(Default)]
struct Output {
    lines: Vec<(String, BTreeMap<String, String>)>,
}

impl Output {
    fn parse(text: &str) -> Output {
        let mut out = Output::default();
        for line in text.lines().map(str::trim_end) {
            let Some((tag, rest)) = line.split_once(' ') else { continue };
            if !tag.chars().all(|c| c.is_ascii_uppercase() || c == '_') {
                continue;
            }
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
            out.lines.push((tag.to_string(), map));
        }
        out
    }

    /// Every line with this tag (and, if given, this `run=`), in order.
    fn all(&self, tag: &str, run: Option<&str>) -> Vec<&BTreeMap<String, String>> {
        self.lines
            .iter()
            .filter(|(t, m)| t == tag && run.is_none_or(|r| m.get("run").map(String::as_str) == Some(r)))
            .map(|(_, m)| m)
            .collect()
    }

    fn one(&self, tag: &str, run: Option<&str>) -> &BTreeMap<String, String> {
        match self.all(tag, run).as_slice() {
            [m] => m,
            other => panic!("expected one {tag} line (run {run:?}), found {}", other.len()),
        }
    }

    /// Fails on an ERROR or PANIC line or a RESULT other than ok.
    fn check_result(&self) {
        for tag in ["ERROR", "PANIC"] {
            let bad = self.all(tag, None);
            assert!(bad.is_empty(), "the firmware reported {tag}: {bad:?}");
        }
        assert_eq!(field(self.one("RESULT", None), "_1"), "ok", "the firmware reported failure");
        // The device's own budget check (static data + the stack's peak), which its exit status also carries.
        let stack = self.all("STACK", None).last().copied().expect("a final STACK line");
        assert!(int(stack, "ram") <= int(stack, "budget"), "over the RAM budget: {stack:?}");
        assert!(int(stack, "ram") > int(stack, "peak"), "RAM without the static data: {stack:?}");
    }
}

fn field(m: &BTreeMap<String, String>, k: &str) -> String {
    m.get(k).unwrap_or_else(|| panic!("no {k}= in {m:?}")).clone()
}

fn num(m: &BTreeMap<String, String>, k: &str) -> f32 {
    let v = field(m, k);
    value(&v, &v)
}

fn int(m: &BTreeMap<String, String>, k: &str) -> u64 {
    field(m, k).parse().unwrap_or_else(|e| panic!("{k} in {m:?}: {e}"))
}

/// Reads `decimal (hex bits)`: the bits are exact; the decimal must agree with them (the semihosting build
/// prints 9 digits, the defmt decoder the shortest round-trip decimal).
fn value(text: &str, line: &str) -> f32 {
    let (decimal, bits) = text.split_once(" (").unwrap_or_else(|| panic!("no bits in {line:?}"));
    let bits = u32::from_str_radix(bits.trim_end_matches(')'), 16).unwrap_or_else(|e| panic!("{line:?}: {e}"));
    let x = f32::from_bits(bits);
    let d: f64 = decimal.parse().unwrap_or_else(|e| panic!("{line:?}: {e}"));
    assert!((d - x as f64).abs() <= 1e-7 * (x as f64).abs().max(1e-30), "{line:?}: {d} vs bits {x}");
    x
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

/// The firmware output file a variable names; without the variable the test fails rather than pass having
/// compared nothing.
fn firmware_output(var: &str) -> Output {
    let Some(path) = std::env::var_os(var) else {
        panic!("{var} is not set: tests/embedded-cortex-m/run.sh runs the firmware and sets it");
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", Path::new(&path).display()));
    Output::parse(&text)
}

/// The firmwares' `run=` names, one per noise level they train at.
const RUNS: [&str; 2] = ["clean", "noisy"];

/// The printed greedy walk `run` against the host's `(from, action, to)` steps; its WALK_END line.
fn check_walk<'a>(out: &'a Output, run: &str, host: &[(u8, u8, u8)]) -> &'a BTreeMap<String, String> {
    let walk = out.all("WALK", Some(run));
    assert_eq!(walk.len(), host.len(), "{run}: greedy walk length");
    for (k, (m, (s, a, next))) in walk.iter().zip(host).enumerate() {
        assert_eq!(
            (int(m, "step"), int(m, "s"), int(m, "a"), int(m, "next")),
            (k as u64, *s as u64, *a as u64, *next as u64),
            "{run}: greedy walk step {k}"
        );
    }
    let end = out.one("WALK_END", Some(run));
    assert_eq!(int(end, "steps"), host.len() as u64, "{run}: greedy walk length");
    end
}

/// One learning run's printed episodes, solution, walk or policy and parameters against the host's.
fn check_run(out: &Output, run: &str, host: &Run, dqn: bool, agree: &mut Agreement) {
    let printed = out.all("EP", Some(run));
    assert_eq!(printed.len(), host.episodes.len(), "run {run}: number of training episodes");
    for (m, (n, s, extra, goal)) in printed.iter().zip(&host.episodes) {
        let what = format!("run {run}, episode {n}");
        assert_eq!(int(m, "n"), *n, "{what}");
        assert_eq!(int(m, "steps"), s.steps as u64, "{what}: steps");
        assert_eq!(int(m, "updates"), s.updates as u64, "{what}: updates");
        agree.check("episode returns", format!("{what}: return"), num(m, "return"), s.episode_return as f32);
        agree.check("episode mean losses", format!("{what}: mean loss"), num(m, "loss"), s.mean_loss as f32);
        if dqn {
            agree.check("epsilon", format!("{what}: epsilon"), num(m, "eps"), *extra as f32);
            assert_eq!(int(m, "goal"), *goal as u64, "{what}: greedy walk reached the goal");
        } else {
            assert_eq!(int(m, "walk"), *extra as u64, "{what}: greedy walk steps");
        }
    }
    let solved = out.one("SOLVED", Some(run));
    assert_eq!(int(solved, "episodes"), host.solved.unwrap_or(0), "run {run}: the episode that solved it");
    assert!(host.solved.is_some(), "run {run} did not solve its task on the host either");
    assert_eq!(int(solved, "steps"), host.steps, "run {run}: environment steps");
    // What training took on the device, counted by SysTick under `-icount shift=0`: only the target knows it,
    // but it must be there, in instructions, for the README's figures.
    assert_eq!(field(solved, "unit"), "instructions", "run {run}: run.sh runs QEMU with -icount shift=0");
    assert!(int(solved, "count") > 0, "run {run}: no instruction count");
    if dqn {
        let end = check_walk(out, run, &host.walk);
        assert_eq!(int(end, "goal"), 1, "run {run}: the learned walk reached the goal");
        assert_eq!(host.walk.last().map(|w| w.2), Some(15), "run {run}: the learned walk ends on the goal");
    } else {
        assert_eq!(int(out.one("LEARN", Some(run)), "walk"), host.before as u64, "run {run}: walk before training");
        let right = out.all("RIGHT", Some(run));
        assert_eq!(right.len(), host.right.len(), "run {run}: policy lines");
        for (m, want) in right.iter().zip(&host.right) {
            let s = int(m, "s");
            agree.check("policies", format!("run {run}: π(right | {s})"), num(m, "_1"), *want);
        }
    }
    let params = out.all("P", Some(run));
    assert_eq!(params.len(), host.params.len(), "run {run}: learned parameters printed");
    for (i, (m, want)) in params.iter().zip(&host.params).enumerate() {
        assert_eq!(int(m, "i"), i as u64);
        agree.check("learned parameters", format!("run {run}: parameter {i}"), num(m, "_1"), *want);
    }
}

/// Ignored in a plain `cargo test`, which has no firmware output to compare; `run.sh` runs the firmware,
/// sets the variable and runs this with `--include-ignored`.
#[test]
#[ignore = "needs the firmware's QEMU output: tests/embedded-cortex-m/run.sh runs it"]
fn qemu_output_matches_the_host() {
    let out = firmware_output(OUTPUT_VAR);
    out.check_result();
    assert_eq!(int(out.one("AGENT", None), "params"), PARAMS as u64);

    // (a) The trained agent, against the host's f32.
    let params = agent_params();
    let (table, walk, noisy) = host_tables::<f32>(&params);
    let mut agree = Agreement::default();
    for (tag, host) in [("Q", &table), ("QN", &noisy)] {
        let printed = out.all(tag, None);
        assert_eq!(printed.len(), 16 * ACTIONS, "{tag} lines");
        for m in printed {
            let (s, a) = (int(m, "s") as usize, int(m, "a") as usize);
            let kind = if tag == "Q" { "Q-values without noise" } else { "Q-values under noise" };
            agree.check(kind, format!("{tag} s={s} a={a}"), num(m, "_1"), host[s][a]);
        }
    }
    let steps: Vec<_> = (0..walk.steps).map(|k| (walk.path[k], walk.actions[k], walk.path[k + 1])).collect();
    let end = check_walk(&out, "trained", &steps);
    assert_eq!(int(end, "goal"), 1, "the firmware's greedy walk did not reach the goal");
    assert!(walk.reached_goal);
    agree.check("walk return", "walk return".into(), num(end, "return"), walk.episode_return);

    // (b) The agents that learned on the device, repeated on the host with the same seed.
    let runs = host_dqn_runs::<f32>(&params);
    for ((run, host), p) in RUNS.iter().zip(&runs).zip(scenario::TRAIN_NOISE) {
        let learn = out.one("LEARN", Some(run));
        assert_eq!(int(learn, "p"), (p * 1e6) as u64, "run {run}: noise");
        assert_eq!(int(learn, "seed"), scenario::TRAIN_SEED);
        check_run(&out, run, host, true, &mut agree);
    }
    let stack = out.all("STACK", None).last().copied().expect("a STACK line");
    println!(
        "Cortex-M output vs host: {} values compared — 128 Q-values, a {}-step greedy walk; learned on the device: {}; \
         peak stack {} bytes",
        agree.compared,
        walk.steps,
        runs.iter()
            .enumerate()
            .map(|(r, h)| format!(
                "p = {} solved after {} episodes ({} steps)",
                scenario::TRAIN_NOISE[r],
                h.solved.unwrap_or(0),
                h.steps
            ))
            .collect::<Vec<_>>()
            .join(", "),
        field(stack, "peak")
    );
    agree.report();
}

/// The REINFORCE firmware's output against the host's two runs.
#[test]
#[ignore = "needs the firmware's QEMU output: tests/embedded-cortex-m/run.sh runs it"]
fn qemu_reinforce_output_matches_the_host() {
    let out = firmware_output(REINFORCE_VAR);
    out.check_result();
    let mut agree = Agreement::default();
    let runs = host_reinforce_runs::<f32>();
    for ((run, host), p) in RUNS.iter().zip(&runs).zip(chain::TRAIN_NOISE) {
        let learn = out.one("LEARN", Some(run));
        assert_eq!(int(learn, "p"), (p * 1e6) as u64, "run {run}: noise");
        assert_eq!(int(learn, "seed"), chain::TRAIN_SEED);
        check_run(&out, run, host, false, &mut agree);
        println!(
            "REINFORCE run {run} (p = {p}): greedy walk {} steps before training, solved after {} episodes",
            host.before,
            host.solved.unwrap_or(0)
        );
    }
    println!("REINFORCE Cortex-M output vs host: {} values compared", agree.compared);
    agree.report();
}
