//! Seeded randomness: one ChaCha8 stream per consumer, so that adding a laser scan
//! does not shift the stereo noise, and a gaussian sampler (rand 0.10 ships no normal
//! distribution and `rand_distr` is not a dependency; Box–Muller is all we need).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The simulator's random generator.
pub type SimRng = ChaCha8Rng;

/// Independent streams derived from one seed, one per consumer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    World = 1,
    Laser = 2,
    Stereo = 3,
    Localisation = 4,
    Target = 5,
    /// The faults a campaign draws (`crate::campaign`), apart from the world's.
    Faults = 6,
    /// The message faults a campaign draws, on a stream of their own so that adding
    /// them left every earlier seed's other faults as they were.
    MessageFaults = 7,
    /// The process faults and the split of the agents over processes that the
    /// multi-process campaign draws (`tests/multiprocess_campaign.rs`).
    Processes = 8,
}

/// The generator of `stream` for `seed`.
pub fn stream(seed: u64, stream: Stream) -> SimRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

/// A sample of a centred normal distribution of standard deviation `sigma`.
pub fn gaussian(rng: &mut SimRng, sigma: f64) -> f64 {
    // `random::<f64>()` is in [0, 1): `1 - u` keeps the logarithm finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Two independent samples of the standard normal distribution (both outputs of one
/// Box–Muller draw, for the hot loops).
pub fn gaussian_pair(rng: &mut SimRng) -> (f64, f64) {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    let radius = (-2.0 * u1.ln()).sqrt();
    let (sin, cos) = (std::f64::consts::TAU * u2).sin_cos();
    (radius * cos, radius * sin)
}

/// A uniform sample in `[lo, hi)`, or `lo` when the interval is empty (rand panics
/// on empty ranges; layouts are data, so they must not be able to trigger that).
pub fn uniform(rng: &mut SimRng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_has_the_requested_spread() {
        let mut rng = stream(7, Stream::Laser);
        let samples: Vec<f64> = (0..4000).map(|_| gaussian(&mut rng, 0.5)).collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let var = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / samples.len() as f64;
        assert!(mean.abs() < 0.05, "mean {mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.05, "sigma {}", var.sqrt());
    }

    #[test]
    fn gaussian_pairs_are_standard_and_uncorrelated() {
        let mut rng = stream(3, Stream::Stereo);
        let pairs: Vec<(f64, f64)> = (0..4000).map(|_| gaussian_pair(&mut rng)).collect();
        let n = pairs.len() as f64;
        let var_a = pairs.iter().map(|p| p.0 * p.0).sum::<f64>() / n;
        let var_b = pairs.iter().map(|p| p.1 * p.1).sum::<f64>() / n;
        let cov = pairs.iter().map(|p| p.0 * p.1).sum::<f64>() / n;
        assert!(
            (var_a - 1.0).abs() < 0.1 && (var_b - 1.0).abs() < 0.1,
            "{var_a} {var_b}"
        );
        assert!(cov.abs() < 0.05, "{cov}");
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<f64> = (0..3)
            .map(|_| uniform(&mut stream(1, Stream::Laser), 0.0, 1.0))
            .collect();
        let mut s1 = stream(1, Stream::Laser);
        let mut s2 = stream(1, Stream::Stereo);
        assert_ne!(uniform(&mut s1, 0.0, 1.0), uniform(&mut s2, 0.0, 1.0));
        assert_eq!(a[0], a[1]);
        assert_eq!(uniform(&mut s1, 2.0, 2.0), 2.0);
    }
}
