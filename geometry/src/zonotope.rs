//! The manipulation space `Z = {G f : 0 ≤ f ≤ f̄}` of a formation (paper Section 3;
//! docs/architecture.md §4 "Grasp map and zonotope"), as a centre, merged generators and facet
//! half-spaces.
//!
//! `Z` is the centre `c = ½ Σ f̄_k g_k` plus the symmetric segments `[−h_k, h_k]`, `h_k = ½ f̄_k g_k`.
//! Parallel **and** anti-parallel generators are merged first: `[−α u, α u] + [−β u, β u]` is
//! `[−(α+β) u, (α+β) u]` whatever the signs, because the centred segments are symmetric (the
//! one-sided segments `[0, f̄ g]` and `[0, f̄' (−g)]` give `[−f̄' g, f̄ g]`, whose centre and half-length
//! are exactly that). Zero generators (`f̄_k = 0`, or a zero column) are dropped.
//!
//! Every face of `Z` is described by *facet pairs* `(a, s)` with unit `a`: the two half-spaces
//! `±a·(f − c) ≤ s`, where `s = Σ_k |a·h_k|` is the support of the centred zonotope along `a`.
//! Because `s` is always the exact support value, every pair is a valid outer bound; the set of
//! normals is chosen so that the intersection is exactly `Z`:
//!
//! * rank 3 (full): `a = (h_i × h_j)/‖·‖` for every pair of merged generators (all facet normals of
//!   a zonohedron are of this form; coplanar triples repeat a normal, which is harmless), except
//!   that pairs whose force parts `(x, y)` are parallel all have the normal `±(n⊥, 0)` and store
//!   it once (robots on parallel edges: on a box-built object two classes of directions);
//! * rank 2 (flat, all generators in one plane with unit normal `ν`): the pair `(ν, ≈0)` — zero
//!   thickness — plus the in-plane edge normals `ν × u_k` of the 2-D zonotope;
//! * rank 1 (a segment along `u`): `(u, ‖h‖)` plus two normals perpendicular to `u` with `s ≈ 0`;
//! * rank 0 (the point `c`): the three axes with `s = 0`.
//!
//! With that one representation, membership, margin and ray exits need no case distinction. The
//! margin `min_j (b_j − a_j·f)` over both signs of every pair is `min (s − |a·(f − c)|)`: for a
//! point inside a full-rank `Z` it is the Euclidean distance to the boundary (in the mixed
//! N / N·m metric of wrench space); outside it is negative and at most the distance in magnitude.
//! For a flat `Z` it is `min(in-plane margin, −|out-of-plane distance|)`, so never positive: a
//! flat set has no interior, and a wrench exactly in the plane and inside the 2-D zonotope has
//! margin 0 (reachable, with no room to spare off the plane).
//!
//! Everything lives in fixed-capacity arrays (≤ [`MAX_GENERATORS`] robots), so [`Zonotope::rebuild`]
//! and the queries never allocate: the organizer evaluates them millions of times.

use crate::Vec3;
use thiserror::Error;

/// Largest number of robots (generators) a [`Zonotope`] holds: the team's capacity
/// (`control::allocation::MAX_ROBOTS`, checked in runtime's tests).
pub const MAX_GENERATORS: usize = 64;
/// Capacity of the facet-pair buffer: one pair per pair of generators.
pub const MAX_FACET_PAIRS: usize = MAX_GENERATORS * (MAX_GENERATORS - 1) / 2;

/// Two unit generator directions whose cross product is below this are merged as parallel.
const PARALLEL_TOL: f64 = 1e-9;
/// All generators within this (unit-vector) distance of one plane make `Z` flat.
const COPLANAR_TOL: f64 = 1e-9;
/// Unit force directions whose cross product is below this share one facet normal (the pairs
/// of a class differ in their normals by about this much).
const FORCE_PARALLEL_TOL: f64 = 1e-12;
/// A unit generator with a force part shorter than this is a (near) pure torque.
const FORCE_ZERO_TOL: f64 = 1e-6;
/// Class of a generator that shares its facet normals with none.
const NO_CLASS: usize = usize::MAX;
/// Below this length (relative to the largest generator) a generator is treated as zero.
const ZERO_REL: f64 = 1e-12;
/// Default membership tolerance, relative to the zonotope's size (at least 1 N or N·m).
const CONTAINS_REL_TOL: f64 = 1e-9;

