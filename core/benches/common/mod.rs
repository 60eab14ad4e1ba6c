//! What the criterion benchmarks share.

use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::{Dqn, DqnConfig, Model, Real};

/// An agent with 200 transitions in its replay buffer (updates only when asked), as the runner's benchmark.
pub fn agent<T: Real, Q: Model<T>>(q: Q) -> Box<Dqn<T, Q, 128, 4, 1000>> {
    let mut cfg = DqnConfig::TFQ;
    cfg.memory = 1000;
    cfg.train_every = u64::MAX;
    let mut a = Box::new(Dqn::<T, _, 128, 4, 1000>::new(q, cfg, 3).unwrap());
    let mut rng = seeded(2);
    for i in 0..200 {
        let s: [T; 4] = core::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
        let n: [T; 4] = core::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
        a.observe(&s, i % 2, T::one(), &n, i % 7 == 0).unwrap();
    }
    a
}
