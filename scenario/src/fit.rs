//! Whether `count` robots fit on the object at the least spacing `d_min`.
//!
//! Robot centres on one piece of the feasible contact set lie on one straight line (the dilated
//! edge), so along a piece of length `L` at most `⌊L / d_min⌋ + 1` centres are `d_min` apart.
//! Summed over the pieces this bounds how many robots the object can take at all; fewer places
//! than robots means no formation exists and the team would idle to the time limit.

use geometry::FeasibleSet;

/// Tolerance on a piece's length, m: a piece exactly `k · d_min` long holds `k + 1` robots.
const LENGTH_TOLERANCE: f64 = 1e-9;

/// An upper bound on the number of robot centres on `set` that are pairwise at least `d_min`
/// apart (exact for a single straight piece).
pub fn max_robots(set: &FeasibleSet, d_min: f64) -> usize {
    set.pieces()
        .iter()
        .map(|p| ((p.length + LENGTH_TOLERANCE) / d_min).floor() as usize + 1)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::{ContactParams, Polygon, Vec2};
    use proptest::prelude::*;

    fn set_of(w: f64, h: f64) -> FeasibleSet {
        FeasibleSet::new(
            &Polygon::rectangle(w, h).unwrap(),
            &ContactParams::default(),
        )
        .unwrap()
    }

    #[test]
    fn a_small_box_takes_few_robots() {
        let set = set_of(0.56, 0.32);
        let n = max_robots(&set, 0.32);
        // Every piece is shorter than 0.56 m: at most 2 centres on each of the 4 pieces.
        assert!((4..=8).contains(&n), "{n}");
        assert!(n < 16);
    }

    proptest! {
        /// Against independent truth: robots placed greedily along each piece, `d_min` apart
        /// in Euclidean distance from every robot already placed, never outnumber the bound.
        #[test]
        fn greedy_placement_never_beats_the_bound(
            w in 0.4..2.0f64, h in 0.4..2.0f64, d in 0.28..0.8f64,
        ) {
            let set = set_of(w, h);
            let mut placed: Vec<Vec2> = Vec::new();
            for p in set.pieces() {
                let mut s = 0.0;
                while s <= p.length + 1e-12 {
                    let c = set.point(p.w_start + s.min(p.length * (1.0 - 1e-12))).robot_center;
                    if placed.iter().all(|q| (q - c).norm() >= d - 1e-9) {
                        placed.push(c);
                    }
                    s += 0.005;
                }
            }
            prop_assert!(placed.len() <= max_robots(&set, d));
        }
    }
}
