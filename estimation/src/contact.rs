//! Contact detection from the tared force: threshold with hysteresis and debounce, and a
//! sequential test for a small sustained force.
//!
//! Contact is declared after `on_count` consecutive samples at or above `on_threshold_n`, and
//! released after `off_count` consecutive samples below `off_threshold_n`; between the two
//! thresholds nothing changes (hysteresis), and any sample on the other side restarts the count
//! (debounce).
//!
//! A force below `on_threshold_n` that lasts is contact too: a robot approaching a 60 g object
//! pushed it for seconds at 0.1 N (5 σ of the load cell's noise, under the 0.15 N threshold) and
//! slid it out of place before the threshold saw anything. So contact is also made by Page's
//! CUSUM test (Page 1954; Basseville & Nikiforov, *Detection of Abrupt Changes*, 1993, §2.2) for
//! a shift of the tared force's mean from 0 to `shift_sigmas · σ`: `S ← max(0, S + f − shift/2)`,
//! contact when `S ≥ decision_sigmas · σ`, each sample adding at most `1 / on_count` of the
//! decision level (so a single spike never makes contact: `on_count` samples at least, as the
//! threshold). With the defaults (a 3 σ shift, a 5 σ decision level) a sustained 3 σ force is
//! found in ~4 samples and noise alone raises an alarm once in ~10⁷ samples (the Siegmund
//! approximation of the average run length). σ is the larger of `noise_std_n` and the spread the
//! tare measured ([`ContactDetector::set_measured_noise`]): a noisier cell than configured raises
//! the test's levels, never lowers them.
//!
//! Contact is *made* on the tared, unfiltered force: the 250 ms average would delay detection by
//! ~125 ms, and the debounce already suppresses single-sample noise.
//!
//! Contact is *lost* on the 250 ms average ([`ContactDetector::update_with_average`]): a robot
//! holding a small preload against a stiff sensor sees the raw force swing through zero for a few
//! samples whenever the robot or the object jitters by a fraction of a millimetre (the sensor is
//! ~1 N/mm), yet it never left the object. On the raw force every such dip that outlasted the
//! debounce was a "contact lost" that dropped the whole team out of Push; the average of a robot
//! that is still pressing stays near its set-point (docs/control.md, *The contact loop*).

use crate::error::{ConfigError, check};
use serde::{Deserialize, Serialize};

/// Contact-detection parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactConfig {
    /// Force at or above which a sample counts towards "in contact", N.
    pub on_threshold_n: f64,
    /// Consecutive samples needed to declare contact, count.
    pub on_count: u32,
    /// Force below which a sample counts towards "no contact", N (≤ `on_threshold_n`).
    pub off_threshold_n: f64,
    /// Consecutive samples needed to declare contact lost, count.
    pub off_count: u32,
    /// Standard deviation of the tared force's noise at rest, N (the load cell's datasheet;
    /// the tare's measured spread replaces it when larger): the sequential test's scale.
    pub noise_std_n: f64,
    /// The smallest sustained force the sequential test makes contact at, in σ.
    pub shift_sigmas: f64,
    /// The sequential test's decision level, in σ (higher: fewer false alarms, later contact).
    pub decision_sigmas: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            on_threshold_n: 0.3,
            on_count: 3,
            off_threshold_n: 0.1,
            off_count: 5,
            noise_std_n: 0.02,
            shift_sigmas: 3.0,
            decision_sigmas: 5.0,
        }
    }
}

impl ContactConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const C: &str = "ContactConfig";
        check(
            self.on_threshold_n.is_finite() && self.on_threshold_n > 0.0,
            C,
            "on_threshold_n",
            self.on_threshold_n,
            "finite and > 0 N",
        )?;
        check(
            self.off_threshold_n.is_finite() && self.off_threshold_n <= self.on_threshold_n,
            C,
            "off_threshold_n",
            self.off_threshold_n,
            "finite and ≤ on_threshold_n",
        )?;
        check(
            self.on_count >= 1,
            C,
            "on_count",
            self.on_count as f64,
            "≥ 1",
        )?;
        check(
            self.off_count >= 1,
            C,
            "off_count",
            self.off_count as f64,
            "≥ 1",
        )?;
        check(
            self.noise_std_n.is_finite() && self.noise_std_n > 0.0,
            C,
            "noise_std_n",
            self.noise_std_n,
            "finite and > 0 N",
        )?;
        check(
            self.shift_sigmas.is_finite() && self.shift_sigmas > 0.0,
            C,
            "shift_sigmas",
            self.shift_sigmas,
            "finite and > 0",
        )?;
        check(
            self.decision_sigmas.is_finite() && self.decision_sigmas > 0.0,
            C,
            "decision_sigmas",
            self.decision_sigmas,
            "finite and > 0",
        )
    }
}

