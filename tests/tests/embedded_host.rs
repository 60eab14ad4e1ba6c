//! The Cortex-M4F demo (`tests/embedded-cortex-m`) checked against the host.
//!
//! `tests/embedded-cortex-m/run.sh` runs the firmware on QEMU's mps2-an386, saves what it printed and points
//! `DECOHERE_EMBEDDED_OUTPUT` at that file; then the host repeats the firmware's work with the same code
//! (`scenario.rs` is compiled into this test from the demo's source) and the same parameters (read here
//! from `agent.json` with serde_json, independently of the demo's build script), and every printed number
//! must agree within 1e-5: the trained agent's 64 Q-values without and with noise, its greedy walk, every
//! episode of the DQN run under `depolarize(0.0015)` and the 96 final parameters.
//!
//! Two host scalars: plain `f32`, and [`LibmF32`], an f32 whose maths is the libm crate's. On the no_std
//! target num-traits computes sin/cos/tanh with the libm crate; on the host its std feature (switched on by
//! other crates in the workspace) uses the platform's libm, which differs in the last bit now and then. That
//! is harmless for one forward pass (the f32 Q-values agree to ~2e-7), but Adam divides by the root of the
//! squared gradients, so last-bit differences in tiny gradient components become differences of a learning
//! rate's size and the f32 run drifts (~5e-4 after 300 steps). With the same libm the host reproduces the
//! target bit for bit, which is what the (b) comparison asserts; the f32 drift is printed for the record.
//!
//! Without the variable the QEMU comparison is skipped (with a note), so `cargo test --workspace` needs no
//! emulator; the checks that need no firmware output (the lake against the runner's FrozenLake-v1, the
//! committed agent reaching the goal, the two host scalars agreeing) always run.

#[path = "../embedded-cortex-m/src/scenario.rs"]
#[allow(dead_code)]
mod scenario;