/// Why generators and force limits do not make a zonotope.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ZonotopeError {
    /// More generators than the fixed capacity.
    #[error("{given} generators given, at most {max} supported")]
    TooManyGenerators {
        /// Number given.
        given: usize,
        /// [`MAX_GENERATORS`].
        max: usize,
    },
    /// The number of force limits differs from the number of generators.
    #[error("{generators} generators but {limits} force limits")]
    LengthMismatch {
        /// Number of generators (grasp-map columns).
        generators: usize,
        /// Number of force limits.
        limits: usize,
    },
    /// A generator has a non-finite component.
    #[error("generator {index} is not finite: {value:?}")]
    NonFiniteGenerator {
        /// Column index.
        index: usize,
        /// The column.
        value: [f64; 3],
    },
    /// A force limit is negative or not finite.
    #[error("force limit {index} = {value} N must be finite and ≥ 0")]
    BadLimit {
        /// Robot index.
        index: usize,
        /// The limit, N.
        value: f64,
    },
}

/// Dimension of the manipulation space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ZonotopeRank {
    /// All generators zero: `Z` is the point `c`.
    Point,
    /// All generators parallel: `Z` is a segment.
    Segment,
    /// All generators in one plane: `Z` is a flat polygon in wrench space.
    Flat,
    /// Generators span ℝ³: `Z` is a zonohedron with interior.
    Full,
}

/// The two half-spaces `±normal·(f − c) ≤ half_width` of a face direction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FacetPair {
    /// Unit normal.
    pub normal: Vec3,
    /// Support of the centred zonotope along `normal`, `Σ_k |normal·h_k|` (N-ish: wrench units).
    pub half_width: f64,
}

/// A zonotope in wrench space `[f_x, f_y, τ]` (object frame S), rebuilt in place without
/// allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Zonotope {
    center: Vec3,
    generators: [Vec3; MAX_GENERATORS],
    n_generators: usize,
    /// [`MAX_FACET_PAIRS`] entries on the heap (64 KB at 64 robots), allocated once in
    /// [`Default`]; a rebuild writes the first `n_pairs`.
    pairs: Box<[FacetPair]>,
    n_pairs: usize,
    rank: ZonotopeRank,
    size: f64,
}

impl Default for Zonotope {
    /// The point `{0}` (no generators).
    fn default() -> Self {
        let mut z = Self {
            center: Vec3::zeros(),
            generators: [Vec3::zeros(); MAX_GENERATORS],
            n_generators: 0,
            pairs: vec![FacetPair::default(); MAX_FACET_PAIRS].into_boxed_slice(),
            n_pairs: 0,
            rank: ZonotopeRank::Point,
            size: 0.0,
        };
        z.finish_point();
        z
    }
}

impl Zonotope {
    /// `Z = {Σ_k f_k g_k : 0 ≤ f_k ≤ f̄_k}` for grasp-map columns `g_k` and force limits `f̄_k` (N).
    pub fn new(columns: &[Vec3], f_max: &[f64]) -> Result<Self, ZonotopeError> {
        let mut z = Self::default();
        z.rebuild(columns, f_max)?;
        Ok(z)
    }

    /// Same as [`new`](Self::new) with one force limit for every robot.
    pub fn with_uniform_limit(columns: &[Vec3], f_max: f64) -> Result<Self, ZonotopeError> {
        let mut z = Self::default();
        z.rebuild_uniform(columns, f_max)?;
        Ok(z)
    }

    /// Rebuilds in place (no allocation). On error `self` is left as the point `{0}`.
    pub fn rebuild(&mut self, columns: &[Vec3], f_max: &[f64]) -> Result<(), ZonotopeError> {
        if columns.len() != f_max.len() {
            self.reset();
            return Err(ZonotopeError::LengthMismatch {
                generators: columns.len(),
                limits: f_max.len(),
            });
        }
        self.rebuild_with(columns, |k| f_max[k])
    }

