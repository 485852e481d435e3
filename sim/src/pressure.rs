//! The floor's normal load under the object when its centre of mass is off the footprint's
//! centroid: a pressure linear over the footprint, `p(x) = g (a + b·x)` (object frame, origin at
//! the centroid).
//!
//! How a rigid object's weight spreads over a flat floor is statically indeterminate; the model
//! here is a flat plate whose areal density varies linearly, `ρ(x) = a + b·x`, each piece resting
//! on the floor below it. It is the simplest distribution that can put the resultant anywhere:
//! three unknowns for the three conditions (the weight `m g` and its two moments `m g c`), and it
//! is the distribution a plate with a heavier side actually has. `a` and `b` are fitted on the
//! support points themselves (each carries `g ρ(r_k) A_k`, the exact load of its clipped cell), so
//! their loads sum to `m g` and their first moment is `m g c` exactly, not only as the grid
//! spacing tends to zero. An offset whose fit is negative at a vertex of the footprint (a linear
//! function is smallest at a vertex) would need the floor to pull: it is refused, with the largest
//! offset in that direction the model can carry. The moment of inertia about the mass centre is
//! that of the same plate, `∫ ρ |x − c|² dA`, integrated exactly over the polygon.

use crate::SimError;
use crate::support::SupportPoint;
use geometry::{Polygon, Vec2, cross2};

/// Integrals of `1`, `x`, `x xᵀ` and `x |x|²` over a polygon (origin of its coordinates), exact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// `∫ dA`, m².
    pub area: f64,
    /// `∫ x dA`, m³.
    pub first: Vec2,
    /// `∫ x², ∫ x y, ∫ y²` (dA), m⁴.
    pub second: [f64; 3],
    /// `∫ x |x|² dA`, m⁵.
    pub third: Vec2,
}

/// Exact moments of `poly`: the signed sum over its edges of the triangles (origin, a, b), each
/// integrated by a quadrature exact for cubics (Strang & Fix's four-point rule: the centroid
/// with weight −27/48 and the points (3/5, 1/5, 1/5) with 25/48).
pub fn moments(poly: &Polygon) -> Moments {
    let mut m = Moments {
        area: 0.0,
        first: Vec2::zeros(),
        second: [0.0; 3],
        third: Vec2::zeros(),
    };
    for (a, b) in poly.edges() {
        let area = 0.5 * cross2(a, b);
        let centre = (a + b) / 3.0;
        let nodes = [
            (centre, -27.0 / 48.0),
            (a * 0.2 + b * 0.2, 25.0 / 48.0),
            (a * 0.6 + b * 0.2, 25.0 / 48.0),
            (a * 0.2 + b * 0.6, 25.0 / 48.0),
        ];
        m.area += area;
        for (x, w) in nodes {
            let wa = w * area;
            m.first += x * wa;
            m.second[0] += x.x * x.x * wa;
            m.second[1] += x.x * x.y * wa;
            m.second[2] += x.y * x.y * wa;
            m.third += x * (x.norm_squared() * wa);
        }
    }
    m
}

/// The linear areal density `ρ(x) = a + b·x`, kg/m², of an object of `mass` with its mass centre
/// at `com` (object frame, origin at the footprint's centroid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearDensity {
    /// Density at the centroid, kg/m².
    pub a: f64,
    /// Gradient, kg/m³.
    pub b: Vec2,
}

impl LinearDensity {
    /// Density at `x`, kg/m².
    pub fn at(&self, x: Vec2) -> f64 {
        self.a + self.b.dot(&x)
    }

