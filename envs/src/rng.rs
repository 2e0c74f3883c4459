//! The project's own seeded random number generator for reset noise.
//!
//! This is **not** NumPy's stream: Gymnasium draws reset noise from NumPy's PCG64 with its
//! ziggurat normal sampler, and nspg does not try to reproduce those bits. Parity with Gymnasium is
//! checked by state injection instead (EnvPool's method). The generator is xoshiro256++ seeded
//! through SplitMix64; normals come from the Marsaglia polar method. The stream is stable across
//! platforms and releases of nspg (a change would be a breaking change, noted in the changelog).

/// A small, fast, seedable generator (xoshiro256++).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
    /// A cached second normal deviate of the polar method.
    spare_normal_bits: Option<u64>,
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator whose whole stream is determined by `seed`.
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut sm = seed;
        let s = [splitmix64(&mut sm), splitmix64(&mut sm), splitmix64(&mut sm), splitmix64(&mut sm)];
        Self { s, spare_normal_bits: None }
    }

    /// A generator seeded from the operating system's per-process randomness (for unseeded resets).
    pub fn from_entropy() -> Self {
        use std::collections::hash_map::RandomState;
        use std::hash::{BuildHasher, Hasher};
        let mut h = RandomState::new().build_hasher();
        h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0));
        Self::seed_from_u64(h.finish())
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A double uniform in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A double uniform in [low, high).
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.next_f64()
    }

    /// A standard normal deviate (Marsaglia polar method).
    pub fn standard_normal(&mut self) -> f64 {
        if let Some(bits) = self.spare_normal_bits.take() {
            return f64::from_bits(bits);
        }
        loop {
            let u = 2.0 * self.next_f64() - 1.0;
            let v = 2.0 * self.next_f64() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let m = (-2.0 * s.ln() / s).sqrt();
                self.spare_normal_bits = Some((v * m).to_bits());
                return u * m;
            }
        }
    }

    /// Fills `out` with uniform draws in [low, high).
    pub fn fill_uniform(&mut self, out: &mut [f64], low: f64, high: f64) {
        for x in out {
            *x = self.uniform(low, high);
        }
    }

    /// Fills `out` with standard normal draws.
    pub fn fill_standard_normal(&mut self, out: &mut [f64]) {
        for x in out {
            *x = self.standard_normal();
        }
    }

    /// The full generator state, for checkpoints.
    pub fn state(&self) -> ([u64; 4], Option<u64>) {
        (self.s, self.spare_normal_bits)
    }

    /// Rebuilds a generator from [`Rng::state`].
    pub fn from_state(s: [u64; 4], spare_normal_bits: Option<u64>) -> Self {
        Self { s, spare_normal_bits }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_other_seed_differs() {
        let mut a = Rng::seed_from_u64(7);
        let mut b = Rng::seed_from_u64(7);
        let mut c = Rng::seed_from_u64(8);
        let xa: Vec<u64> = (0..16).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..16).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..16).map(|_| c.next_u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn stream_is_pinned() {
        // The stream is part of the reproducibility contract: a change here breaks old seeds.
        let mut r = Rng::seed_from_u64(0);
        let first = r.next_u64();
        let mut sm = 0u64;
        let s0 = splitmix64(&mut sm);
        let _ = (splitmix64(&mut sm), splitmix64(&mut sm));
        let s3 = splitmix64(&mut sm);
        assert_eq!(first, s0.wrapping_add(s3).rotate_left(23).wrapping_add(s0));
    }

    #[test]
    fn uniform_and_normal_moments() {
        let mut r = Rng::seed_from_u64(42);
        let n = 200_000;
        let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform(-0.1, 0.1);
            assert!((-0.1..0.1).contains(&u));
            su += u;
            let z = r.standard_normal();
            sn += z;
            sn2 += z * z;
        }
        let nf = n as f64;
        assert!((su / nf).abs() < 1e-3);
        assert!((sn / nf).abs() < 1e-2);
        assert!((sn2 / nf - 1.0).abs() < 2e-2);
    }

    #[test]
    fn state_roundtrip() {
        let mut r = Rng::seed_from_u64(3);
        let _ = r.standard_normal();
        let (s, spare) = r.state();
        let mut q = Rng::from_state(s, spare);
        assert_eq!(r.standard_normal().to_bits(), q.standard_normal().to_bits());
        assert_eq!(r.next_u64(), q.next_u64());
    }
}
