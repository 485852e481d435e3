//! Contact detection from the tared force: threshold with hysteresis and debounce.
//!
//! Contact is declared after `on_count` consecutive samples at or above `on_threshold_n`, and
//! released after `off_count` consecutive samples below `off_threshold_n`; between the two
//! thresholds nothing changes (hysteresis), and any sample on the other side restarts the count
//! (debounce). Contact is *made* on the tared, unfiltered force: the 250 ms average would delay
//! detection by ~125 ms, and the debounce already suppresses single-sample noise.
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
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            on_threshold_n: 0.3,
            on_count: 3,
            off_threshold_n: 0.1,
            off_count: 5,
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
}

impl ContactDetector {
    /// A detector starting "not in contact". Errors when the config is invalid.
    pub fn new(cfg: ContactConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            in_contact: false,
            count: 0,
        })
    }

    /// The current state.
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Back to "not in contact".
    pub fn reset(&mut self) {
        self.in_contact = false;
        self.count = 0;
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
            return ContactChange::None;
        }
        let (towards_other, needed) = if self.in_contact {
            (force_n < self.cfg.off_threshold_n, self.cfg.off_count)
        } else {
            (force_n >= self.cfg.on_threshold_n, self.cfg.on_count)
        };
        if !towards_other {
            self.count = 0;
            return ContactChange::None;
        }
        self.count += 1;
        if self.count < needed {
            return ContactChange::None;
        }
        self.count = 0;
        self.in_contact = !self.in_contact;
        if self.in_contact {
            ContactChange::Made
        } else {
            ContactChange::Lost
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(d: &mut ContactDetector, xs: &[f64]) -> Vec<ContactChange> {
        xs.iter().map(|&x| d.update(x)).collect()
    }

    #[test]
    fn debounce_and_hysteresis() {
        use ContactChange::*;
        let mut d = ContactDetector::new(ContactConfig::default()).unwrap();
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
    }
}
