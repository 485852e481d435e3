//! A formation: the robots' positions `w ∈ I_e^N` resolved to contact points, with what the
//! organizer needs from it — grasp map, robot poses, free distances (constraint (3c)).

use crate::{ContactPoint, FeasibleSet, Pose2, Vec3};
use nalgebra::Matrix3xX;

/// Robots placed on a feasible set, in the object frame S.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    points: Vec<ContactPoint>,
    robot_radius: f64,
}

impl Formation {
    /// Resolves positions (wrapped onto `I_e`) to contact points.
    pub fn new(set: &FeasibleSet, positions: &[f64]) -> Self {
        Self {
            points: positions.iter().map(|&w| set.point(w)).collect(),
            robot_radius: set.params().robot_radius,
        }
    }

    /// The contact points, one per robot, in the order of the positions.
    pub fn points(&self) -> &[ContactPoint] {
        &self.points
    }

    /// Grasp-map columns `[n_i; ℓ_i]`.
    pub fn columns(&self) -> Vec<Vec3> {
        self.points.iter().map(ContactPoint::generator).collect()
    }

    /// The grasp map `G(w)`.
    pub fn grasp_map(&self) -> Matrix3xX<f64> {
        Matrix3xX::from_columns(&self.columns())
    }

    /// Each robot's pose in S (centre, sensor axis along the pushing normal).
    pub fn robot_poses(&self) -> Vec<Pose2> {
        self.points
            .iter()
            .map(|p| Pose2::new(p.robot_center.x, p.robot_center.y, p.heading))
            .collect()
    }

    /// Smallest free distance between two robot discs (centre distance − 2 r), m; `+∞` for fewer
    /// than two robots. Constraint (3c) asks for at least `d_min − 2 r`.
    pub fn min_free_distance(&self) -> f64 {
        let mut best = f64::INFINITY;
        for (i, a) in self.points.iter().enumerate() {
            for b in &self.points[i + 1..] {
                best = best.min(free_distance(a, b, self.robot_radius));
            }
        }
        best
    }
}

/// Free distance between two robot discs of radius `robot_radius` at these positions, m.
#[inline]
pub fn free_distance(a: &ContactPoint, b: &ContactPoint, robot_radius: f64) -> f64 {
    (a.robot_center - b.robot_center).norm() - 2.0 * robot_radius
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ContactParams, Polygon};

    #[test]
    fn two_robots_on_one_edge() {
        let set = FeasibleSet::new(
            &Polygon::rectangle(0.56, 0.32).unwrap(),
            &ContactParams::default(),
        )
        .unwrap();
        let f = Formation::new(&set, &[0.0, 0.4]);
        assert!((f.min_free_distance() - (0.4 - 0.27)).abs() < 1e-12);
        let poses = f.robot_poses();
        assert!((poses[1].theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(f.grasp_map().ncols(), 2);
    }
}