use decohere::envs::{FrozenLake, LakeMap};
use decohere_core::{Environment, EpisodeStats, NoiseModel, Real};
use libm_f32::LibmF32;
use scenario::{FrozenLake4x4, QTable, Walk, ACTIONS, PARAMS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Names the file with the firmware's semihosting output.
const OUTPUT_VAR: &str = "DECOHERE_EMBEDDED_OUTPUT";
/// Largest accepted difference between a value printed by the firmware and the host's.
const TOLERANCE: f32 = 1e-5;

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

fn f32s<T: Real>(table: &QTable<T>) -> QTable<f32> {
    table.map(|row| row.map(|q| q.as_f64() as f32))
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
fn the_two_host_scalars_agree_on_the_q_values() {
    let params = agent_params();
    let (q, walk, qn) = host_tables::<f32>(&params);
    let (lq, lwalk, lqn) = host_tables::<LibmF32>(&params);
    for (a, b) in [(q, f32s(&lq)), (qn, f32s(&lqn))] {
        for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
            assert!((x - y).abs() <= TOLERANCE, "f32 {x} vs libm f32 {y}");
        }
    }
    assert_eq!(walk.path, lwalk.path);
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

/// The largest firmware–host difference seen per kind of value, and every one over [`TOLERANCE`].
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
        // NaN fails too.
        if d.is_nan() || d > TOLERANCE {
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
            "{} of {} values differ by more than {TOLERANCE:e}:\n{}",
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

    // (a) The trained agent, against both host scalars.
    let params = agent_params();
    let (table, walk, noisy) = host_tables::<f32>(&params);
    let (libm_table, _, libm_noisy) = host_tables::<LibmF32>(&params);
    let mut agree = Agreement::default();
    for (tag, host, libm) in [("Q", &table, &f32s(&libm_table)), ("QN", &noisy, &f32s(&libm_noisy))] {
        for s in 0..16 {
            for a in 0..ACTIONS {
                let got = *out.q.get(&(tag.to_string(), s, a)).unwrap_or_else(|| panic!("no {tag} s={s} a={a}"));
                let (kind, libm_kind) = if tag == "Q" {
                    ("Q-values without noise, host f32", "Q-values without noise, host libm f32")
                } else {
                    ("Q-values under noise, host f32", "Q-values under noise, host libm f32")
                };
                agree.check(kind, format!("{tag} s={s} a={a}"), got, host[s][a]);
                agree.check(libm_kind, format!("{tag} s={s} a={a}"), got, libm[s][a]);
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

    // (b) The DQN run under noise, repeated on the host with the same seed and the target's libm.
    let run = host_run::<LibmF32>(&params);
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
        agree.check("final parameters, host libm f32", format!("final parameter {i}"), out.params[&i], *host);
    }
    // For the record: the same run in the host's plain f32 (platform libm) drifts; see the module docs.
    let plain = host_run::<f32>(&params);
    let drift = plain.params.iter().zip(&run.params).map(|(a, b)| (a - b).abs()).fold(0.0_f32, f32::max);
    let same_path = plain
        .episodes
        .iter()
        .map(|e| (e.1.steps, e.1.episode_return))
        .eq(run.episodes.iter().map(|e| (e.1.steps, e.1.episode_return)));
    println!(
        "note: the same run in host f32 with the platform's libm ends {drift:e} away from it (largest parameter \
         difference; episodes {})",
        if same_path { "identical" } else { "differ" }
    );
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

/// An f32 whose maths is the libm crate's, exactly as num-traits computes it without std (the no_std
/// target's build): every `Float` method mirrors num-traits 0.2's `float_impl_libm` for f32, and the
/// arithmetic is f32's own.
mod libm_f32 {
    use core::num::FpCategory;
    use core::ops::{Add, Div, Mul, Neg, Rem, Sub};
    use num_traits::{Float, FloatConst, Num, NumCast, One, ToPrimitive, Zero};

    /// See the module.
    #[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
    pub struct LibmF32(pub f32);

    macro_rules! binary {
        ($($trait:ident $method:ident $op:tt),*) => {$(
            impl $trait for LibmF32 {
                type Output = Self;
                #[inline]
                fn $method(self, other: Self) -> Self {
                    LibmF32(self.0 $op other.0)
                }
            }
        )*};
    }
    binary!(Add add +, Sub sub -, Mul mul *, Div div /, Rem rem %);

    impl Neg for LibmF32 {
        type Output = Self;
        #[inline]
        fn neg(self) -> Self {
            LibmF32(-self.0)
        }
    }

    impl Zero for LibmF32 {
        fn zero() -> Self {
            LibmF32(0.0)
        }
        fn is_zero(&self) -> bool {
            self.0 == 0.0
        }
    }

    impl One for LibmF32 {
        fn one() -> Self {
            LibmF32(1.0)
        }
    }

    impl Num for LibmF32 {
        type FromStrRadixErr = <f32 as Num>::FromStrRadixErr;
        fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
            f32::from_str_radix(s, radix).map(LibmF32)
        }
    }

    impl ToPrimitive for LibmF32 {
        fn to_i64(&self) -> Option<i64> {
            self.0.to_i64()
        }
        fn to_u64(&self) -> Option<u64> {
            self.0.to_u64()
        }
        fn to_f32(&self) -> Option<f32> {
            Some(self.0)
        }
        fn to_f64(&self) -> Option<f64> {
            Some(self.0 as f64)
        }
    }

    impl NumCast for LibmF32 {
        fn from<N: ToPrimitive>(n: N) -> Option<Self> {
            <f32 as NumCast>::from(n).map(LibmF32)
        }
    }

    macro_rules! constants {
        ($($name:ident),*) => {$(
            fn $name() -> Self {
                LibmF32(core::f32::consts::$name)
            }
        )*};
    }

    #[allow(non_snake_case)]
    impl FloatConst for LibmF32 {
        constants!(
            E,
            FRAC_1_PI,
            FRAC_1_SQRT_2,
            FRAC_2_PI,
            FRAC_2_SQRT_PI,
            FRAC_PI_2,
            FRAC_PI_3,
            FRAC_PI_4,
            FRAC_PI_6,
            FRAC_PI_8,
            LN_10,
            LN_2,
            LOG10_E,
            LOG2_E,
            PI,
            SQRT_2,
            TAU,
            LOG10_2,
            LOG2_10
        );
    }

    /// `self.0.method(args…)` (f32's inherent methods, as num-traits forwards them).
    macro_rules! inherent {
        ($($method:ident($($arg:ident),*) -> $ret:ty;)*) => {$(
            #[inline]
            fn $method(self $(, $arg: Self)*) -> $ret {
                wrap(self.0.$method($($arg.0),*))
            }
        )*};
    }

    /// `libm::function(self.0, args…)`.
    macro_rules! libm {
        ($($function:ident as $method:ident($($arg:ident),*);)*) => {$(
            #[inline]
            fn $method(self $(, $arg: Self)*) -> Self {
                LibmF32(libm::$function(self.0 $(, $arg.0)*))
            }
        )*};
    }

    trait Wrap<T> {
        fn wrap(self) -> T;
    }
    impl Wrap<LibmF32> for f32 {
        fn wrap(self) -> LibmF32 {
            LibmF32(self)
        }
    }
    impl Wrap<bool> for bool {
        fn wrap(self) -> bool {
            self
        }
    }
    impl Wrap<FpCategory> for FpCategory {
        fn wrap(self) -> FpCategory {
            self
        }
    }
    fn wrap<T, U: Wrap<T>>(x: U) -> T {
        x.wrap()
    }

    impl Float for LibmF32 {
        fn nan() -> Self {
            LibmF32(f32::NAN)
        }
        fn infinity() -> Self {
            LibmF32(f32::INFINITY)
        }
        fn neg_infinity() -> Self {
            LibmF32(f32::NEG_INFINITY)
        }
        fn neg_zero() -> Self {
            LibmF32(-0.0)
        }
        fn min_value() -> Self {
            LibmF32(f32::MIN)
        }
        fn min_positive_value() -> Self {
            LibmF32(f32::MIN_POSITIVE)
        }
        fn epsilon() -> Self {
            LibmF32(f32::EPSILON)
        }
        fn max_value() -> Self {
            LibmF32(f32::MAX)
        }
        fn integer_decode(self) -> (u64, i16, i8) {
            Float::integer_decode(self.0)
        }
        fn fract(self) -> Self {
            LibmF32(self.0 - libm::truncf(self.0))
        }
        fn log(self, base: Self) -> Self {
            LibmF32(libm::logf(self.0) / libm::logf(base.0))
        }
        /// num-traits' `FloatCore::signum` default (used without std).
        fn signum(self) -> Self {
            if self.0.is_nan() {
                LibmF32(f32::NAN)
            } else if self.0.is_sign_negative() {
                LibmF32(-1.0)
            } else {
                LibmF32(1.0)
            }
        }
        /// num-traits' `FloatCore::powi` default (used without std): exponentiation by squaring.
        fn powi(self, n: i32) -> Self {
            let (base, exp) = if n < 0 { (LibmF32(self.0.recip()), n.wrapping_neg()) } else { (self, n) };
            num_traits::pow(base, exp as u32 as usize)
        }
        #[allow(deprecated)]
        fn abs_sub(self, other: Self) -> Self {
            LibmF32(libm::fdimf(self.0, other.0))
        }
        fn sin_cos(self) -> (Self, Self) {
            let (s, c) = libm::sincosf(self.0);
            (LibmF32(s), LibmF32(c))
        }
        fn clamp(self, min: Self, max: Self) -> Self {
            LibmF32(self.0.clamp(min.0, max.0))
        }
        inherent! {
            is_nan() -> bool;
            is_infinite() -> bool;
            is_finite() -> bool;
            is_normal() -> bool;
            is_subnormal() -> bool;
            classify() -> FpCategory;
            is_sign_positive() -> bool;
            is_sign_negative() -> bool;
            min(other) -> Self;
            max(other) -> Self;
            recip() -> Self;
            to_degrees() -> Self;
            to_radians() -> Self;
        }
        libm! {
            floorf as floor();
            ceilf as ceil();
            roundf as round();
            truncf as trunc();
            fabsf as abs();
            fmaf as mul_add(a, b);
            powf as powf(n);
            sqrtf as sqrt();
            expf as exp();
            exp2f as exp2();
            logf as ln();
            log2f as log2();
            log10f as log10();
            cbrtf as cbrt();
            hypotf as hypot(other);
            sinf as sin();
            cosf as cos();
            tanf as tan();
            asinf as asin();
            acosf as acos();
            atanf as atan();
            atan2f as atan2(other);
            expm1f as exp_m1();
            log1pf as ln_1p();
            sinhf as sinh();
            coshf as cosh();
            tanhf as tanh();
            asinhf as asinh();
            acoshf as acosh();
            atanhf as atanh();
            copysignf as copysign(sign);
        }
    }

    impl decohere_core::Real for LibmF32 {
        fn of(x: f64) -> Self {
            LibmF32(x as f32)
        }
        fn as_f64(self) -> f64 {
            self.0 as f64
        }
        fn tolerance() -> Self {
            LibmF32(1e-4)
        }
    }
}