    /// Rebuilds in place with one force limit `f_max` (N) for every robot.
    pub fn rebuild_uniform(&mut self, columns: &[Vec3], f_max: f64) -> Result<(), ZonotopeError> {
        self.rebuild_with(columns, |_| f_max)
    }

    fn reset(&mut self) {
        self.center = Vec3::zeros();
        self.n_generators = 0;
        self.size = 0.0;
        self.finish_point();
    }

    fn rebuild_with(
        &mut self,
        columns: &[Vec3],
        limit: impl Fn(usize) -> f64,
    ) -> Result<(), ZonotopeError> {
        if columns.len() > MAX_GENERATORS {
            self.reset();
            return Err(ZonotopeError::TooManyGenerators {
                given: columns.len(),
                max: MAX_GENERATORS,
            });
        }
        // Validate first so an error leaves a consistent state.
        let mut largest: f64 = 0.0;
        for (index, g) in columns.iter().enumerate() {
            let value = limit(index);
            if !value.is_finite() || value < 0.0 {
                self.reset();
                return Err(ZonotopeError::BadLimit { index, value });
            }
            if !(g.x.is_finite() && g.y.is_finite() && g.z.is_finite()) {
                self.reset();
                return Err(ZonotopeError::NonFiniteGenerator {
                    index,
                    value: [g.x, g.y, g.z],
                });
            }
            largest = largest.max(0.5 * value * g.norm());
        }
        // Merge: directions in `generators` (unit), magnitudes accumulated separately.
        let mut magnitude = [0.0f64; MAX_GENERATORS];
        let mut m = 0;
        let mut center = Vec3::zeros();
        for (k, g) in columns.iter().enumerate() {
            let h = g * (0.5 * limit(k));
            center += h;
            let len = h.norm();
            if len <= ZERO_REL * largest || len == 0.0 {
                continue;
            }
            let u = h * len.recip();
            match (0..m).find(|&j| {
                self.generators[j].cross(&u).norm_squared() <= PARALLEL_TOL * PARALLEL_TOL
            }) {
                Some(j) => magnitude[j] += len,
                None => {
                    self.generators[m] = u;
                    magnitude[m] = len;
                    m += 1;
                }
            }
        }
        self.center = center;
        self.n_generators = m;
        self.size = center.norm() + magnitude[..m].iter().sum::<f64>();
        match m {
            0 => self.finish_point(),
            1 => self.finish_segment(),
            _ => self.finish_planar_or_full(),
        }
        for (h, len) in self.generators[..m].iter_mut().zip(&magnitude[..m]) {
            *h *= *len;
        }
        self.compute_half_widths();
        Ok(())
    }

