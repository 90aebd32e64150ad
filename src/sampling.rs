//! Deterministic sample positions from a counter-based hash.
//!
//! Every sample position is a pure function of (pixel, pixel sample, light,
//! light sample), so images do not depend on thread count or tile order.

/// A well-mixed 64-bit hash of four counters (splitmix64 finaliser applied
/// to a running combination).
pub fn hash4(a: u64, b: u64, c: u64, d: u64) -> u64 {
    let mut h = 0x9E37_79B9_7F4A_7C15u64;
    for x in [a, b, c, d] {
        h = mix(h ^ x.wrapping_mul(0xD1B5_4A32_D192_ED03));
    }
    h
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Two numbers in [0, 1) from one hash (26 bits each: exact in f32 too).
pub fn unit2(h: u64) -> [f64; 2] {
    let scale = 1.0 / (1u64 << 26) as f64;
    [
        ((h >> 38) as f64) * scale,
        (((h >> 12) & ((1 << 26) - 1)) as f64) * scale,
    ]
}

/// `k` if `n = k * k`, computed without overflow for every `u32`.
pub fn exact_sqrt(n: u32) -> Option<u32> {
    let k = (n as f64).sqrt().round() as u64;
    (k * k == n as u64).then_some(k as u32)
}

/// Sample `s` of `n` stratified over [0, 1)^2 and jittered by `jitter`: a
/// k x k grid when n = k*k, otherwise n strata along u with v free.
pub fn stratified(s: u32, n: u32, jitter: [f64; 2]) -> [f64; 2] {
    if let Some(k) = exact_sqrt(n) {
        let (a, b) = (s % k, s / k);
        [
            (a as f64 + jitter[0]) / k as f64,
            (b as f64 + jitter[1]) / k as f64,
        ]
    } else {
        [(s as f64 + jitter[0]) / n as f64, jitter[1]]
    }
}

/// The offset within a pixel of pixel sample `s` of `spp`: the centre for
/// one sample, else a jittered k x k stratification.
pub fn pixel_offset(pixel: u64, s: u32, spp: u32) -> [f64; 2] {
    if spp == 1 {
        return [0.5, 0.5];
    }
    stratified(s, spp, unit2(hash4(pixel, s as u64, u64::MAX, 0)))
}

/// Position of sample `s` of light `light` for pixel sample `(pixel, ps)`.
pub fn light_uv(pixel: u64, ps: u32, light: usize, s: u32, n: u32) -> [f64; 2] {
    stratified(
        s,
        n,
        unit2(hash4(pixel, ps as u64, light as u64, s as u64 + 1)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by fuzzing: `k * k` overflowed for sample counts near
    /// `u32::MAX`; they take the strip layout, and every sample stays in
    /// the unit square.
    #[test]
    fn sample_counts_near_u32_max_stay_in_the_unit_square() {
        assert_eq!(exact_sqrt(65535 * 65535), Some(65535));
        assert_eq!(exact_sqrt(u32::MAX), None);
        for n in [u32::MAX, 4294901761, 65535 * 65535] {
            for s in [0, 1, n / 2, n - 1] {
                let [u, v] = stratified(s, n, [0.5, 0.5]);
                assert!(
                    (0.0..1.0).contains(&u) && (0.0..1.0).contains(&v),
                    "{s} of {n}"
                );
            }
        }
    }
}
