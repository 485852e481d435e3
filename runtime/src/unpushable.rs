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
//! changed — ends the streak. So does the object advancing [`ADVANCE_M`] along its path since
//! the streak began: a team that moves its object can push it, whatever the evaluator makes of
//! its formation (a triangle spun on the spot by a formation whose zonotope, by the evaluator,
//! reached none of the look-ahead's torque was stopped as unable to push after 15 s of turning
//! it along its path).

use crate::search_backoff::whole_ramp;

/// How far the object must advance along its path during a streak to end it, m: the control
/// logic's test of an object that does not move (`immovable_advance_m`'s default) in the
/// organizer's terms.
pub const ADVANCE_M: f64 = 0.01;

/// The streak of searches that found nothing, of one organizer.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FruitlessSearches {
    /// Since when (s) every search found nothing, how many, and where along the path the object
    /// was when it began (m; NaN when unknown).
    streak: Option<(f64, u32, f64)>,
}

impl FruitlessSearches {
    /// Records a search at `t` (s): `reached` whether it (or the formation in force) exerts any
    /// part of the demand; `progress_m` how far along its path the object is, m (NaN when not
    /// known: then only a find ends the streak).
    pub fn searched(&mut self, t: f64, reached: bool, progress_m: f64) {
        self.streak = match (reached, self.streak) {
            (true, _) => None,
            (false, Some((_, _, from))) if progress_m - from >= ADVANCE_M => None,
            (false, None) => Some((t, 1, progress_m)),
            (false, Some((since, n, from))) => Some((since, n.saturating_add(1), from)),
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
        let (since, n, _) = self.streak?;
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
                streak.searched(t, f, f64::NAN);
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
            s.searched(k as f64, false, 0.0);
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
            s.searched(0.5 * k as f64, false, f64::NAN);
        }
        assert_eq!(s.verdict(14.5), None);
        assert!(s.verdict(15.0).is_some());
        // Two searches a minute apart are not enough searches.
        let mut s = FruitlessSearches::default();
        s.searched(0.0, false, 0.0);
        s.searched(60.0, false, 0.0);
        assert_eq!(s.verdict(60.0), None);
        assert_eq!(s.verdict(f64::NAN), None);
    }

    #[test]
    fn a_team_that_moves_its_object_is_no_verdict() {
        // Forty fruitless searches a second apart while the object creeps 1 mm per search: it
        // passes 1 cm every 10 searches (10 s, inside the ramp's 15 s), and each time the
        // streak starts again.
        let mut s = FruitlessSearches::default();
        for k in 0..40 {
            s.searched(k as f64, false, 0.001 * k as f64);
            assert_eq!(s.verdict(k as f64 + 0.5), None, "search {k}");
        }
        // Standing still (under 1 cm in all), the same searches conclude.
        let mut s = FruitlessSearches::default();
        for k in 0..40 {
            s.searched(k as f64, false, 0.0002 * k as f64);
        }
        assert!(s.verdict(40.0).is_some());
        // An unknown position ends nothing, and NaN never hides the verdict.
        let mut s = FruitlessSearches::default();
        for k in 0..40 {
            s.searched(k as f64, false, if k == 0 { 0.0 } else { f64::NAN });
        }
        assert!(s.verdict(40.0).is_some());
    }
}