    /// `s_j = Σ_k |a_j·h_k|` for every pair, the `O(N³)` bulk of the build. Where the CPU has
    /// AVX2 the same code is compiled 4 lanes wide; no FMA contraction, so both paths give
    /// bit-identical results (the simulation must be reproducible).
    fn compute_half_widths(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked just above), the only requirement of the callee.
            unsafe { self.half_widths_avx2() };
            return;
        }
        self.half_widths_lanes();
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn half_widths_avx2(&mut self) {
        self.half_widths_lanes();
    }

    /// The generators go into zero-padded structure-of-arrays lanes of four so the inner sum
    /// vectorises (a zero generator adds 0).
    #[inline(always)]
    fn half_widths_lanes(&mut self) {
        let m = self.n_generators;
        let padded = m.div_ceil(4) * 4;
        let (mut hx, mut hy, mut hz) = (
            [0.0; MAX_GENERATORS],
            [0.0; MAX_GENERATORS],
            [0.0; MAX_GENERATORS],
        );
        for (k, h) in self.generators[..m].iter().enumerate() {
            hx[k] = h.x;
            hy[k] = h.y;
            hz[k] = h.z;
        }
        for pair in &mut self.pairs[..self.n_pairs] {
            let (ax, ay, az) = (pair.normal.x, pair.normal.y, pair.normal.z);
            let mut acc = [0.0f64; 4];
            let lanes = hx[..padded]
                .chunks_exact(4)
                .zip(hy[..padded].chunks_exact(4))
                .zip(hz[..padded].chunks_exact(4));
            for ((cx, cy), cz) in lanes {
                for l in 0..4 {
                    acc[l] += (ax * cx[l] + ay * cy[l] + az * cz[l]).abs();
                }
            }
            pair.half_width = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        }
    }

    fn finish_point(&mut self) {
        self.rank = ZonotopeRank::Point;
        for (k, a) in [Vec3::x(), Vec3::y(), Vec3::z()].into_iter().enumerate() {
            self.pairs[k] = FacetPair {
                normal: a,
                half_width: 0.0,
            };
        }
        self.n_pairs = 3;
    }

    /// Uses the unit direction in `generators[0]`.
    fn finish_segment(&mut self) {
        self.rank = ZonotopeRank::Segment;
        let u = self.generators[0];
        let (e1, e2) = perpendicular_basis(u);
        for (k, a) in [u, e1, e2].into_iter().enumerate() {
            self.pairs[k] = FacetPair {
                normal: a,
                half_width: 0.0,
            };
        }
        self.n_pairs = 3;
    }

    /// Uses the unit directions in `generators[..n_generators]` (≥ 2, pairwise non-parallel).
    ///
    /// Generators whose force parts `(x, y)` are parallel (robots on one edge, or on parallel
    /// edges: every edge of a box-built object is one of two directions) give one normal for
    /// all their pairs, `±(n⊥, 0)`; it is stored once. For N robots in two such classes of
    /// sizes a and b that is `a·b + 2` pairs instead of `N(N−1)/2` (N = 16: 66 instead of 120),
    /// and every query and the half-widths are linear in the pairs.
    fn finish_planar_or_full(&mut self) {
        let m = self.n_generators;
        let class = self.force_direction_classes();
        // The first pair's normal of each class is stored, the other pairs of the class skipped.
        let mut class_done = [false; MAX_GENERATORS];
        let mut best = (0.0, Vec3::zeros());
        let mut p = 0;
        for i in 0..m {
            for j in (i + 1)..m {
                let c = self.generators[i].cross(&self.generators[j]);
                let len2 = c.norm_squared();
                let same = class[i] != NO_CLASS && class[i] == class[j];
                if same && class_done[class[i]] {
                    // Still a candidate for the plane of a flat Z, as every pair is.
                    if len2 > best.0 {
                        best = (len2, c);
                    }
                    continue;
                }
                if same {
                    class_done[class[i]] = true;
                }
                if len2 > best.0 {
                    best = (len2, c);
                }
                // Merging guarantees |c| > PARALLEL_TOL, so the reciprocal is finite.
                self.pairs[p].normal = c * len2.sqrt().recip();
                p += 1;
            }
        }
        let nu = best.1 * best.0.sqrt().recip();
        let flat = self.generators[..m]
            .iter()
            .all(|u| nu.dot(u).abs() <= COPLANAR_TOL);
        if flat {
            self.rank = ZonotopeRank::Flat;
            self.pairs[0].normal = nu;
            for k in 0..m {
                self.pairs[k + 1].normal = nu.cross(&self.generators[k]).normalize();
            }
            self.n_pairs = m + 1;
        } else {
            self.rank = ZonotopeRank::Full;
            self.n_pairs = p;
        }
    }

    /// For every unit generator, the class of its force direction: generators whose `(x, y)`
    /// parts are parallel or anti-parallel (to [`FORCE_PARALLEL_TOL`]) share one;
    /// [`NO_CLASS`] for a (near) pure torque, whose pairs all keep their own normal.
    fn force_direction_classes(&self) -> [usize; MAX_GENERATORS] {
        let m = self.n_generators;
        let mut class = [NO_CLASS; MAX_GENERATORS];
        let mut dirs = [(0.0f64, 0.0f64); MAX_GENERATORS];
        let mut n_classes = 0;
        for (u, class_k) in self.generators[..m].iter().zip(class.iter_mut()) {
            let len = u.x.hypot(u.y);
            if len <= FORCE_ZERO_TOL {
                continue;
            }
            let (dx, dy) = (u.x / len, u.y / len);
            *class_k = match (0..n_classes)
                .find(|&c| (dirs[c].0 * dy - dirs[c].1 * dx).abs() <= FORCE_PARALLEL_TOL)
            {
                Some(c) => c,
                None => {
                    dirs[n_classes] = (dx, dy);
                    n_classes += 1;
                    n_classes - 1
                }
            };
        }
        class
    }

    /// Centre `c = ½ Σ f̄_k g_k`.
    pub fn center(&self) -> Vec3 {
        self.center
    }

    /// Merged half-generators `h` (Z = c + Σ [−h, h]).
    pub fn generators(&self) -> &[Vec3] {
        &self.generators[..self.n_generators]
    }

    /// Dimension of `Z`.
    pub fn rank(&self) -> ZonotopeRank {
        self.rank
    }

    /// The facet pairs (see the module docs).
    pub fn facet_pairs(&self) -> &[FacetPair] {
        &self.pairs[..self.n_pairs]
    }

    /// All half-spaces `a·f ≤ b` (both signs of every pair), as `(a, b)`.
    pub fn facets(&self) -> impl Iterator<Item = (Vec3, f64)> + '_ {
        let c = self.center;
        self.facet_pairs().iter().flat_map(move |p| {
            let ac = p.normal.dot(&c);
            [
                (p.normal, ac + p.half_width),
                (-p.normal, -ac + p.half_width),
            ]
        })
    }

    /// Support value `max_{z ∈ Z} a·z` (any `a`, not only facet normals).
    pub fn support(&self, a: Vec3) -> f64 {
        a.dot(&self.center)
            + self
                .generators()
                .iter()
                .map(|h| a.dot(h).abs())
                .sum::<f64>()
    }

    /// A size of `Z` (‖c‖ + Σ‖h‖), for relative tolerances.
    pub fn size(&self) -> f64 {
        self.size
    }

    /// Signed margin `min_j (b_j − a_j·f_d)`: positive inside, negative outside (see module docs).
    #[inline]
    pub fn margin(&self, f_d: Vec3) -> f64 {
        let x = f_d - self.center;
        self.facet_pairs()
            .iter()
            .map(|p| p.half_width - p.normal.dot(&x).abs())
            .fold(f64::INFINITY, f64::min)
    }

    /// Membership with the default tolerance `1e-9 · max(1, size)`.
    pub fn contains(&self, f_d: Vec3) -> bool {
        self.contains_tol(f_d, CONTAINS_REL_TOL * self.size.max(1.0))
    }

    /// Membership: `margin(f_d) ≥ −tol`.
    pub fn contains_tol(&self, f_d: Vec3, tol: f64) -> bool {
        self.margin(f_d) >= -tol
    }

    /// Distance from `f_d` along the direction of `u` (normalised here) to the boundary:
    /// `min over half-spaces with a·u > 0 of (b − a·f_d)/(a·u)`. For `f_d` inside it is ≥ 0; for
    /// a flat `Z` it is 0 along any direction leaving the plane. Negative when `f_d` already
    /// violates a half-space facing `u`. A zero `u` gives 0.
    #[inline]
    pub fn ray_exit(&self, f_d: Vec3, u: Vec3) -> f64 {
        let len = u.norm();
        if len == 0.0 || !len.is_finite() {
            return 0.0;
        }
        let u = u / len;
        let x = f_d - self.center;
        let mut best = f64::INFINITY;
        for p in self.facet_pairs() {
            let au = p.normal.dot(&u);
            if au.abs() > 1e-12 {
                let slack = p.half_width - au.signum() * p.normal.dot(&x);
                best = best.min(slack / au.abs());
            }
        }
        best
    }
}

