//! Every random stream of a run derives from its one seed; the salts that separate the streams are named
//! here, once. Changing a value changes every result, so each is fixed as first published.

/// Odd 64-bit constant (2⁶⁴/φ, SplitMix64's increment) that scatters consecutive run seeds before salting.
pub const ENV_SEED_MULTIPLIER: u64 = 0x9e37_79b9_7f4a_7c15;
/// Salt of the training environment's stream, so it is not the agent's stream for the same seed.
pub const ENV_SALT: u64 = 0x0e11;
/// Salt of the final evaluation environment (and of `decohere eval`): greedy episodes start from states
/// training never drew.
pub const EVAL_ENV_SALT: u64 = 0xe7a1;
/// Salt of the environment the greedy stop rule checks on, apart from both training and final evaluation.
pub const STOP_CHECK_ENV_SALT: u64 = 0xc4ec;
/// Salt of the RNG behind one-off queries of a trained agent (`q-values`' expectations), so a query never
/// advances the stream training and evaluation draw from.
pub const QUERY_RNG_SALT: u64 = 0x5eed_0f9e;

/// The training environment's seed, decorrelated from the agent's.
pub fn env_seed(seed: u64) -> u64 {
    seed.wrapping_mul(ENV_SEED_MULTIPLIER) ^ ENV_SALT
}

/// The evaluation environment's seed.
pub fn eval_env_seed(seed: u64) -> u64 {
    env_seed(seed) ^ EVAL_ENV_SALT
}

/// The stop rule's check environment's seed.
pub fn stop_check_env_seed(seed: u64) -> u64 {
    env_seed(seed) ^ STOP_CHECK_ENV_SALT
}

/// The query RNG's seed.
pub fn query_rng_seed(seed: u64) -> u64 {
    seed ^ QUERY_RNG_SALT
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_keep_their_published_values() {
        // Results of earlier sweeps depend on these exact numbers.
        assert_eq!(env_seed(0), 0x0e11);
        assert_eq!(env_seed(1), 0x9e37_79b9_7f4a_7c15 ^ 0x0e11);
        assert_eq!(eval_env_seed(3), env_seed(3) ^ 0xe7a1);
        assert_eq!(stop_check_env_seed(3), env_seed(3) ^ 0xc4ec);
        assert_eq!(query_rng_seed(7), 7 ^ 0x5eed_0f9e);
    }
}
