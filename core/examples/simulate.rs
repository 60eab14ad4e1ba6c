//! The README's simulator example: the 4-qubit re-uploading circuit under Cirq-convention depolarizing noise.
//! Run with `cargo run -p decohere-core --example simulate`.

use decohere_core::{Channel, DensityMatrix, Encoding, NoiseModel, PauliString, QuantumState, Reupload};

fn main() -> Result<(), decohere_core::Error> {
    // The 4-qubit, 5-layer re-uploading circuit: 43 moments, Cirq's structure.
    let circuit = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh }.build::<f64, 128>()?;
    let params = vec![0.1; circuit.param_len()]; // λ (20) then θ (72)
    let obs = [0.3, -0.2, 0.05, 0.4]; // one input per qubit
    for p in [0.0, 0.0015, 0.003, 0.01] {
        // = cirq.Circuit.with_noise(cirq.depolarize(p))
        let noise = NoiseModel::PerMoment(Channel::depolarize(p)?);
        let mut rho = DensityMatrix::<f64, 16>::new();
        circuit.run_density(&mut rho, &params, &obs, &noise)?;
        let z0z1 = rho.expectation(&PauliString::parse("Z0Z1")?)?;
        println!("p = {:5.2} %: <Z0Z1> = {z0z1:+.6}, purity {:.4}", p * 100.0, rho.purity());
    }
    Ok(())
}