    /// Fits `a`, `b` on the support points so that `Σ ρ(r_k) A_k = mass` and
    /// `Σ ρ(r_k) A_k r_k = mass · com`, and checks that the density is nowhere negative on
    /// `shape` (the footprint the points cover).
    pub fn fit(
        shape: &Polygon,
        points: &[SupportPoint],
        mass: f64,
        com: Vec2,
    ) -> Result<Self, SimError> {
        let refuse = |reason: String| SimError::CenterOfMass {
            x: com.x,
            y: com.y,
            reason,
        };
        if shape.signed_distance(com) >= 0.0 {
            return Err(refuse(
                "the centre of mass must lie strictly inside the footprint".into(),
            ));
        }
        // Normal equations of the three conditions (a symmetric 3 × 3 system).
        let mut h = [0.0f64; 6]; // [11, 1x, 1y, xx, xy, yy]
        for p in points {
            let (x, y, w) = (p.r.x, p.r.y, p.area);
            h[0] += w;
            h[1] += w * x;
            h[2] += w * y;
            h[3] += w * x * x;
            h[4] += w * x * y;
            h[5] += w * y * y;
        }
        let [a, bx, by] = solve_sym3(h, [mass, mass * com.x, mass * com.y]).ok_or_else(|| {
            refuse("the support points cannot carry a linear pressure (degenerate grid)".into())
        })?;
        let rho = Self {
            a,
            b: Vec2::new(bx, by),
        };
        let (worst, low) = shape.vertices().iter().map(|&v| (v, rho.at(v))).fold(
            (Vec2::zeros(), f64::INFINITY),
            |acc, x| {
                if x.1 < acc.1 { x } else { acc }
            },
        );
        if low.is_nan() || low < 0.0 {
            // b is linear in com: the offset t·com keeps every vertex at or above zero while
            // a + t b·v ≥ 0 for all v.
            let t = shape
                .vertices()
                .iter()
                .map(|&v| rho.b.dot(&v))
                .filter(|&bv| bv < 0.0)
                .map(|bv| a / -bv)
                .fold(f64::INFINITY, f64::min);
            return Err(refuse(format!(
                "a linear floor pressure with its resultant there would be negative ({:.3} of the mean) at the footprint's vertex ({:.3}, {:.3}); in this direction the offset can be at most {:.4} m",
                low / a,
                worst.x,
                worst.y,
                t * com.norm()
            )));
        }
        Ok(rho)
    }

    /// Moment of inertia about `com` of the plate with this density on `shape`, kg·m²:
    /// `∫ ρ |x − c|² dA`, exact.
    pub fn inertia_about(&self, shape: &Polygon, com: Vec2) -> f64 {
        let m = moments(shape);
        let [sxx, sxy, syy] = m.second;
        let sb = Vec2::new(
            sxx * self.b.x + sxy * self.b.y,
            sxy * self.b.x + syy * self.b.y,
        );
        // ∫ (a + b·x)(|x|² − 2 c·x + |c|²) dA, term by term.
        let about_origin = self.a * (sxx + syy) + self.b.dot(&m.third);
        let cross = 2.0 * com.dot(&(m.first * self.a + sb));
        let mass = self.a * m.area + self.b.dot(&m.first);
        about_origin - cross + com.norm_squared() * mass
    }
}

