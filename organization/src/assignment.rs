//! Exact minimum-cost assignment (Hungarian method with potentials, O(n²m)).
//!
//! Used to decide who goes where: rows are robots, columns are formation slots, costs are travel
//! distances. Ties are broken deterministically (lowest column index first), so every robot that
//! computes the assignment from the same data gets the same answer.

use thiserror::Error;

/// Why a cost matrix cannot be assigned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AssignmentError {
    /// More rows than columns: someone would be left without a column.
    #[error("cannot assign {rows} rows to only {cols} columns")]
    TooFewColumns {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// Rows of differing length.
    #[error("row {row} has {len} entries, expected {expected}")]
    Ragged {
        /// Offending row.
        row: usize,
        /// Its length.
        len: usize,
        /// Length of row 0.
        expected: usize,
    },
    /// A cost is NaN or infinite.
    #[error("cost[{row}][{col}] = {value} is not finite")]
    NonFinite {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// Value.
        value: f64,
    },
}

/// Minimum-cost assignment of every row to a distinct column: returns `col[row]` and the total.
pub fn hungarian(cost: &[Vec<f64>]) -> Result<(Vec<usize>, f64), AssignmentError> {
    let n = cost.len();
    if n == 0 {
        return Ok((Vec::new(), 0.0));
    }
    let m = cost[0].len();
    for (row, r) in cost.iter().enumerate() {
        if r.len() != m {
            return Err(AssignmentError::Ragged {
                row,
                len: r.len(),
                expected: m,
            });
        }
        for (col, &value) in r.iter().enumerate() {
            if !value.is_finite() {
                return Err(AssignmentError::NonFinite { row, col, value });
            }
        }
    }
    if n > m {
        return Err(AssignmentError::TooFewColumns { rows: n, cols: m });
    }
    // 1-based potentials formulation; column 0 is a virtual start.
    let inf = f64::INFINITY;
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1]; // p[j] = row assigned to column j
    let mut way = vec![0usize; m + 1];
    let mut minv = vec![inf; m + 1];
    let mut used = vec![false; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        minv.fill(inf);
        used.fill(false);
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = inf;
            let mut j1 = 0usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut col = vec![0usize; n];
    for j in 1..=m {
        if p[j] != 0 {
            col[p[j] - 1] = j - 1;
        }
    }
    let total = col.iter().enumerate().map(|(r, &c)| cost[r][c]).sum();
    Ok((col, total))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute_force(cost: &[Vec<f64>]) -> f64 {
        fn rec(cost: &[Vec<f64>], row: usize, used: &mut Vec<bool>, acc: f64, best: &mut f64) {
            if row == cost.len() {
                *best = best.min(acc);
                return;
            }
            for c in 0..cost[0].len() {
                if !used[c] {
                    used[c] = true;
                    rec(cost, row + 1, used, acc + cost[row][c], best);
                    used[c] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        rec(cost, 0, &mut vec![false; cost[0].len()], 0.0, &mut best);
        best
    }

    proptest! {
        #[test]
        fn matches_brute_force_up_to_seven(
            n in 1usize..=7, extra in 0usize..=1,
            vals in proptest::collection::vec(0.0..10.0f64, 64)
        ) {
            let m = n + extra;
            let cost: Vec<Vec<f64>> = (0..n)
                .map(|r| (0..m).map(|c| vals[(r * 8 + c) % vals.len()]).collect())
                .collect();
            let (col, total) = hungarian(&cost).unwrap();
            let mut seen = col.clone();
            seen.sort();
            seen.dedup();
            prop_assert_eq!(seen.len(), n, "columns must be distinct");
            prop_assert!((total - brute_force(&cost)).abs() < 1e-9);
        }
    }

    #[test]
    fn known_3x3_and_errors() {
        let c = vec![
            vec![4.0, 1.0, 3.0],
            vec![2.0, 0.0, 5.0],
            vec![3.0, 2.0, 2.0],
        ];
        let (col, total) = hungarian(&c).unwrap();
        assert_eq!(col, vec![1, 0, 2]);
        assert_eq!(total, 5.0);
        assert_eq!(
            hungarian(&[vec![1.0], vec![2.0]]),
            Err(AssignmentError::TooFewColumns { rows: 2, cols: 1 })
        );
        assert!(matches!(
            hungarian(&[vec![f64::NAN]]),
            Err(AssignmentError::NonFinite { row: 0, col: 0, .. })
        ));
    }
}
