//! Period-error statistics gathered without allocating in the loop: a histogram of 1 µs bins,
//! allocated once before the loop starts, plus the exact maximum.
//!
//! Its own module because the executor gathers these per task and the real-time driver
//! ([`crate::rt`]), which runs the executor, reports them: inside either, each would need the
//! other.

use std::time::Duration;

/// Number of 1 µs bins; errors beyond land in the overflow count (and still in the maximum).
pub const BINS: usize = 20_000;

/// A histogram of non-negative durations in 1 µs bins up to [`BINS`] µs.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    counts: Box<[u32]>,
    overflow: u64,
    total: u64,
    max_ns: u64,
    sum_ns: u128,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (allocates its bins here, never later).
    pub fn new() -> Self {
        Self {
            counts: vec![0u32; BINS].into_boxed_slice(),
            overflow: 0,
            total: 0,
            max_ns: 0,
            sum_ns: 0,
        }
    }

    /// Counts one value, ns. Allocation-free.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let bin = (ns / 1000) as usize;
        match self.counts.get_mut(bin) {
            Some(c) => *c = c.saturating_add(1),
            None => self.overflow += 1,
        }
        self.total += 1;
        self.max_ns = self.max_ns.max(ns);
        self.sum_ns += u128::from(ns);
    }

    /// Number of values counted.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Largest value counted (exact).
    pub fn max(&self) -> Duration {
        Duration::from_nanos(self.max_ns)
    }

    /// Mean of the values counted (exact).
    pub fn mean(&self) -> Duration {
        if self.total == 0 {
            return Duration::ZERO;
        }
        Duration::from_nanos((self.sum_ns / u128::from(self.total)) as u64)
    }

    /// The `q`-quantile (`q` in [0, 1]), resolved to the upper edge of its 1 µs bin and never
    /// above the exact maximum; `None` when empty. A quantile in the overflow region is the
    /// maximum.
    pub fn quantile(&self, q: f64) -> Option<Duration> {
        if self.total == 0 {
            return None;
        }
        // Rank of the quantile among the sorted values, 1-based ("nearest rank").
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (bin, c) in self.counts.iter().enumerate() {
            seen += u64::from(*c);
            if seen >= rank {
                let upper = (bin as u64 + 1) * 1000;
                return Some(Duration::from_nanos(upper.min(self.max_ns)));
            }
        }
        Some(self.max())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        // 1000 values: 0.5 µs ×990, 10.5 µs ×9, 250 µs ×1.
        for _ in 0..990 {
            h.record(500);
        }
        for _ in 0..9 {
            h.record(10_500);
        }
        h.record(250_000);
        assert_eq!(h.total(), 1000);
        assert_eq!(h.quantile(0.5), Some(Duration::from_micros(1)));
        assert_eq!(h.quantile(0.99), Some(Duration::from_micros(1)));
        assert_eq!(h.quantile(0.995), Some(Duration::from_micros(11)));
        assert_eq!(h.quantile(0.999), Some(Duration::from_micros(11)));
        assert_eq!(h.quantile(1.0), Some(Duration::from_micros(250)));
        assert_eq!(h.max(), Duration::from_micros(250));
        let mean_ns = (990 * 500 + 9 * 10_500 + 250_000) / 1000;
        assert_eq!(h.mean(), Duration::from_nanos(mean_ns));
    }

    #[test]
    fn overflow_and_empty() {
        let mut h = Histogram::new();
        assert_eq!(h.quantile(0.5), None);
        h.record(5);
        h.record(1_000_000_000); // 1 s: beyond the bins
        assert_eq!(h.quantile(0.5), Some(Duration::from_micros(1)));
        assert_eq!(h.quantile(0.99), Some(Duration::from_secs(1)));
    }

    #[test]
    fn matches_sorting_on_random_data() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut h = Histogram::new();
        let mut v: Vec<u64> = (0..10_000).map(|_| rng.random_range(0..300_000)).collect();
        for x in &v {
            h.record(*x);
        }
        v.sort_unstable();
        for q in [0.5, 0.9, 0.99, 0.999] {
            let exact = v[((q * v.len() as f64).ceil() as usize).max(1) - 1];
            let got = h.quantile(q).unwrap().as_nanos() as u64;
            // Same bin: the histogram answers the bin's upper edge.
            assert_eq!(
                got.div_ceil(1000),
                exact / 1000 + 1,
                "q {q}: {got} vs {exact}"
            );
        }
    }
}
