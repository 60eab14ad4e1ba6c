//! Puts the board's memory map (`memory-mps2-an386.x`, or `memory-stm32f407.x` with the `stm32f4` feature) on
//! the linker's search path as `memory.x` (cortex-m-rt's `link.x` includes it) and turns the committed
//! checkpoint `agent.json` (format `decohere-checkpoint/1`, written by `decohere train`) into
//! `$OUT_DIR/agent.rs`: the trained parameters as a const `f32` array in the core's flat layout
//! `[λ (L·n), θ ((L+1)·n·3), w]`, plus the model's shape, so nothing is parsed on the target.

use serde_json::Value;
use std::env;
use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;

/// What the demo is compiled for: `src/scenario.rs` has the same numbers as consts.
const QUBITS: usize = 4;
const LAYERS: usize = 5;
const ACTIONS: usize = 4;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let (defmt, stm32f4) = (feature("DEFMT"), feature("STM32F4"));
    if defmt && stm32f4 {
        panic!("features `defmt` (semihosting, QEMU) and `stm32f4` (RTT, a board) choose different defmt transports: pick one");
    }
    // The board's memory map under the name cortex-m-rt's link.x includes. Neither file is called memory.x
    // here: the linker looks for an INCLUDE in the working directory (this folder) before the search path.
    let memory = if stm32f4 { "memory-stm32f407.x" } else { "memory-mps2-an386.x" };
    fs::copy(memory, out.join("memory.x")).unwrap_or_else(|e| panic!("{memory} beside build.rs: {e}"));
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory-mps2-an386.x");
    println!("cargo:rerun-if-changed=memory-stm32f407.x");
    // `defmt_log`: the firmware logs through defmt (either transport).
    println!("cargo:rustc-check-cfg=cfg(defmt_log)");
    if defmt || stm32f4 {
        println!("cargo:rustc-cfg=defmt_log");
    }
    println!("cargo:rerun-if-changed=agent.json");
    println!("cargo:rerun-if-changed=build.rs");
    // The defmt builds: defmt's linker script keeps the interned format strings in the ELF for the decoder.
    if defmt || stm32f4 {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }

    let text = fs::read_to_string("agent.json").expect("agent.json beside build.rs (a decohere checkpoint)");
    let source = match agent_source(&text) {
        Ok(s) => s,
        Err(e) => panic!("agent.json: {e}"),
    };
    fs::write(out.join("agent.rs"), source).expect("write $OUT_DIR/agent.rs");
}

/// Whether cargo feature `name` (upper case) is on.
fn feature(name: &str) -> bool {
    env::var_os(format!("CARGO_FEATURE_{name}")).is_some()
}

fn agent_source(text: &str) -> Result<String, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
    match v["format"].as_str() {
        Some("decohere-checkpoint/1") => {}
        other => return Err(format!("format is {other:?}, expected \"decohere-checkpoint/1\"")),
    }
    let model = &v["model"];
    if model["kind"] != "vqc" {
        return Err(format!("model.kind is {}, the demo runs a VQC", model["kind"]));
    }
    let (n, l) = (model["qubits"].as_u64(), model["layers"].as_u64());
    if n != Some(QUBITS as u64) || l != Some(LAYERS as u64) {
        return Err(format!("model is {n:?} qubits × {l:?} layers; the demo is compiled for {QUBITS} × {LAYERS}"));
    }
    let encoding = match model["encoding"].as_str() {
        Some("tanh") => "Tanh",
        Some("arctan") => "Arctan",
        Some("identity") => "Identity",
        other => return Err(format!("model.encoding {other:?} is not tanh, arctan or identity")),
    };
    let observables: Vec<&str> = model["observables"]
        .as_array()
        .ok_or("model.observables is not an array")?
        .iter()
        .map(|o| o.as_str().ok_or("an observable is not a string"))
        .collect::<Result<_, _>>()?;
    // src/scenario.rs builds the model with these (the runner's default for FrozenLake).
    if observables != ["Z0", "Z1", "Z2", "Z3"] || encoding != "Tanh" {
        return Err(format!(
            "model has observables {observables:?} and encoding {encoding}; the demo is compiled for \
             [\"Z0\", \"Z1\", \"Z2\", \"Z3\"] and tanh"
        ));
    }

    let p = &v["params"];
    let num = |x: &Value, what: &str| x.as_f64().ok_or_else(|| format!("params.{what} holds a non-number"));
    let rows = |x: &Value, len: usize, what: &str| -> Result<Vec<Value>, String> {
        match x.as_array() {
            Some(a) if a.len() == len => Ok(a.clone()),
            _ => Err(format!("params.{what} must have {len} entries")),
        }
    };
    // The same order as `Checkpoint::flat_params` in the runner: λ[layer][qubit], θ[layer][qubit][rx,ry,rz], w.
    let mut flat: Vec<f64> = Vec::new();
    for layer in rows(&p["lambda"], LAYERS, "lambda")? {
        for x in rows(&layer, QUBITS, "lambda[layer]")? {
            flat.push(num(&x, "lambda")?);
        }
    }
    for layer in rows(&p["theta"], LAYERS + 1, "theta")? {
        for qubit in rows(&layer, QUBITS, "theta[layer]")? {
            for x in rows(&qubit, 3, "theta[layer][qubit]")? {
                flat.push(num(&x, "theta")?);
            }
        }
    }
    for x in rows(&p["w"], ACTIONS, "w")? {
        flat.push(num(&x, "w")?);
    }
    if flat.iter().any(|x| !x.is_finite()) {
        return Err("params contain a non-finite value".into());
    }

    let mut s = String::new();
    writeln!(s, "// Generated by build.rs from agent.json: do not edit.").unwrap();
    writeln!(s, "/// Qubits of the trained model.\npub const AGENT_QUBITS: usize = {QUBITS};").unwrap();
    writeln!(s, "/// Re-uploading layers of the trained model.\npub const AGENT_LAYERS: usize = {LAYERS};").unwrap();
    writeln!(s, "/// Input squashing of the trained model.").unwrap();
    writeln!(s, "pub const AGENT_ENCODING: decohere_core::Encoding = decohere_core::Encoding::{encoding};").unwrap();
    writeln!(s, "/// One Pauli string per action.").unwrap();
    writeln!(s, "pub const AGENT_OBSERVABLES: [&str; {ACTIONS}] = {observables:?};").unwrap();
    writeln!(s, "/// The trained parameters, `[λ, θ, w]`, each rounded from the checkpoint's f64 to f32.").unwrap();
    writeln!(s, "pub const AGENT_PARAMS: [f32; {}] = [", flat.len()).unwrap();
    for x in &flat {
        // `{:?}` of an f32 is its shortest round-trip decimal: the literal denotes exactly `x as f32`.
        writeln!(s, "    {:?}_f32,", *x as f32).unwrap();
    }
    writeln!(s, "];").unwrap();
    Ok(s)
}