/// Solves `H x = r` for a symmetric positive definite 3 × 3 `H` (upper triangle
/// `[00, 01, 02, 11, 12, 22]`) by Cholesky; `None` if it is not positive definite.
fn solve_sym3(h: [f64; 6], r: [f64; 3]) -> Option<[f64; 3]> {
    let [a00, a01, a02, a11, a12, a22] = h;
    let ok = |x: f64| x > 0.0; // false for NaN
    if !ok(a00) {
        return None;
    }
    let l00 = a00.sqrt();
    let l10 = a01 / l00;
    let l20 = a02 / l00;
    let d1 = a11 - l10 * l10;
    if !ok(d1) {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (a12 - l20 * l10) / l11;
    let d2 = a22 - l20 * l20 - l21 * l21;
    if !ok(d2) {
        return None;
    }
    let l22 = d2.sqrt();
    let y0 = r[0] / l00;
    let y1 = (r[1] - l10 * y0) / l11;
    let y2 = (r[2] - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    Some([x0, x1, x2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::support::support_grid;
    use geometry::boxes::{PaperObject, outline};

    /// Midpoint rule on a fine grid: the independent reference of the moments.
    fn grid_moments(poly: &Polygon, h: f64) -> Moments {
        let (lo, hi) = poly.bounds();
        let nx = ((hi.x - lo.x) / h).ceil() as usize;
        let ny = ((hi.y - lo.y) / h).ceil() as usize;
        let mut m = Moments {
            area: 0.0,
            first: Vec2::zeros(),
            second: [0.0; 3],
            third: Vec2::zeros(),
        };
        for i in 0..nx {
            for j in 0..ny {
                let x = Vec2::new(lo.x + (i as f64 + 0.5) * h, lo.y + (j as f64 + 0.5) * h);
                if poly.contains(x) {
                    let w = h * h;
                    m.area += w;
                    m.first += x * w;
                    m.second[0] += x.x * x.x * w;
                    m.second[1] += x.x * x.y * w;
                    m.second[2] += x.y * x.y * w;
                    m.third += x * (x.norm_squared() * w);
                }
            }
        }
        m
    }

    #[test]
    fn moments_of_a_rectangle_match_their_closed_forms() {
        // [0, w] × [0, h]: ∫x = w²h/2, ∫x² = w³h/3, ∫xy = w²h²/4, ∫x|x|² = w⁴h/4 + w²h³/6.
        let (w, h) = (0.3, 0.2);
        let poly = Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ])
        .unwrap();
        let m = moments(&poly);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs().max(1e-6);
        assert!(close(m.area, w * h));
        assert!(close(m.first.x, w * w * h / 2.0) && close(m.first.y, w * h * h / 2.0));
        assert!(close(m.second[0], w.powi(3) * h / 3.0));
        assert!(close(m.second[1], w * w * h * h / 4.0));
        assert!(close(m.second[2], w * h.powi(3) / 3.0));
        assert!(close(
            m.third.x,
            w.powi(4) * h / 4.0 + w * w * h.powi(3) / 6.0
        ));
        assert!(close(
            m.third.y,
            h.powi(4) * w / 4.0 + h * h * w.powi(3) / 6.0
        ));
    }

    #[test]
    fn moments_of_the_paper_shapes_match_a_fine_grid() {
        for obj in [PaperObject::Plus, PaperObject::T, PaperObject::L] {
            let (poly, _) = outline(&obj.layout()).unwrap().centered();
            let m = moments(&poly);
            let g = grid_moments(&poly, 0.002);
            assert!((m.area - poly.area()).abs() < 1e-12);
            let r = poly.max_radius();
            let tol = |k: i32| 2e-3 * m.area * r.powi(k);
            assert!((m.first - g.first).norm() < tol(1), "{obj:?}");
            for k in 0..3 {
                assert!((m.second[k] - g.second[k]).abs() < tol(2), "{obj:?}");
            }
            assert!((m.third - g.third).norm() < tol(3), "{obj:?}");
            // Against the polygon's own polar moment.
            let j = (m.second[0] + m.second[2]) / m.area;
            assert!((j - poly.polar_inertia_per_mass()).abs() < 1e-12);
        }
    }

    #[test]
    fn the_fit_carries_the_weight_through_the_mass_centre() {
        let (shape, _) = outline(&PaperObject::L.layout()).unwrap().centered();
        let pts = support_grid(&shape, 0.04).unwrap();
        let mass = 0.36;
        let com = Vec2::new(0.02, -0.015);
        let rho = LinearDensity::fit(&shape, &pts, mass, com).unwrap();
        let total: f64 = pts.iter().map(|p| rho.at(p.r) * p.area).sum();
        let moment: Vec2 = pts.iter().map(|p| p.r * (rho.at(p.r) * p.area)).sum();
        assert!((total - mass).abs() < 1e-14);
        assert!((moment - com * mass).norm() < 1e-15);
        assert!(shape.vertices().iter().all(|&v| rho.at(v) > 0.0));
    }

    #[test]
    fn inertia_of_the_plate_matches_a_fine_grid() {
        let shape = Polygon::rectangle(0.56, 0.32).unwrap();
        let pts = support_grid(&shape, 0.04).unwrap();
        let com = Vec2::new(0.05, 0.02);
        let rho = LinearDensity::fit(&shape, &pts, 0.48, com).unwrap();
        let i = rho.inertia_about(&shape, com);
        let h = 0.001;
        let mut brute = 0.0;
        for ix in 0..560 {
            for iy in 0..320 {
                let x = Vec2::new(-0.28 + (ix as f64 + 0.5) * h, -0.16 + (iy as f64 + 0.5) * h);
                brute += rho.at(x) * (x - com).norm_squared() * h * h;
            }
        }
        // The midpoint rule itself is off by about h²/12 per unit area in ∫|x|² (2e-6 here).
        assert!((i - brute).abs() < 2e-5 * brute, "{i} vs {brute}");
        // With no offset it is the uniform plate's.
        let uniform = LinearDensity::fit(&shape, &pts, 0.48, Vec2::zeros()).unwrap();
        let i0 = uniform.inertia_about(&shape, Vec2::zeros());
        assert!((i0 - 0.48 * shape.polar_inertia_per_mass()).abs() < 1e-15);
    }

    proptest::proptest! {
        /// Any offset is either carried — the loads sum to m g with the moment m g c, and no
        /// vertex's density is negative — or refused; a refusal for negative pressure names the
        /// largest offset in that direction, and 0.99 of it is carried.
        #[test]
        fn every_offset_is_carried_exactly_or_refused_with_the_limit(
            which in 0usize..4,
            angle in 0.0..std::f64::consts::TAU,
            frac in 0.0..0.6f64,
        ) {
            let obj = [PaperObject::Rectangle, PaperObject::Plus, PaperObject::T, PaperObject::L][which];
            let (shape, _) = outline(&obj.layout()).unwrap().centered();
            let pts = support_grid(&shape, 0.04).unwrap();
            let mass = 0.12 * obj.layout().len() as f64;
            let dir = Vec2::new(angle.cos(), angle.sin());
            let com = dir * (frac * shape.max_radius());
            match LinearDensity::fit(&shape, &pts, mass, com) {
                Ok(rho) => {
                    let total: f64 = pts.iter().map(|p| rho.at(p.r) * p.area).sum();
                    let moment: Vec2 = pts.iter().map(|p| p.r * (rho.at(p.r) * p.area)).sum();
                    proptest::prop_assert!((total - mass).abs() < 1e-12);
                    proptest::prop_assert!((moment - com * mass).norm() < 1e-12);
                    proptest::prop_assert!(shape.vertices().iter().all(|&v| rho.at(v) >= 0.0));
                    proptest::prop_assert!(shape.signed_distance(com) < 0.0);
                }
                Err(SimError::CenterOfMass { reason, .. }) if reason.contains("at most") => {
                    let limit: f64 = reason
                        .rsplit("at most ")
                        .next()
                        .and_then(|t| t.trim_end_matches(" m").parse().ok())
                        .expect("the limit in metres");
                    proptest::prop_assert!(limit < com.norm());
                    let inside = dir * (0.99 * limit);
                    if shape.signed_distance(inside) < 0.0 {
                        proptest::prop_assert!(LinearDensity::fit(&shape, &pts, mass, inside).is_ok());
                    }
                }
                Err(e) => proptest::prop_assert!(shape.signed_distance(com) >= 0.0, "{}", e),
            }
        }
    }

    #[test]
    fn offsets_needing_negative_pressure_or_outside_the_footprint_are_refused() {
        // A uniform-width strip: a + b x ≥ 0 at x = −w/2 holds up to c = w/6.
        let (w, h) = (0.56, 0.32);
        let shape = Polygon::rectangle(w, h).unwrap();
        let pts = support_grid(&shape, 0.04).unwrap();
        assert!(LinearDensity::fit(&shape, &pts, 0.48, Vec2::new(0.9 * w / 6.0, 0.0)).is_ok());
        let e = LinearDensity::fit(&shape, &pts, 0.48, Vec2::new(1.2 * w / 6.0, 0.0)).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("negative"), "{text}");
        assert!(text.contains("at most"), "{text}");
        let e = LinearDensity::fit(&shape, &pts, 0.48, Vec2::new(0.3, 0.0)).unwrap_err();
        assert!(e.to_string().contains("inside the footprint"), "{e}");
        let e = LinearDensity::fit(&shape, &pts, 0.48, Vec2::new(w / 2.0, 0.0)).unwrap_err();
        assert!(e.to_string().contains("inside the footprint"), "{e}");
    }
}
