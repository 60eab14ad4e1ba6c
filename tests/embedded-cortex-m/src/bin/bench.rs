//! decohere-core on a Cortex-M4F (QEMU's mps2-an386), the instruction-count firmware: how many instructions
//! one forward pass, one forward-and-gradient pass and one DQN update of the FrozenLake VQC (4 qubits,
//! 5 layers, 96 parameters, f32, the reference engines the other firmwares use) take, noiseless (exact
//! statevector) and under per-moment `depolarize(0.0015)` (exact density matrix). Run under
//! `qemu-system-arm … -icount shift=0` (run.sh does), where SysTick counts one tick per 40 instructions
//! ([`clock`]); a calibration loop of a known instruction count checks that first. Built with `stm32f4` for a
//! board, the counts are core clock cycles and the calibration only informs (a taken branch costs more than
//! one cycle).
//!
//! ```text
//! CALIBRATE expected=<instructions> measured=<n> unit=<instructions|cycles>
//! ICOUNT what=<forward|gradient|update> p=<p·10⁶> count=<n> unit=<instructions|cycles> [batch=<b>]
//! STACK part=bench peak=<bytes>, STACK peak=<bytes> painted=<bytes> ram=<bytes> budget=<bytes>, RESULT ok|fail
//! ```

#![no_std]
#![no_main]

use decohere_core::Model as _;
use decohere_core::NoiseModel;
use decohere_embedded_cortex_m::clock;
use decohere_embedded_cortex_m::scenario::{self, FrozenLake4x4, Model, ACTIONS, PARAMS, QUBITS};
use decohere_embedded_cortex_m::{say, stack};

/// Iterations of the calibration loop (two instructions each, plus one to load the count).
const LOOP: u32 = 1_000_000;

decohere_embedded_cortex_m::firmware!(run);

/// `LOOP` iterations of `subs; bne`: 2·LOOP + 1 instructions.
#[inline(never)]
fn calibration_loop() {
    // SAFETY: touches only the scratch register it declares.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) LOOP => _,
            options(nomem, nostack),
        )
    };
}

fn run() -> decohere_core::Result<bool> {
    let ((), measured) = clock::count(calibration_loop);
    // The loop, its call and return, and the count's load.
    let expected = 2 * LOOP as u64 + 1;
    say!("CALIBRATE expected={} measured={} unit={}", expected, measured, clock::UNIT);
    let mut built = scenario::model(NoiseModel::Noiseless);
    let model = built.as_mut().map_err(|e| *e)?;
    for p in scenario::TRAIN_NOISE {
        passes(model, p)?;
        update(model, p)?;
    }
    stack::phase_done("bench");
    // Under QEMU: within two ticks and the call's few instructions of the loop's count, so -icount is on.
    Ok(cfg!(feature = "stm32f4") || measured.abs_diff(expected) <= 2 * clock::PER_TICK + 40)
}

/// One forward pass and one forward-and-gradient pass at the start state, at the agent's initial parameters.
#[inline(never)]
fn passes(model: &mut Model, p: f64) -> decohere_core::Result<()> {
    model.set_reference_engines(true);
    model.set_noise(scenario::noise(p)?)?;
    let mut params = [0.0f32; PARAMS];
    model.init(&mut params, &mut decohere_core::sim::rng::seeded(scenario::TRAIN_SEED))?;
    let mut obs = [0.0f32; QUBITS];
    FrozenLake4x4::encode(0, &mut obs);
    let mut out = [0.0f32; ACTIONS];
    let mut rng = decohere_core::sim::rng::seeded(0);
    let (r, n) = clock::count(|| model.forward(&params, &obs, &mut out, &mut rng));
    r?;
    say!("ICOUNT what=forward p={} count={} unit={}", (p * 1e6) as u32, n, clock::UNIT);
    let mut grad = [0.0f32; PARAMS];
    let (r, n) =
        clock::count(|| model.forward_vjp(&params, &obs, &mut out, &mut |_, g| g.fill(1.0), &mut grad, &mut rng));
    r?;
    say!("ICOUNT what=gradient p={} count={} unit={}", (p * 1e6) as u32, n, clock::UNIT);
    Ok(())
}

/// One DQN update (batch of 16: 16 target forwards, 16 forward-and-gradient passes, one Adam step) once the
/// replay holds enough transitions.
#[inline(never)]
fn update(model: &mut Model, p: f64) -> decohere_core::Result<()> {
    let mut built = scenario::agent(model, p);
    let agent = built.as_mut().map_err(|e| *e)?;
    let mut env = FrozenLake4x4::new();
    let batch = scenario::dqn_config().batch_size;
    while agent.replay().len() < batch {
        // The episode's own updates are not counted; the next one is.
        agent.train_episode(&mut env, None)?;
    }
    let (r, n) = clock::count(|| agent.update());
    r?;
    say!("ICOUNT what=update p={} count={} unit={} batch={}", (p * 1e6) as u32, n, clock::UNIT, batch);
    Ok(())
}
