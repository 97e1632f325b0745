//! The sweep's random numbers: SplitMix64 (Steele, Lea, Flood 2014), written out here so a
//! seed gives the same draws whatever the version of any crate. Pure.

/// A SplitMix64 generator.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// The generator of sample `j` of a sweep with `seed`: independent of the other samples, so
    /// a sample's draws do not depend on how many there are or which shard draws them.
    pub fn for_sample(seed: u64, j: u64) -> SplitMix64 {
        let mut g = SplitMix64(seed ^ 0x5851_f42d_4c95_7f2d);
        let s = g.next_u64() ^ j.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let mut g = SplitMix64(s);
        g.next_u64();
        g
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1): the top 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box-Muller, the cosine branch).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.unit(); // (0, 1]: ln is finite
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Uniform in 0..n (n > 0), by rejection so no value is favoured.
    pub fn below(&mut self, n: u64) -> u64 {
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let v = self.next_u64();
            if v < zone {
                return v % n;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // SplitMix64 from state 0 (the reference implementation's first outputs).
        let mut g = SplitMix64(0);
        assert_eq!(g.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(g.next_u64(), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn normal_has_the_right_moments() {
        let mut g = SplitMix64::for_sample(1, 0);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| g.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn samples_are_independent_of_each_other() {
        let a = SplitMix64::for_sample(3, 0).next_u64();
        let b = SplitMix64::for_sample(3, 1).next_u64();
        assert_ne!(a, b);
        assert_eq!(a, SplitMix64::for_sample(3, 0).next_u64());
    }
}
