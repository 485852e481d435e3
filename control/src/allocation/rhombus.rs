//! The softened wrench constraint `C_⋄ w ≤ d_⋄` (plus equality rows where a softening is zero).

use super::config::Softening;
use geometry::{Vec2, Vec3};

/// Below this norm (N) `f_t,des` has no direction; the rhombus is then axis-aligned with `S`
/// (`d̂ = x̂_S`), which keeps the constraint continuous in the magnitude of the across/along widths.
pub const DIRECTIONLESS_FORCE: f64 = 1e-9;

/// Whether a wrench-space row is an inequality `c·w ≤ d` or an equality `c·w = d`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// `c·w ≤ d`.
    Inequality,
    /// `c·w = d`.
    Equality,
}

/// One row of the softened constraint in wrench space `w = [f_x, f_y, τ]` (object frame S).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchRow {
    /// Row `c` (dimensionless for the force part, 1/m-free: applied to `[N, N, N·m]`).
    pub c: Vec3,
    /// Right-hand side `d`, in the units of `c·w`.
    pub d: f64,
    /// Inequality or equality.
    pub kind: RowKind,
}

/// The rows of (4b) for one `f_d`: at most 6 (4 rhombus + 2 torque); a zero softening parameter
/// replaces its pair of rows by one equality, so there are at most 3 equalities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SofteningRows {
    rows: [WrenchRow; 6],
    len: usize,
}

