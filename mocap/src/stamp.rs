//! Frame stamps on the bridge's clock. Motive stamps each frame on its high-resolution clock
//! (the middle of the cameras' exposure and the moment it sent the frame); the bridge moves
//! them onto its own monotonic clock — the clock of its messages' `sent_at` — by the offset
//! `receipt − transmit` of the fastest frame seen so far, creeping 10 µs/s to follow drift
//! (the scheme the robots use for the bridge's packets, `runtime/src/lcm/tracking.rs`
//! `ClockOffset`). A frame's stamp is then its exposure on the bridge's clock: its latency,
//! receipt minus stamp, is Motive's own (exposure to transmit, measured by Motive) plus the
//! network's delay beyond the fastest frame's. The fastest frame's one-way delay itself is not
//! observable this way (≈ 0.1 ms on a switched LAN; docs/tracking.md).

/// How fast the offset may grow, s per s (clock drift, ≈ 10 ppm).
const CREEP: f64 = 1e-5;

/// Motive's clock seen from the bridge's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotiveClock {
    frequency: f64,
    /// `(offset = local − motive, local time it was last updated)`.
    best: Option<(f64, f64)>,
}

impl MotiveClock {
    /// A clock of `frequency` ticks per s, no frame seen yet.
    pub fn new(frequency: f64) -> Self {
        Self {
            frequency,
            best: None,
        }
    }

    /// Ticks as seconds of Motive's clock.
    pub fn secs(&self, ticks: u64) -> f64 {
        ticks as f64 / self.frequency
    }

    /// Takes a frame Motive sent at `transmit` ticks and the bridge received at `receipt`
    /// (its clock, s).
    pub fn observe(&mut self, receipt: f64, transmit: u64) {
        let off = receipt - self.secs(transmit);
        self.best = Some(match self.best {
            Some((b, at)) => {
                let crept = b + CREEP * (receipt - at).max(0.0);
                (off.min(crept), receipt)
            }
            None => (off, receipt),
        });
    }

    /// `ticks` of Motive's clock on the bridge's clock, s; `None` before the first frame.
    pub fn local(&self, ticks: u64) -> Option<f64> {
        self.best.map(|(off, _)| self.secs(ticks) + off)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fastest_frame_sets_the_offset() {
        let f = 10e6;
        let mut c = MotiveClock::new(f);
        assert_eq!(c.local(5), None);
        // Motive's clock is 1000 s ahead; transit 3 ms, then 1 ms, then 5 ms.
        for (k, transit) in [0.003, 0.001, 0.005].iter().enumerate() {
            let motive = 1000.0 + k as f64 * 0.01;
            c.observe(motive - 1000.0 + transit, (motive * f) as u64);
        }
        // The offset is the 1 ms frame's, crept for 10 ms.
        let local = c.local((1000.5 * f) as u64).unwrap();
        assert!(
            (local - (0.5 + 0.001 + 1e-5 * 0.014)).abs() < 1e-7,
            "{local}"
        );
    }
}