/// A change of the contact state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactChange {
    /// Nothing changed.
    None,
    /// Contact was just made.
    Made,
    /// Contact was just lost.
    Lost,
}

/// Debounced, hysteretic contact state.
#[derive(Debug, Clone)]
pub struct ContactDetector {
    cfg: ContactConfig,
    in_contact: bool,
    count: u32,
    /// The sequential test's statistic, N.
    cusum: f64,
    /// The noise σ the tare measured, N (0 until one is).
    measured_noise_n: f64,
    /// The least force the robot holds while in contact, N (infinite until told).
    held_n: f64,
}

impl ContactDetector {
    /// A detector starting "not in contact". Errors when the config is invalid.
    pub fn new(cfg: ContactConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            in_contact: false,
            count: 0,
            cusum: 0.0,
            measured_noise_n: 0.0,
            held_n: f64::INFINITY,
        })
    }

    /// The noise σ of the tared force as measured (at the tare), N. The sequential test uses
    /// the larger of it and `noise_std_n`; a non-finite or negative value is ignored.
    pub fn set_measured_noise(&mut self, std_n: f64) {
        if std_n.is_finite() && std_n >= 0.0 {
            self.measured_noise_n = std_n;
        }
    }

    /// The least force the robot holds while in contact, N (its controller's preload). Contact
    /// is judged lost below half of it when that is under `off_threshold_n`: a robot holding a
    /// light object's small preload reads about that preload, and a fixed level above half of
    /// it would call every dip of its force-tracking a lost contact. A non-finite or
    /// non-positive value is ignored.
    pub fn set_held_force(&mut self, held_n: f64) {
        if held_n.is_finite() && held_n > 0.0 {
            self.held_n = held_n;
        }
    }

    /// The force below which the (averaged) force counts towards "no contact", N.
    pub fn off_threshold(&self) -> f64 {
        self.cfg.off_threshold_n.min(0.5 * self.held_n)
    }

    /// The smallest sustained force the sequential test makes contact at, N
    /// (`shift_sigmas` σ): the least force a robot can hold and still be seen in contact.
    pub fn smallest_detected(&self) -> f64 {
        self.cfg.shift_sigmas * self.noise_std()
    }

    /// The σ the sequential test is scaled by, N.
    pub fn noise_std(&self) -> f64 {
        self.cfg.noise_std_n.max(self.measured_noise_n)
    }

    /// The current state.
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Back to "not in contact".
    pub fn reset(&mut self) {
        self.in_contact = false;
        self.count = 0;
        self.cusum = 0.0;
    }

    /// Feeds one tared force, N, judged both for making and for losing contact. A non-finite
    /// value counts as "no evidence" and restarts the debounce count without changing the state
    /// (upstream should not send it anyway).
    pub fn update(&mut self, force_n: f64) -> ContactChange {
        self.update_with_average(force_n, force_n)
    }

    /// Feeds one tared force `raw_n` and its moving average `average_n`, N: contact is made on
    /// the raw force and lost on the average. A non-finite value of the one that is judged
    /// counts as "no evidence" (see [`ContactDetector::update`]).
    pub fn update_with_average(&mut self, raw_n: f64, average_n: f64) -> ContactChange {
        let force_n = if self.in_contact { average_n } else { raw_n };
        if !force_n.is_finite() {
            self.count = 0;
            self.cusum = 0.0;
            return ContactChange::None;
        }
        let sustained = !self.in_contact && self.sequential_test(force_n);
        let (towards_other, needed) = if self.in_contact {
            (force_n < self.off_threshold(), self.cfg.off_count)
        } else {
            (force_n >= self.cfg.on_threshold_n, self.cfg.on_count)
        };
        if !towards_other && !sustained {
            self.count = 0;
            return ContactChange::None;
        }
        self.count += 1;
        if self.count < needed && !sustained {
            return ContactChange::None;
        }
        self.count = 0;
        self.cusum = 0.0;
        self.in_contact = !self.in_contact;
        if self.in_contact {
            ContactChange::Made
        } else {
            ContactChange::Lost
        }
    }

    /// One step of the CUSUM test (module docs); true when it decides "in contact".
    fn sequential_test(&mut self, force_n: f64) -> bool {
        let sigma = self.noise_std();
        let reference = 0.5 * self.cfg.shift_sigmas * sigma;
        let decision = self.cfg.decision_sigmas * sigma;
        let most = decision / f64::from(self.cfg.on_count);
        self.cusum = (self.cusum + (force_n - reference).min(most)).max(0.0);
        // A hair under the level, so that `on_count` capped steps reach it despite rounding.
        self.cusum >= decision * (1.0 - 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(d: &mut ContactDetector, xs: &[f64]) -> Vec<ContactChange> {
        xs.iter().map(|&x| d.update(x)).collect()
    }

    /// The threshold rule alone: the sequential test's reference (half of 1000 σ = 10 N) is
    /// above every force these tests feed, so its statistic never leaves zero.
    fn threshold_only() -> ContactConfig {
        ContactConfig {
            shift_sigmas: 1000.0,
            ..ContactConfig::default()
        }
    }

    #[test]
    fn debounce_and_hysteresis() {
        use ContactChange::*;
        let mut d = ContactDetector::new(threshold_only()).unwrap();
        // Two high samples then a dip: no contact (debounce restarts).
        assert_eq!(feed(&mut d, &[0.5, 0.5, 0.2, 0.5, 0.5]), vec![None; 5]);
        assert_eq!(d.update(0.3), Made);
        // Between the thresholds: stays in contact forever.
        assert!(feed(&mut d, &[0.2; 50]).iter().all(|c| *c == None));
        assert!(d.in_contact());
        // Four low samples, a bounce, then five low: lost on the fifth.
        assert_eq!(feed(&mut d, &[0.0, 0.0, 0.0, 0.0, 0.15]), vec![None; 5]);
        assert_eq!(feed(&mut d, &[0.05; 5]), vec![None, None, None, None, Lost]);
        assert!(!d.in_contact());
        assert_eq!(feed(&mut d, &[f64::NAN, 1.0, 1.0]), vec![None; 3]);
        assert_eq!(d.update(1.0), Made);
    }

    #[test]
    fn contact_is_made_on_the_raw_force_and_lost_on_the_average() {
        use ContactChange::*;
        let mut d = ContactDetector::new(ContactConfig::default()).unwrap();
        // A high average alone does not make contact: the raw force is judged.
        assert!((0..10).all(|_| d.update_with_average(0.0, 1.0) == None));
        assert_eq!(feed_pairs(&mut d, &[(0.5, 0.0); 3]), vec![None, None, Made]);
        // A bounce: the raw force at zero for 50 samples while the average stays at the
        // preload never loses contact.
        assert!((0..50).all(|_| d.update_with_average(0.0, 0.2) == None));
        assert!(d.in_contact());
        // The average falling below the off threshold does, after the debounce.
        let changes = feed_pairs(&mut d, &[(0.0, 0.05); 5]);
        assert_eq!(changes, vec![None, None, None, None, Lost]);
        // NaN in the judged signal is no evidence either way.
        assert_eq!(d.update_with_average(f64::NAN, 1.0), None);
        assert!(!d.in_contact());
    }

    #[test]
    fn contact_is_lost_below_half_the_force_held_when_that_is_lower() {
        use ContactChange::*;
        let cfg = ContactConfig::default();
        let mut d = ContactDetector::new(cfg.clone()).unwrap();
        assert_eq!(d.off_threshold(), cfg.off_threshold_n);
        // A robot holding 0.06 N on a light object: lost below 0.03 N, not below 0.1 N.
        d.set_held_force(0.06);
        assert_eq!(d.off_threshold(), 0.03);
        // Nonsense is ignored; a larger held force leaves the configured level.
        for bad in [f64::NAN, -1.0, 0.0, f64::INFINITY] {
            d.set_held_force(bad);
            assert_eq!(d.off_threshold(), 0.03, "{bad}");
        }
        d.set_held_force(1.0);
        assert_eq!(d.off_threshold(), cfg.off_threshold_n);
        d.set_held_force(0.06);
        assert_eq!(feed(&mut d, &[0.5; 3]).last(), Some(&Made));
        let n = cfg.off_count as usize;
        // Holding about the preload, with dips under the configured level: still in contact.
        assert!(feed(&mut d, &vec![0.05; 5 * n]).iter().all(|c| *c == None));
        let lost = feed(&mut d, &vec![0.02; n]);
        assert_eq!(lost.last(), Some(&Lost));
    }

    #[test]
    fn the_smallest_detected_force_is_the_shift_in_the_noise_sigma() {
        let cfg = ContactConfig::default();
        let mut d = ContactDetector::new(cfg.clone()).unwrap();
        assert_eq!(d.smallest_detected(), cfg.shift_sigmas * cfg.noise_std_n);
        d.set_measured_noise(0.05);
        assert_eq!(d.smallest_detected(), cfg.shift_sigmas * 0.05);
    }

    fn feed_pairs(d: &mut ContactDetector, xs: &[(f64, f64)]) -> Vec<ContactChange> {
        xs.iter()
            .map(|&(r, a)| d.update_with_average(r, a))
            .collect()
    }

    #[test]
    fn invalid_config() {
        let c = ContactConfig {
            off_threshold_n: 0.5,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "off_threshold_n");
        for (field, bad) in [
            ("noise_std_n", 0.0),
            ("noise_std_n", f64::NAN),
            ("shift_sigmas", -1.0),
            ("decision_sigmas", f64::INFINITY),
        ] {
            let mut c = ContactConfig::default();
            match field {
                "noise_std_n" => c.noise_std_n = bad,
                "shift_sigmas" => c.shift_sigmas = bad,
                _ => c.decision_sigmas = bad,
            }
            assert_eq!(c.validate().unwrap_err().field, field, "{field} = {bad}");
        }
    }

    /// Samples of a load cell with Gaussian noise of `sigma` around `mean`, N.
    fn noisy(seed: u64, mean: f64, sigma: f64) -> impl Iterator<Item = f64> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n = Normal::new(mean, sigma).unwrap();
        std::iter::repeat_with(move || n.sample(&mut rng))
    }

    /// Samples until contact is made, at most `limit`.
    fn samples_to_contact(
        d: &mut ContactDetector,
        xs: impl Iterator<Item = f64>,
        limit: usize,
    ) -> Option<usize> {
        xs.take(limit)
            .position(|x| d.update(x) == ContactChange::Made)
            .map(|i| i + 1)
    }

    #[test]
    fn a_sustained_force_under_the_threshold_is_contact() {
        // 3 σ = 0.06 N, well under the 0.3 N threshold: the CUSUM's expected delay is
        // h / (δ − δ/2) = 5σ / 1.5σ ≈ 3.3 samples; over 200 noisy onsets none takes over 15.
        let cfg = ContactConfig::default();
        let mut worst = 0;
        for seed in 0..200 {
            let mut d = ContactDetector::new(cfg.clone()).unwrap();
            let n = samples_to_contact(&mut d, noisy(seed, 0.06, cfg.noise_std_n), 1000)
                .unwrap_or_else(|| panic!("seed {seed}: 0.06 N for 1000 samples is no contact"));
            worst = worst.max(n);
        }
        assert!(worst <= 15, "slowest detection {worst} samples");
        // Without noise the count is the closed form: ceil(5σ / (3σ − 1.5σ)) = 4 samples.
        let mut d = ContactDetector::new(cfg.clone()).unwrap();
        assert_eq!(
            samples_to_contact(&mut d, std::iter::repeat(0.06), 100),
            Some(4)
        );
    }

    #[test]
    fn noise_alone_is_no_contact() {
        // The average run length to a false alarm is ~2·10⁷ samples (Siegmund); 10⁵ samples
        // (17 minutes at 100 Hz) of noise at the configured σ, four seeds, give none.
        let cfg = ContactConfig::default();
        for seed in 0..4 {
            let mut d = ContactDetector::new(cfg.clone()).unwrap();
            let hit = samples_to_contact(&mut d, noisy(seed, 0.0, cfg.noise_std_n), 100_000);
            assert_eq!(hit, None, "seed {seed}");
        }
    }

    #[test]
    fn a_spike_is_no_contact_however_large() {
        use ContactChange::*;
        let mut d = ContactDetector::new(ContactConfig::default()).unwrap();
        // Each sample adds at most a third of the decision level: two 40 N spikes and silence.
        assert_eq!(
            feed(&mut d, &[40.0, 40.0, 0.0, 0.0, 0.0, 0.0]),
            vec![None; 6]
        );
        // Three in a row are contact, as by the threshold's debounce.
        assert_eq!(feed(&mut d, &[40.0, 40.0, 40.0]), vec![None, None, Made]);
    }

    #[test]
    fn a_noisier_cell_than_configured_raises_the_level() {
        // The tare measured σ = 0.1 N: a steady 0.06 N (0.6 σ) is no longer evidence.
        let mut d = ContactDetector::new(ContactConfig::default()).unwrap();
        d.set_measured_noise(0.1);
        assert_eq!(d.noise_std(), 0.1);
        assert_eq!(
            samples_to_contact(&mut d, std::iter::repeat(0.06), 10_000),
            None
        );
        // A quieter one than configured lowers nothing; nonsense is ignored.
        d.set_measured_noise(0.001);
        assert_eq!(d.noise_std(), ContactConfig::default().noise_std_n);
        d.set_measured_noise(f64::NAN);
        assert_eq!(d.noise_std(), ContactConfig::default().noise_std_n);
    }
}
