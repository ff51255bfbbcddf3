//! splitmix64, the one pseudo-random step of the fuzz and random-model generators: small,
//! no dependency, and the same sequence on every platform (their seeded runs are reproduced
//! from RELIABILITY.md).

/// Advance `state` and return the next 64 random bits.
pub fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
