//! The velocity a navigating robot drives at when obstacles bound it: the one closest to the
//! velocity it wants among those that keep every bound `v · u ≤ allowed` (a unit direction `u`
//! towards an obstacle, the speed `allowed` the barrier leaves towards it).
//!
//! The bounds were once applied one after another, each dropping the part of the velocity
//! towards its obstacle. Two at an angle undo each other: a robot sliding along the object's
//! wall, its motion towards the wall dropped last, was sent into the teammate whose bound came
//! first, and pressed it 2.5 s (l-circle seed 4). Here all of them hold at once: the closest
//! point of their intersection, a 2-D quadratic programme solved exactly by its candidates (the
//! wanted velocity, its projection on each bound, each pair's corner). Allocation-free: the
//! bounds live in a fixed array.

use geometry::Vec2;

/// How many bounds are kept: the tightest, when more come within reach at once.
pub const MAX_BOUNDS: usize = 16;

/// A set of bounds `v · u ≤ allowed` on a planar velocity.
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    bounds: [(Vec2, f64); MAX_BOUNDS],
    len: usize,
    /// Bounds no velocity of at most this speed can break are not kept, m/s.
    reach: f64,
}

impl Bounds {
    /// No bounds yet, for velocities of at most `max_speed` (a bound that allows that much
    /// towards its obstacle cannot bind).
    pub fn new(max_speed: f64) -> Self {
        Bounds {
            bounds: [(Vec2::zeros(), 0.0); MAX_BOUNDS],
            len: 0,
            reach: max_speed,
        }
    }

    /// Adds `v · u ≤ allowed` (`u` a unit vector). When the set is full the loosest bound
    /// gives way to a tighter one. A bound that is not a number is a bound of zero: the robot
    /// does not move towards what it cannot measure.
    pub fn push(&mut self, u: Vec2, allowed: f64) {
        if !(u.x.is_finite() && u.y.is_finite()) {
            return;
        }
        let allowed = if allowed.is_nan() { 0.0 } else { allowed };
        if allowed >= self.reach {
            return;
        }
        if self.len < MAX_BOUNDS {
            self.bounds[self.len] = (u, allowed);
            self.len += 1;
            return;
        }
        let (loosest, &(_, a)) = self
            .bounds
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.1.total_cmp(&y.1.1))
            .expect("the set is full");
        if allowed < a {
            self.bounds[loosest] = (u, allowed);
        }
    }

    /// The bounds kept.
    pub fn as_slice(&self) -> &[(Vec2, f64)] {
        &self.bounds[..self.len]
    }

    fn holds(&self, v: Vec2) -> bool {
        const SLACK: f64 = 1e-9;
        self.as_slice().iter().all(|(u, a)| v.dot(u) <= a + SLACK)
    }

    /// The velocity closest to `wanted` that keeps every bound; standing still when no
    /// velocity keeps them all (the robot hemmed in from opposite sides).
    pub fn closest(&self, wanted: Vec2) -> Vec2 {
        if self.holds(wanted) {
            return wanted;
        }
        let mut best: Option<(f64, Vec2)> = None;
        let mut consider = |v: Vec2| {
            if self.holds(v) {
                let d = (v - wanted).norm_squared();
                if best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, v));
                }
            }
        };
        let b = self.as_slice();
        for (i, (ui, ai)) in b.iter().enumerate() {
            consider(wanted - ui * (wanted.dot(ui) - ai));
            for (uj, aj) in &b[i + 1..] {
                let det = ui.x * uj.y - ui.y * uj.x;
                if det.abs() > 1e-12 {
                    consider(Vec2::new(
                        (ai * uj.y - aj * ui.y) / det,
                        (ui.x * aj - uj.x * ai) / det,
                    ));
                }
            }
        }
        best.map_or(Vec2::zeros(), |(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(angle: f64) -> Vec2 {
        Vec2::new(angle.cos(), angle.sin())
    }

    #[test]
    fn two_bounds_at_an_angle_hold_together() {
        // A teammate ahead, the object's wall to the side and behind: one after the other, the
        // second sends the robot back towards the first; together both hold.
        let mut b = Bounds::new(1.0);
        b.push(unit(0.0), 0.0);
        b.push(unit(2.2), 0.0);
        let wanted = Vec2::new(0.1, 0.3);
        let v = b.closest(wanted);
        assert!(b.holds(v), "{v:?}");
        // One after the other, as before: the velocity breaks the first bound.
        let mut w = wanted;
        for (u, a) in b.as_slice() {
            let t = w.dot(u);
            if t > *a {
                w -= u * (t - a);
            }
        }
        assert!(w.dot(&unit(0.0)) > 0.1, "{w:?}");
    }

    #[test]
    fn hemmed_in_it_stands_still() {
        let mut b = Bounds::new(1.0);
        b.push(unit(0.0), -0.1);
        b.push(unit(std::f64::consts::PI), -0.1);
        assert_eq!(b.closest(Vec2::new(0.3, 0.1)), Vec2::zeros());
    }

    #[test]
    fn a_bound_that_is_not_a_number_stops_the_motion_towards_it() {
        let mut b = Bounds::new(1.0);
        b.push(unit(0.0), f64::NAN);
        let v = b.closest(Vec2::new(0.3, 0.1));
        assert!(v.x.abs() < 1e-12 && (v.y - 0.1).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn a_full_set_keeps_the_tightest() {
        let mut b = Bounds::new(1.0);
        for k in 0..MAX_BOUNDS {
            b.push(unit(0.1 * k as f64), 0.5);
        }
        b.push(unit(0.0), -0.2);
        assert!(b.as_slice().iter().any(|(_, a)| *a == -0.2));
        assert_eq!(b.as_slice().len(), MAX_BOUNDS);
    }

    proptest! {
        /// Against a brute-force search over a fine grid of velocities: the answer keeps every
        /// bound and no grid point that keeps them is closer to the wanted velocity.
        #[test]
        fn the_answer_is_the_closest_velocity_that_keeps_every_bound(
            wanted in (-0.3f64..0.3, -0.3f64..0.3),
            bounds in prop::collection::vec((0.0f64..std::f64::consts::TAU, -0.1f64..0.3), 0..5),
        ) {
            let wanted = Vec2::new(wanted.0, wanted.1);
            let mut b = Bounds::new(1.0);
            for (angle, a) in &bounds {
                b.push(unit(*angle), *a);
            }
            let v = b.closest(wanted);
            let step = 0.005;
            let mut grid_best: Option<f64> = None;
            for i in -120..=120 {
                for j in -120..=120 {
                    let g = Vec2::new(i as f64 * step, j as f64 * step);
                    if b.holds(g) {
                        let d = (g - wanted).norm();
                        grid_best = Some(grid_best.map_or(d, |x: f64| x.min(d)));
                    }
                }
            }
            match grid_best {
                Some(d) => {
                    prop_assert!(b.holds(v), "{v:?} breaks a bound");
                    prop_assert!((v - wanted).norm() <= d + 1e-9, "{:?} farther than the grid's {d}", v);
                }
                // Nothing on the grid keeps them (or only a sliver between its points).
                None => prop_assert!(b.holds(v) || v == Vec2::zeros()),
            }
        }
    }
}
