//! `PauliString::parse` on arbitrary text never panics, and whatever it accepts prints (Display) to a string
//! that parses back to the same value and prints the same again. Raw masks print and re-parse too.
#![no_main]

use decohere_core::sim::pauli::MAX_PAULI_QUBITS;
use decohere_core::PauliString;
use libfuzzer_sys::fuzz_target;

fn roundtrip(p: PauliString, origin: &dyn core::fmt::Debug) {
    let text = p.to_string();
    let back = PauliString::parse(&text);
    assert_eq!(back, Ok(p), "{origin:?} printed as {text:?}, which parses to {back:?}");
    assert_eq!(back.unwrap().to_string(), text, "printing is not canonical for {origin:?}");
    let mut buf = [0u8; 3 * MAX_PAULI_QUBITS];
    assert_eq!(p.write_to(&mut buf), text, "write_to and Display differ for {origin:?}");
    assert!(p.min_qubits() <= MAX_PAULI_QUBITS);
}

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = core::str::from_utf8(data) {
        if let Ok(p) = PauliString::parse(s) {
            roundtrip(p, &s);
        }
    }
    // The first eight bytes as raw (x, z) masks: every value prints and re-parses.
    if data.len() >= 8 {
        let x = u32::from_le_bytes(data[0..4].try_into().unwrap());
        let z = u32::from_le_bytes(data[4..8].try_into().unwrap());
        roundtrip(PauliString { x, z }, &(x, z));
    }
});
