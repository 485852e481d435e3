//! When an organizer concludes that no formation of its team can push the object: the formation
//! search itself says so, by finding nothing again and again.
//!
//! A search finds *nothing* when neither its best formation for the demanded wrench nor those it
//! finds for a half and a quarter of it (the organizer node's softened search) exert any part of
//! the demand with their robots fitting (`FormationEvaluator::reach` is 0), and the formation in
//! force, if any, exerts none of it either. One such search says little: ALPSO is stochastic, and
//! the wrench changes as the control logic's carrot runs ahead. A streak of them says the team
//! cannot push: every search since a moment found nothing, and the streak spans the search
//! back-off's whole ramp ([`crate::search_backoff::whole_ramp`]: as many searches, with as many
//! seeds, as the back-off makes of one problem until it waits its longest, and as long). Robots
//! that left and stand where the pushers would have to stand (rect-square's left edge with its
//! robot lost there: every normal on the three other edges points away from +x), robots too few
//! or too weak for the wrench — the search finds nothing either way, and the verdict does not
//! depend on why; the organizer node names the cause.
//!
//! Anything found — a formation reaching a part of the demand, a formation adopted, the team
//! changed — ends the streak.

use crate::search_backoff::whole_ramp;

/// The streak of searches that found nothing, of one organizer.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FruitlessSearches {
    /// Since when (s) every search found nothing, and how many.
    streak: Option<(f64, u32)>,
}

impl FruitlessSearches {
    /// Records a search at `t` (s): `reached` whether it (or the formation in force) exerts any
    /// part of the demand.
    pub fn searched(&mut self, t: f64, reached: bool) {
        self.streak = match (reached, self.streak) {
            (true, _) => None,
            (false, None) => Some((t, 1)),
            (false, Some((since, n))) => Some((since, n.saturating_add(1))),
        };
    }

    /// Something was found outside a search (a formation adopted, the team changed): the streak
    /// starts again.
    pub fn reset(&mut self) {
        self.streak = None;
    }

    /// `Some(how long, s)` once the searches since the streak began, at `t`, span the back-off's
    /// whole ramp in number and in time: the team cannot push. A time that is not a number
    /// never concludes.
    pub fn verdict(&self, t: f64) -> Option<f64> {
        let (since, n) = self.streak?;
        let (searches, window) = whole_ramp();
        let lasted = t - since;
        (n >= searches && lasted >= window).then_some(lasted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search_backoff::{SearchBackoff, SearchProblem};
    use geometry::Pose2;

    /// Runs `ticks` planning ticks of 0.5 s from 10 s through the back-off, with
    /// `found(k, t)` saying what the `k`-th search (at `t`) found; the time of the verdict.
    fn run(ticks: usize, mut found: impl FnMut(u32, f64) -> bool) -> Option<f64> {
        let problem = SearchProblem::new(Pose2::new(0.0, 0.0, 0.0), 0.005, &[0, 1, 2], None);
        let (mut backoff, mut streak) = (SearchBackoff::default(), FruitlessSearches::default());
        let mut k = 0;
        (0..ticks).map(|i| 10.0 + 0.5 * i as f64).find(|&t| {
            if backoff.should_search(t, &problem) {
                let f = found(k, t);
                k += 1;
                backoff.searched(t, problem, f);
                streak.searched(t, f);
            }
            streak.verdict(t).is_some()
        })
    }

    #[test]
    fn a_team_that_never_finds_anything_is_judged_after_the_backoffs_whole_ramp() {
        // Searches at 10, 10.5, 11.5, 13.5, 17.5 and 25.5 s: judged at the sixth, 15.5 s on.
        assert_eq!(run(200, |_, _| false), Some(25.5));
        let (searches, window) = whole_ramp();
        assert!(searches >= 2 && window > 0.0);
    }

    #[test]
    fn anything_found_starts_the_streak_again() {
        // A find at 17.5 s: the next streak starts at 18 s and ends 15 s and 6 searches later.
        let verdict = run(200, |_, t| t == 17.5).unwrap();
        assert!(verdict >= 18.0 + 15.0, "{verdict}");
        // Finding something at every fifth search never lets a verdict through.
        assert_eq!(run(400, |k, _| k % 5 == 4), None);
        let mut s = FruitlessSearches::default();
        for k in 0..40 {
            s.searched(k as f64, false);
        }
        assert!(s.verdict(40.0).is_some());
        s.reset();
        assert_eq!(s.verdict(40.0), None);
    }

    #[test]
    fn many_searches_in_a_moment_or_one_long_wait_are_no_verdict() {
        // The problem changes at every tick (the back-off searches each at once): 30 searches
        // in 14.5 s are not enough time.
        let mut s = FruitlessSearches::default();
        for k in 0..30 {
            s.searched(0.5 * k as f64, false);
        }
        assert_eq!(s.verdict(14.5), None);
        assert!(s.verdict(15.0).is_some());
        // Two searches a minute apart are not enough searches.
        let mut s = FruitlessSearches::default();
        s.searched(0.0, false);
        s.searched(60.0, false);
        assert_eq!(s.verdict(60.0), None);
        assert_eq!(s.verdict(f64::NAN), None);
    }
}
