//! The network model's random numbers: xoshiro256++ seeded through SplitMix64, one stream per
//! directed link, derived from the run's seed and the link's two ends. A stream depends on
//! nothing else, so the process that receives on a link (real time) draws exactly what the
//! single-process model draws for it (sampled), message by message.

use formation_scenario::comm::Endpoint;

/// A xoshiro256++ generator (Blackman–Vigna), small, fast and reproducible across platforms.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
}

fn splitmix(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The generator of `seed`.
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        Self { s: [splitmix(&mut x), splitmix(&mut x), splitmix(&mut x), splitmix(&mut x)] }
    }

    /// The stream of the link `from → to` of a run seeded with `seed`.
    pub fn for_link(seed: u64, from: Endpoint, to: Endpoint) -> Self {
        let mut x = seed ^ 0x6c69_6e6b_5f73_6565;
        let a = splitmix(&mut x) ^ from.id().wrapping_mul(0xd6e8_feb8_6659_fd93);
        let mut y = a;
        let b = splitmix(&mut y) ^ to.id().wrapping_mul(0xa076_1d64_78bd_642f);
        let mut z = b;
        Self::new(splitmix(&mut z))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let r = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        r
    }

    /// Uniform on [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct_per_link() {
        let a: Vec<u64> = (0..4).map(|_| Rng::new(7).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]), "same seed, same first draw");
        let mut l1 = Rng::for_link(1, Endpoint::Robot(0), Endpoint::Robot(1));
        let mut l2 = Rng::for_link(1, Endpoint::Robot(1), Endpoint::Robot(0));
        let mut l3 = Rng::for_link(2, Endpoint::Robot(0), Endpoint::Robot(1));
        let (x1, x2, x3) = (l1.next_u64(), l2.next_u64(), l3.next_u64());
        assert!(x1 != x2 && x1 != x3 && x2 != x3);
        let mut r = Rng::new(3);
        let n = 100_000;
        let mean = (0..n).map(|_| r.uniform()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean of uniforms {mean}");
    }
}
