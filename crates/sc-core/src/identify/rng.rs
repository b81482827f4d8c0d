//! Counter-based random streams: every draw of a stochastic routine comes from a ChaCha8
//! stream keyed by (seed, purpose) and positioned by (generation, index), so results do not
//! depend on the order in which threads run.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Purposes of the RGA's draws.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Purpose {
    /// The initial population.
    Init = 1,
    /// Roulette-wheel selection into the mating pool (Eq. 39).
    Select = 2,
    /// Arithmetic crossover (Eq. 40).
    Crossover = 3,
    /// Uniform mutation (Eq. 41).
    Mutation = 4,
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014), to spread seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream for (seed, purpose, generation, index).
pub fn stream(seed: u64, purpose: Purpose, generation: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed ^ mix(purpose as u64)));
    rng.set_stream(mix(generation.wrapping_mul(0x1_0000_0001) ^ index));
    rng
}