impl SofteningRows {
    /// Builds the rows for desired wrench `f_d` (in S) and the softening parameters.
    ///
    /// Rhombus (`a`, `b` > 0): `|d̂·Δ|/a + |d̂⊥·Δ|/b ≤ 1`, `Δ = f_t − f_t,des`, as the four rows
    /// `(±d̂/a ± d̂⊥/b)·f_t ≤ 1 + (±d̂/a ± d̂⊥/b)·f_t,des`. If `a = 0` (or `b = 0`) the rhombus is
    /// the segment across (along) `d̂`: one equality plus two bounds. Torque: `|τ − τ_des| ≤ Δτ`,
    /// or `τ = τ_des` for `Δτ = 0`. `d̂ = x̂_S` when `‖f_t,des‖ <` [`DIRECTIONLESS_FORCE`].
    pub fn new(f_d: Vec3, softening: &Softening) -> Self {
        let ft = Vec2::new(f_d.x, f_d.y);
        let norm = ft.norm();
        let dir = if norm > DIRECTIONLESS_FORCE {
            ft / norm
        } else {
            Vec2::new(1.0, 0.0)
        };
        let perp = Vec2::new(-dir.y, dir.x);
        let (a, b) = (softening.along, softening.across);
        let mut out = Self {
            rows: [WrenchRow {
                c: Vec3::zeros(),
                d: 0.0,
                kind: RowKind::Inequality,
            }; 6],
            len: 0,
        };
        let force_row = |v: Vec2, d: f64, kind| WrenchRow {
            c: Vec3::new(v.x, v.y, 0.0),
            d,
            kind,
        };
        if a > 0.0 && b > 0.0 {
            for (s1, s2) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let v = dir * (s1 / a) + perp * (s2 / b);
                out.push(force_row(v, 1.0 + v.dot(&ft), RowKind::Inequality));
            }
        } else {
            // A zero half-diagonal pins that direction; the other one (if any) is a bound pair.
            for (u, half) in [(dir, a), (perp, b)] {
                if half > 0.0 {
                    out.push(force_row(u, u.dot(&ft) + half, RowKind::Inequality));
                    out.push(force_row(-u, -u.dot(&ft) + half, RowKind::Inequality));
                } else {
                    out.push(force_row(u, u.dot(&ft), RowKind::Equality));
                }
            }
        }
        let dt = softening.torque;
        let tau = Vec3::new(0.0, 0.0, 1.0);
        if dt > 0.0 {
            out.push(WrenchRow {
                c: tau,
                d: f_d.z + dt,
                kind: RowKind::Inequality,
            });
            out.push(WrenchRow {
                c: -tau,
                d: -f_d.z + dt,
                kind: RowKind::Inequality,
            });
        } else {
            out.push(WrenchRow {
                c: tau,
                d: f_d.z,
                kind: RowKind::Equality,
            });
        }
        out
    }

    fn push(&mut self, row: WrenchRow) {
        self.rows[self.len] = row;
        self.len += 1;
    }

    /// The rows.
    pub fn rows(&self) -> &[WrenchRow] {
        &self.rows[..self.len]
    }

    /// True when wrench `w` satisfies every row within `tol` (same units as the rows).
    pub fn contains(&self, w: Vec3, tol: f64) -> bool {
        self.rows().iter().all(|r| match r.kind {
            RowKind::Inequality => r.c.dot(&w) <= r.d + tol,
            RowKind::Equality => (r.c.dot(&w) - r.d).abs() <= tol,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct reading of the rhombus definition, independent of the row construction.
    fn in_rhombus(f_d: Vec3, s: &Softening, w: Vec3) -> bool {
        let ft = Vec2::new(f_d.x, f_d.y);
        let dir = if ft.norm() > DIRECTIONLESS_FORCE {
            ft.normalize()
        } else {
            Vec2::new(1.0, 0.0)
        };
        let perp = Vec2::new(-dir.y, dir.x);
        let delta = Vec2::new(w.x, w.y) - ft;
        let (u, v) = (dir.dot(&delta).abs(), perp.dot(&delta).abs());
        u / s.along + v / s.across <= 1.0 && (w.z - f_d.z).abs() <= s.torque
    }

    #[test]
    fn rows_match_rhombus_definition() {
        let s = Softening {
            along: 0.7,
            across: 0.3,
            torque: 0.1,
        };
        let f_d = Vec3::new(2.0, -1.0, 0.2);
        let rows = SofteningRows::new(f_d, &s);
        assert_eq!(rows.rows().len(), 6);
        let mut k = 0u64;
        for i in -20..=20 {
            for j in -20..=20 {
                for t in [-0.15, -0.05, 0.0, 0.09, 0.11] {
                    let w = f_d + Vec3::new(i as f64 * 0.04, j as f64 * 0.04, t);
                    let a = rows.contains(w, 0.0);
                    let b = in_rhombus(f_d, &s, w);
                    // Points on the boundary may differ by rounding; skip those.
                    let ft = Vec2::new(f_d.x, f_d.y).normalize();
                    let p = Vec2::new(-ft.y, ft.x);
                    let d = Vec2::new(w.x - f_d.x, w.y - f_d.y);
                    let m = (ft.dot(&d).abs() / s.along + p.dot(&d).abs() / s.across - 1.0).abs();
                    if m > 1e-9 {
                        assert_eq!(a, b, "w = {w:?}");
                        k += 1;
                    }
                }
            }
        }
        assert!(k > 1000);
    }

    #[test]
    fn zero_softening_gives_three_equalities() {
        let rows = SofteningRows::new(
            Vec3::new(1.0, 2.0, 0.3),
            &Softening {
                along: 0.0,
                across: 0.0,
                torque: 0.0,
            },
        );
        assert_eq!(rows.rows().len(), 3);
        assert!(rows.rows().iter().all(|r| r.kind == RowKind::Equality));
        assert!(rows.contains(Vec3::new(1.0, 2.0, 0.3), 1e-12));
        assert!(!rows.contains(Vec3::new(1.0, 2.01, 0.3), 1e-6));
    }

    #[test]
    fn half_zero_softening_is_a_segment() {
        let s = Softening {
            along: 0.5,
            across: 0.0,
            torque: 0.1,
        };
        let f_d = Vec3::new(0.0, 3.0, 0.0);
        let rows = SofteningRows::new(f_d, &s);
        assert_eq!(rows.rows().len(), 5);
        assert!(rows.contains(Vec3::new(0.0, 3.4, 0.05), 1e-12));
        assert!(!rows.contains(Vec3::new(0.0, 3.6, 0.0), 1e-12));
        assert!(!rows.contains(Vec3::new(0.01, 3.0, 0.0), 1e-6));
    }

    #[test]
    fn zero_force_uses_axis_aligned_rhombus() {
        let s = Softening::default();
        let rows = SofteningRows::new(Vec3::zeros(), &s);
        assert!(rows.contains(Vec3::new(s.along * 0.99, 0.0, 0.0), 0.0));
        assert!(!rows.contains(Vec3::new(0.0, s.across * 1.01, 0.0), 0.0));
    }
}