/// Margin and exit distances along a planar direction and both senses of `e_τ`, in one pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exits {
    /// [`Zonotope::margin`].
    pub margin: f64,
    /// Exit along `[d; 0]` (d the unit planar direction given).
    pub along: f64,
    /// Exit along `+e_τ`.
    pub torque_up: f64,
    /// Exit along `−e_τ`.
    pub torque_down: f64,
}

impl Zonotope {
    /// [`margin`](Self::margin), and [`ray_exit`](Self::ray_exit) along `[d; 0]`, `+e_τ`, `−e_τ`,
    /// in one pass over the facets (the organizer's hot path). `d` must be a unit vector.
    #[inline]
    pub fn exits(&self, f_d: Vec3, d: crate::Vec2) -> Exits {
        let x = f_d - self.center;
        let mut margin = f64::INFINITY;
        // Each exit is the least ratio slack / (normal component) over the facets facing its
        // direction. Ratios are compared cross-multiplied (the denominators are positive) and
        // divided once at the end: a division per facet and direction was a third of the
        // organizer's time at N = 16.
        let (mut along, mut up, mut down) = (Ratio::NONE, Ratio::NONE, Ratio::NONE);
        for p in self.facet_pairs() {
            let ax = p.normal.dot(&x);
            // Slack of the facet +a and of the facet −a.
            let (sp, sm) = (p.half_width - ax, p.half_width + ax);
            margin = margin.min(sp.min(sm));
            let az = p.normal.z;
            if az > 1e-12 {
                up.offer(sp, az);
                down.offer(sm, az);
            } else if az < -1e-12 {
                up.offer(sm, -az);
                down.offer(sp, -az);
            }
            let ad = p.normal.x * d.x + p.normal.y * d.y;
            if ad > 1e-12 {
                along.offer(sp, ad);
            } else if ad < -1e-12 {
                along.offer(sm, -ad);
            }
        }
        Exits {
            margin,
            along: along.value(),
            torque_up: up.value(),
            torque_down: down.value(),
        }
    }
}

