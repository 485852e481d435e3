//! The grasp map `G(w) = [n(w_1) … n(w_N); ℓ(w_1) … ℓ(w_N)] ∈ ℝ^{3×N}` (paper eq. (1)): the wrench
//! on the object about its centre of mass per unit push of each robot.

use crate::{FeasibleSet, Vec3};
use nalgebra::Matrix3xX;
use thiserror::Error;

/// Output buffer and positions of different lengths.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{positions} positions but room for {columns} grasp-map columns")]
pub struct GraspError {
    /// Number of positions `w`.
    pub positions: usize,
    /// Length of the output buffer.
    pub columns: usize,
}

/// Writes the columns `g(w_i)` into `out` without allocating (positions are wrapped onto `I_e`).
pub fn grasp_columns_into(
    set: &FeasibleSet,
    positions: &[f64],
    out: &mut [Vec3],
) -> Result<(), GraspError> {
    if positions.len() != out.len() {
        return Err(GraspError {
            positions: positions.len(),
            columns: out.len(),
        });
    }
    for (col, &w) in out.iter_mut().zip(positions) {
        *col = set.generator(w);
    }
    Ok(())
}

/// The columns `g(w_i)` as a vector.
pub fn grasp_columns(set: &FeasibleSet, positions: &[f64]) -> Vec<Vec3> {
    positions.iter().map(|&w| set.generator(w)).collect()
}

/// The grasp map `G(w)` as a 3 × N matrix.
pub fn grasp_map(set: &FeasibleSet, positions: &[f64]) -> Matrix3xX<f64> {
    columns_to_matrix(&grasp_columns(set, positions))
}

/// Stacks columns into a 3 × N matrix.
pub fn columns_to_matrix(columns: &[Vec3]) -> Matrix3xX<f64> {
    Matrix3xX::from_columns(columns)
}

/// The wrench `G f = Σ f_i g_i` (pairs beyond the shorter slice are ignored).
pub fn wrench(columns: &[Vec3], forces: &[f64]) -> Vec3 {
    columns.iter().zip(forces).map(|(g, f)| g * *f).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ContactParams, Polygon};

    #[test]
    fn rectangle_columns_match_hand_computation() {
        let set = FeasibleSet::new(
            &Polygon::rectangle(0.56, 0.32).unwrap(),
            &ContactParams::default(),
        )
        .unwrap();
        // w = 0.25 on the bottom edge: contact at x = −0.28 + 0.03 + 0.25 = 0, pushing +y.
        let g = grasp_map(&set, &[0.25]);
        assert!((g.column(0) - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        let mut out = [Vec3::zeros(); 2];
        assert!(grasp_columns_into(&set, &[0.25], &mut out).is_err());
        grasp_columns_into(&set, &[0.25, 0.0], &mut out).unwrap();
        assert!((out[1] - Vec3::new(0.0, 1.0, -0.25)).norm() < 1e-12);
        let f = wrench(&out, &[1.0, 2.0]);
        assert!((f - Vec3::new(0.0, 3.0, -0.5)).norm() < 1e-12);
    }
}
