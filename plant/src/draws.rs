//! Counter-based random draws: each draw is a pure function of (seed, stream, index), not of
//! how many draws came before. So the draw for Command k, or for the noise of field f at step
//! k, is the same in every run with that seed, whatever the timing mode, the wait strategy,
//! the placement or the other draws; and two processes computing it agree.
//!
//! The mixer is SplitMix64's finaliser (Steele, Lea, Flood 2014), applied twice to fold the
//! three words; uniforms take the top 53 bits; normals are Box–Muller.

/// A stream of draws: one per (index, sub-index) pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Draws {
    seed: u64,
    stream: u64,
}

fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Draws {
    /// The draws of `stream` (one per kind of quantity) under `seed`.
    pub fn new(seed: u64, stream: u64) -> Draws {
        Draws { seed, stream }
    }

    /// 64 random bits for (index, sub).
    pub fn bits(&self, index: u64, sub: u64) -> u64 {
        mix(mix(self.seed ^ mix(self.stream)) ^ mix(index.wrapping_mul(0x1_0000_0001) ^ sub))
            ^ mix(index ^ sub.rotate_left(32))
    }

    /// Uniform on [0, 1).
    pub fn uniform(&self, index: u64, sub: u64) -> f64 {
        (self.bits(index, sub) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller on two uniforms of sub-indices 2·sub and 2·sub + 1).
    pub fn normal(&self, index: u64, sub: u64) -> f64 {
        let u1 = 1.0 - self.uniform(index, 2 * sub); // (0, 1]: ln is finite
        let u2 = self.uniform(index, 2 * sub + 1);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_draw_depends_only_on_its_coordinates() {
        let a = Draws::new(7, 1);
        assert_eq!(a.bits(10, 0), Draws::new(7, 1).bits(10, 0));
        assert_ne!(a.bits(10, 0), a.bits(11, 0));
        assert_ne!(a.bits(10, 0), a.bits(10, 1));
        assert_ne!(a.bits(10, 0), Draws::new(8, 1).bits(10, 0));
        assert_ne!(a.bits(10, 0), Draws::new(7, 2).bits(10, 0));
    }

    #[test]
    fn uniforms_and_normals_have_their_moments() {
        let d = Draws::new(42, 3);
        let n = 200_000u64;
        let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let u = d.uniform(i, 0);
            assert!((0.0..1.0).contains(&u));
            su += u;
            let z = d.normal(i, 1);
            sn += z;
            sn2 += z * z;
        }
        let nf = n as f64;
        // Means within 5 standard errors.
        assert!((su / nf - 0.5).abs() < 5.0 * (1.0 / 12f64).sqrt() / nf.sqrt());
        assert!((sn / nf).abs() < 5.0 / nf.sqrt());
        let var = sn2 / nf - (sn / nf).powi(2);
        assert!(
            (var - 1.0).abs() < 5.0 * 2f64.sqrt() / nf.sqrt(),
            "var {var}"
        );
    }
}