/// The least of ratios `num / den` (`den > 0`) seen, kept as a fraction.
#[derive(Debug, Clone, Copy)]
struct Ratio {
    num: f64,
    den: f64,
}

impl Ratio {
    /// No ratio yet: +∞.
    const NONE: Ratio = Ratio {
        num: f64::INFINITY,
        den: 1.0,
    };

    #[inline(always)]
    fn offer(&mut self, num: f64, den: f64) {
        // num/den < self.num/self.den ⇔ num·self.den < self.num·den (both denominators > 0);
        // with self = +∞/1 the right side is +∞, so any finite ratio wins.
        if num * self.den < self.num * den {
            self.num = num;
            self.den = den;
        }
    }

    #[inline(always)]
    fn value(self) -> f64 {
        self.num / self.den
    }
}

/// Two unit vectors completing `u` (unit) to an orthonormal basis.
fn perpendicular_basis(u: Vec3) -> (Vec3, Vec3) {
    let helper = if u.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = u.cross(&helper).normalize();
    (e1, u.cross(&e1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_from_axis_generators() {
        let cols = [Vec3::x(), Vec3::y(), Vec3::z()];
        let z = Zonotope::with_uniform_limit(&cols, 2.0).unwrap();
        assert_eq!(z.rank(), ZonotopeRank::Full);
        assert!((z.center() - Vec3::new(1.0, 1.0, 1.0)).norm() < 1e-15);
        assert!((z.margin(Vec3::new(1.0, 1.0, 1.0)) - 1.0).abs() < 1e-15);
        assert!((z.margin(Vec3::new(0.5, 1.0, 1.0)) - 0.5).abs() < 1e-15);
        assert!((z.margin(Vec3::new(3.0, 1.0, 1.0)) + 1.0).abs() < 1e-15);
        assert!(z.contains(Vec3::new(2.0, 2.0, 0.0)));
        assert!(!z.contains(Vec3::new(2.0, 2.0, -1e-6)));
        assert!(
            (z.ray_exit(Vec3::new(0.5, 0.5, 0.5), Vec3::new(1.0, 0.0, 0.0)) - 1.5).abs() < 1e-15
        );
        assert_eq!(z.facets().count(), 6);
    }

    #[test]
    fn anti_parallel_generators_merge_into_one_segment() {
        // [0, 3·e_x] + [0, 2·(−e_x)] = [−2, 3] on the x axis.
        let z = Zonotope::new(&[Vec3::x(), -Vec3::x()], &[3.0, 2.0]).unwrap();
        assert_eq!(z.rank(), ZonotopeRank::Segment);
        assert_eq!(z.generators().len(), 1);
        assert!(z.contains(Vec3::new(-2.0, 0.0, 0.0)));
        assert!(z.contains(Vec3::new(3.0, 0.0, 0.0)));
        assert!(!z.contains(Vec3::new(3.001, 0.0, 0.0)));
        assert!(!z.contains(Vec3::new(-2.001, 0.0, 0.0)));
        assert!(!z.contains(Vec3::new(0.0, 0.001, 0.0)));
        assert!((z.margin(Vec3::new(0.0, 0.0, 0.1)) + 0.1).abs() < 1e-15);
    }

    #[test]
    fn coplanar_generators_make_a_flat_zonotope() {
        // Robots all pushing +y (one edge): generators [0, 1, ℓ] span the (y, τ) plane.
        let cols = [
            Vec3::new(0.0, 1.0, -0.2),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.2),
        ];
        let z = Zonotope::with_uniform_limit(&cols, 5.0).unwrap();
        assert_eq!(z.rank(), ZonotopeRank::Flat);
        assert!(z.contains(Vec3::new(0.0, 7.5, 0.0)));
        assert!(!z.contains(Vec3::new(1e-6, 7.5, 0.0)));
        assert!(z.margin(Vec3::new(0.0, 7.5, 0.0)).abs() < 1e-12);
        assert!((z.margin(Vec3::new(0.01, 7.5, 0.0)) + 0.01).abs() < 1e-12);
        // Any push with a sideways component leaves the plane at once.
        assert!(
            z.ray_exit(Vec3::new(0.0, 7.5, 0.0), Vec3::new(1.0, 0.0, 0.0))
                .abs()
                < 1e-12
        );
        // Full thrust 15 N with zero torque is on the boundary; so is 5 N · 0.2 m torque at 5 N.
        assert!(z.contains(Vec3::new(0.0, 15.0, 0.0)));
        assert!(!z.contains(Vec3::new(0.0, 15.0, 0.01)));
        assert!(z.contains(Vec3::new(0.0, 5.0, 1.0)));
        assert!(!z.contains(Vec3::new(0.0, 4.9, 1.0)));
    }

    #[test]
    fn empty_and_zero_generators_give_the_origin() {
        let z = Zonotope::new(&[], &[]).unwrap();
        assert_eq!(z.rank(), ZonotopeRank::Point);
        assert!(z.contains(Vec3::zeros()));
        assert!(!z.contains(Vec3::new(0.0, 0.0, 1e-3)));
        let z = Zonotope::new(&[Vec3::x(), Vec3::y()], &[0.0, 0.0]).unwrap();
        assert_eq!(z.rank(), ZonotopeRank::Point);
    }

    #[test]
    fn vector_and_portable_half_widths_are_bit_identical() {
        let cols: Vec<Vec3> = (0..13)
            .map(|k| {
                let a = 0.7 * k as f64;
                Vec3::new(a.cos(), a.sin(), 0.3 * (1.3 * k as f64).sin())
            })
            .collect();
        let z = Zonotope::with_uniform_limit(&cols, 5.0).unwrap();
        let mut portable = z.clone();
        portable.half_widths_lanes();
        assert_eq!(z.facet_pairs(), portable.facet_pairs());
    }

    #[test]
    fn bad_input_is_reported() {
        assert_eq!(
            Zonotope::new(&[Vec3::x()], &[]),
            Err(ZonotopeError::LengthMismatch {
                generators: 1,
                limits: 0
            })
        );
        assert!(matches!(
            Zonotope::new(&[Vec3::x()], &[-1.0]),
            Err(ZonotopeError::BadLimit { index: 0, .. })
        ));
        assert!(matches!(
            Zonotope::new(&[Vec3::new(f64::NAN, 0.0, 0.0)], &[1.0]),
            Err(ZonotopeError::NonFiniteGenerator { index: 0, .. })
        ));
        let many = [Vec3::x(); MAX_GENERATORS + 1];
        assert!(matches!(
            Zonotope::with_uniform_limit(&many, 1.0),
            Err(ZonotopeError::TooManyGenerators { given, .. }) if given == MAX_GENERATORS + 1
        ));
    }
}
