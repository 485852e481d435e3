//! Where a robot can stand against the object: dilated edges clipped at corners, the feasible set
//! `I_e` of the paper (Section 3, Fig. 2a; docs/architecture.md §4 "Dilated edges and I_e").
//!
//! Every edge is offset outward by `r = robot_radius + sensor_length`; a robot centre on that
//! offset line pushes along the edge's inner normal, and its sensor tip — the contact point — is the
//! centre's projection onto the edge. A position `s` along edge `e` is kept when
//!
//! * the contact point is at least `corner_margin` from both ends of the edge, so the pushing
//!   direction is unique and a corner never takes the load;
//! * the robot disc (radius `robot_radius`) keeps at least its radius plus `body_clearance` from
//!   **every** other edge of the object — this is what clips the dilated edge at concave corners, where the neighbouring edge
//!   comes toward the robot, and it also removes positions inside notches narrower than the robot;
//! * the sensor, i.e. the segment from the robot centre to the contact point, crosses no other edge
//!   (it matters only for spikes thinner than the sensor's protrusion);
//! * the robot centre is outside the object.
//!
//! The surviving sub-segments ("pieces") are concatenated counter-clockwise, edge 0 first and within
//! an edge in the direction of the edge, into one arc length `w ∈ [0, total_length)`; gaps between
//! pieces are skipped, so `w` is continuous along a piece and jumps over the gaps. The set is treated
//! as a **cycle**: [`FeasibleSet::point`] wraps `w` modulo the total length.

use crate::{Polygon, Vec2, Vec3, cross2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Pieces shorter than this (m) are dropped: a single feasible point is no place to stand.
const MIN_PIECE_LENGTH: f64 = 1e-9;

/// Robot and sensor dimensions that decide where a robot can push.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactParams {
    /// Radius of the robot's circular footprint, m (the paper's robots: 0.135 m).
    pub robot_radius: f64,
    /// Protrusion `a_i` of the force-sensing unit beyond the robot's footprint, m.
    pub sensor_length: f64,
    /// Least distance of the contact point from either end of its edge, m.
    pub corner_margin: f64,
    /// Least gap between the robot's disc and any other edge, m. With none, a robot at the end
    /// of a piece next to a concave corner touches the neighbouring edge with its body, and
    /// tracking noise turns that into an unmeasured push.
    pub body_clearance: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            robot_radius: 0.135,
            sensor_length: 0.03,
            corner_margin: 0.03,
            body_clearance: 0.02,
        }
    }
}

impl ContactParams {
    /// Distance from the edge to the robot centre, `r = robot_radius + sensor_length`, m.
    pub fn offset(&self) -> f64 {
        self.robot_radius + self.sensor_length
    }

    /// Checks that all lengths are finite, the radius positive and the others non-negative.
    pub fn validate(&self) -> Result<(), ContactError> {
        let fields = [
            ("robot_radius", self.robot_radius, false),
            ("sensor_length", self.sensor_length, true),
            ("corner_margin", self.corner_margin, true),
            ("body_clearance", self.body_clearance, true),
        ];
        for (field, value, zero_ok) in fields {
            let ok = value.is_finite() && (value > 0.0 || (zero_ok && value == 0.0));
            if !ok {
                return Err(ContactError::BadParam { field, value });
            }
        }
        Ok(())
    }
}

/// What went wrong building a feasible set.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContactError {
    /// A field of [`ContactParams`] is out of range.
    #[error(
        "contact parameter `{field}` = {value} is invalid (must be finite, > 0 for robot_radius, ≥ 0 otherwise)"
    )]
    BadParam {
        /// Name of the field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// No edge leaves room for a robot: the object is too small or too jagged for these margins.
    #[error(
        "no feasible contact position on any of the {edges} edges (robot radius {robot_radius} m, corner margin {corner_margin} m)"
    )]
    Empty {
        /// Number of edges of the polygon.
        edges: usize,
        /// Robot radius used, m.
        robot_radius: f64,
        /// Corner margin used, m.
        corner_margin: f64,
    },
}

/// One sub-segment of a dilated edge where a robot can stand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// Index of the polygon edge (from vertex `edge` to `edge + 1`).
    pub edge: usize,
    /// Arc length in `I_e` where the piece begins, m.
    pub w_start: f64,
    /// Length of the piece, m.
    pub length: f64,
    /// Where the piece begins along the edge, measured from the edge's start vertex, m.
    pub s_start: f64,
    /// Start vertex of the edge (object frame S).
    pub edge_start: Vec2,
    /// Unit direction of the edge (counter-clockwise).
    pub tangent: Vec2,
    /// Inner unit normal of the edge: the pushing direction.
    pub normal: Vec2,
}

impl Piece {
    /// Arc length in `I_e` just past the piece's end, m.
    pub fn w_end(&self) -> f64 {
        self.w_start + self.length
    }
    /// Where the piece ends along the edge, m.
    pub fn s_end(&self) -> f64 {
        self.s_start + self.length
    }
}

/// A robot position on `I_e`, all in the object frame S.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactPoint {
    /// Arc length in `I_e` (wrapped into `[0, total_length)`), m.
    pub w: f64,
    /// Polygon edge pushed on.
    pub edge: usize,
    /// Position of the contact point along the edge from its start vertex, m.
    pub s: f64,
    /// Robot centre, m.
    pub robot_center: Vec2,
    /// Contact point (sensor tip) on the edge, m.
    pub contact: Vec2,
    /// Inner unit normal of the edge = direction of the pushing force.
    pub normal: Vec2,
    /// Lever arm `(contact × normal)_z` about the centre of mass (the origin of S), m.
    pub lever: f64,
    /// Robot orientation in S such that its x (sensor) axis is `normal`, rad in (−π, π].
    pub heading: f64,
}

impl ContactPoint {
    /// Grasp-map column `[n; ℓ]`: the wrench a unit push from here exerts.
    pub fn generator(&self) -> Vec3 {
        Vec3::new(self.normal.x, self.normal.y, self.lever)
    }
}

/// The feasible contact set `I_e` of one object for one robot/sensor geometry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeasibleSet {
    polygon: Polygon,
    params: ContactParams,
    pieces: Vec<Piece>,
    total_length: f64,
}

impl FeasibleSet {
    /// Builds `I_e` for a polygon given in the object frame S (centre of mass at the origin; use
    /// [`Polygon::centered`]), because lever arms are taken about the origin.
    pub fn new(polygon: &Polygon, params: &ContactParams) -> Result<Self, ContactError> {
        params.validate()?;
        let mut pieces = Vec::new();
        let mut w = 0.0;
        for edge in 0..polygon.len() {
            for (s0, s1) in feasible_intervals(polygon, params, edge) {
                let (a, b) = polygon.edge(edge);
                let tangent = (b - a).normalize();
                let piece = Piece {
                    edge,
                    w_start: w,
                    length: s1 - s0,
                    s_start: s0,
                    edge_start: a,
                    tangent,
                    normal: Vec2::new(-tangent.y, tangent.x),
                };
                w += piece.length;
                pieces.push(piece);
            }
        }
        if pieces.is_empty() {
            return Err(ContactError::Empty {
                edges: polygon.len(),
                robot_radius: params.robot_radius,
                corner_margin: params.corner_margin,
            });
        }
        tracing::debug!(
            pieces = pieces.len(),
            total_length = w,
            "feasible contact set built"
        );
        Ok(Self {
            polygon: polygon.clone(),
            params: params.clone(),
            pieces,
            total_length: w,
        })
    }

    /// The object's polygon in S.
    pub fn polygon(&self) -> &Polygon {
        &self.polygon
    }

    /// The robot/sensor geometry the set was built for.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// Total arc length of `I_e`, m (> 0).
    pub fn total_length(&self) -> f64 {
        self.total_length
    }

    /// The pieces, in order of `w`.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// Wraps an arc length into `[0, total_length)`. Non-finite input gives 0 so that a stray NaN
    /// from an optimizer still maps to a valid position.
    pub fn wrap(&self, w: f64) -> f64 {
        if (0.0..self.total_length).contains(&w) {
            return w; // the common case; skips the slow floating-point remainder
        }
        if !w.is_finite() {
            return 0.0;
        }
        let r = w.rem_euclid(self.total_length);
        // rem_euclid can round up to the modulus itself for tiny negative inputs.
        if r >= self.total_length { 0.0 } else { r }
    }

    /// Index of the piece holding the (wrapped) arc length `w`.
    #[inline]
    pub fn piece_index(&self, w: f64) -> usize {
        let w = self.wrap(w);
        // First piece starting after w, minus one; pieces[0].w_start == 0 ≤ w, so ≥ 1.
        self.pieces.partition_point(|p| p.w_start <= w) - 1
    }

    /// The robot position at arc length `w`, wrapped modulo [`total_length`](Self::total_length).
    pub fn point(&self, w: f64) -> ContactPoint {
        let w = self.wrap(w);
        let piece = &self.pieces[self.piece_index(w)];
        let s = (piece.s_start + (w - piece.w_start)).min(piece.s_end());
        self.point_on(piece, w, s)
    }

    /// Grasp-map column `[n(w); ℓ(w)]` at arc length `w` (wrapped).
    #[inline]
    pub fn generator(&self, w: f64) -> Vec3 {
        // Hot path of the formation search: skip the heading's atan2 that `point` computes.
        let w = self.wrap(w);
        let piece = &self.pieces[self.piece_index(w)];
        let s = (piece.s_start + (w - piece.w_start)).min(piece.s_end());
        let contact = piece.edge_start + piece.tangent * s;
        let n = piece.normal;
        Vec3::new(n.x, n.y, cross2(contact, n))
    }

    /// The robot's centre (object frame) and its grasp-map column at arc length `w` (wrapped):
    /// what the formation search needs of [`point`](Self::point), without its heading's atan2.
    #[inline]
    pub fn center_and_generator(&self, w: f64) -> (Vec2, Vec3) {
        let w = self.wrap(w);
        let piece = &self.pieces[self.piece_index(w)];
        let s = (piece.s_start + (w - piece.w_start)).min(piece.s_end());
        let contact = piece.edge_start + piece.tangent * s;
        let n = piece.normal;
        (
            contact - n * self.params.offset(),
            Vec3::new(n.x, n.y, cross2(contact, n)),
        )
    }

    /// The feasible robot position whose centre is closest to `p` (object frame). Its `w` maps back
    /// to the same place through [`point`](Self::point) (a piece's very end is nudged 1 nm inward,
    /// because `point` gives that arc length to the next piece's start).
    pub fn closest(&self, p: Vec2) -> Option<ContactPoint> {
        let r = self.params.offset();
        let mut best: Option<(f64, ContactPoint)> = None;
        for piece in &self.pieces {
            let nudge = (1e-9f64).min(0.5 * piece.length);
            let start = piece.edge_start - piece.normal * r;
            let s = (p - start)
                .dot(&piece.tangent)
                .clamp(piece.s_start, piece.s_end() - nudge);
            let center = start + piece.tangent * s;
            let d2 = (center - p).norm_squared();
            if best.as_ref().is_none_or(|(bd, _)| d2 < *bd) {
                let w = piece.w_start + (s - piece.s_start);
                best = Some((d2, self.point_on(piece, w, s)));
            }
        }
        best.map(|(_, cp)| cp)
    }

    /// Signed shortest way from `from` to `to` around the cycle `I_e`, in `[−T/2, T/2)`, m.
    pub fn cyclic_offset(&self, from: f64, to: f64) -> f64 {
        let t = self.total_length;
        let d = self.wrap(to) - self.wrap(from);
        (d + 0.5 * t).rem_euclid(t) - 0.5 * t
    }

    /// Unsigned shortest arc length between two positions around the cycle, m.
    pub fn cyclic_distance(&self, a: f64, b: f64) -> f64 {
        self.cyclic_offset(a, b).abs()
    }

    fn point_on(&self, piece: &Piece, w: f64, s: f64) -> ContactPoint {
        let contact = piece.edge_start + piece.tangent * s;
        let normal = piece.normal;
        ContactPoint {
            w,
            edge: piece.edge,
            s,
            robot_center: contact - normal * self.params.offset(),
            contact,
            normal,
            lever: cross2(contact, normal),
            heading: normal.y.atan2(normal.x),
        }
    }
}

/// Feasible `[s0, s1]` intervals along edge `i` (contact-point position from the edge's start).
fn feasible_intervals(poly: &Polygon, params: &ContactParams, i: usize) -> Vec<(f64, f64)> {
    let (a, b) = poly.edge(i);
    let len = (b - a).norm();
    let t = (b - a) / len;
    let n = Vec2::new(-t.y, t.x);
    let r = params.offset();
    let radius = params.robot_radius + params.body_clearance;
    let lo = params.corner_margin;
    let hi = len - params.corner_margin;
    if hi - lo < MIN_PIECE_LENGTH {
        return Vec::new();
    }
    // Robot centre p(s) = p0 + s t.
    let p0 = a - n * r;
    let mut forbidden: Vec<(f64, f64)> = Vec::new();
    for j in (0..poly.len()).filter(|&j| j != i) {
        let (q1, q2) = poly.edge(j);
        if let Some(iv) = line_capsule_interval(p0, t, q1, q2, radius) {
            forbidden.push(iv);
        }
        if let Some(iv) = sensor_sweep_interval(a, t, n, r, q1, q2) {
            forbidden.push(iv);
        }
    }
    forbidden.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Sweep: forbidden intervals are open, so their end points stay feasible.
    let mut out = Vec::new();
    let mut cursor = lo;
    for (f0, f1) in forbidden {
        if f1 <= cursor {
            continue;
        }
        if f0 > cursor {
            push_piece(&mut out, poly, p0, t, cursor, f0.min(hi));
        }
        cursor = cursor.max(f1);
        if cursor >= hi {
            break;
        }
    }
    if cursor < hi {
        push_piece(&mut out, poly, p0, t, cursor, hi);
    }
    out
}

fn push_piece(out: &mut Vec<(f64, f64)>, poly: &Polygon, p0: Vec2, t: Vec2, s0: f64, s1: f64) {
    if s1 - s0 < MIN_PIECE_LENGTH {
        return;
    }
    // A piece clear of every edge lies wholly inside or wholly outside; test its middle.
    if poly.contains(p0 + t * (0.5 * (s0 + s1))) {
        return;
    }
    out.push((s0, s1));
}

/// Open interval of `s` where the point `p0 + s t` (|t| = 1) is closer than `radius` to the segment
/// `q1–q2`. The capsule around the segment is convex, so the set is one interval: the hull of the
/// intervals for the two end discs and the rectangle between them.
fn line_capsule_interval(p0: Vec2, t: Vec2, q1: Vec2, q2: Vec2, radius: f64) -> Option<(f64, f64)> {
    let mut acc: Option<(f64, f64)> = None;
    let mut add = |iv: Option<(f64, f64)>| {
        if let Some((l, h)) = iv {
            acc = Some(match acc {
                None => (l, h),
                Some((al, ah)) => (al.min(l), ah.max(h)),
            });
        }
    };
    for q in [q1, q2] {
        let d = p0 - q;
        let bq = d.dot(&t);
        let disc = bq * bq - (d.norm_squared() - radius * radius);
        if disc > 0.0 {
            let sq = disc.sqrt();
            add(Some((-bq - sq, -bq + sq)));
        }
    }
    let seg = q2 - q1;
    let lq = seg.norm();
    let e = seg / lq;
    let m = Vec2::new(-e.y, e.x);
    let d = p0 - q1;
    // 0 ≤ (p − q1)·e ≤ lq and −radius < (p − q1)·m < radius, each linear in s.
    let mut iv = Some((f64::NEG_INFINITY, f64::INFINITY));
    for (alpha, beta, lo, hi) in [
        (d.dot(&e), t.dot(&e), 0.0, lq),
        (d.dot(&m), t.dot(&m), -radius, radius),
    ] {
        iv = iv.and_then(|cur| clip_linear(cur, alpha, beta, lo, hi));
    }
    add(iv.filter(|(l, h)| h > l));
    acc.filter(|(l, h)| h > l)
}

/// Intersects `cur` with `{s : lo ≤ alpha + beta s ≤ hi}`.
fn clip_linear(cur: (f64, f64), alpha: f64, beta: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if beta.abs() < 1e-15 {
        return (alpha >= lo && alpha <= hi).then_some(cur);
    }
    let (mut s0, mut s1) = ((lo - alpha) / beta, (hi - alpha) / beta);
    if s0 > s1 {
        std::mem::swap(&mut s0, &mut s1);
    }
    let out = (cur.0.max(s0), cur.1.min(s1));
    (out.0 <= out.1).then_some(out)
}

/// Open interval of `s` at which the sensor — the segment from the contact point `a + s t` out to
/// the robot centre `a + s t − r n` — meets the segment `q1–q2`: the `s`-range of the part of
/// `q1–q2` whose depth behind the edge lies in `[0, r]`.
fn sensor_sweep_interval(
    a: Vec2,
    t: Vec2,
    n: Vec2,
    r: f64,
    q1: Vec2,
    q2: Vec2,
) -> Option<(f64, f64)> {
    let (u1, u2) = (q1 - a, q2 - a);
    let (s1, s2) = (u1.dot(&t), u2.dot(&t));
    let (d1, d2) = (-u1.dot(&n), -u2.dot(&n));
    // depth(λ) = d1 + λ (d2 − d1), λ ∈ [0, 1].
    let (l0, l1) = clip_linear((0.0, 1.0), d1, d2 - d1, 0.0, r)?;
    let (sa, sb) = (s1 + l0 * (s2 - s1), s1 + l1 * (s2 - s1));
    let (lo, hi) = (sa.min(sb), sa.max(sb));
    (hi > lo).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boxes::{PaperObject, outline};

    fn rect(w: f64, h: f64) -> FeasibleSet {
        FeasibleSet::new(
            &Polygon::rectangle(w, h).unwrap(),
            &ContactParams::default(),
        )
        .unwrap()
    }

    #[test]
    fn rectangle_pieces_are_edges_minus_margins() {
        let set = rect(0.56, 0.32);
        assert_eq!(set.pieces().len(), 4);
        let m = 0.03;
        let expected = 2.0 * (0.56 - 2.0 * m) + 2.0 * (0.32 - 2.0 * m);
        assert!((set.total_length() - expected).abs() < 1e-12);
        // First position: bottom edge, 3 cm from the lower-left corner, pushing up.
        let p = set.point(0.0);
        assert_eq!(p.edge, 0);
        assert!((p.contact - Vec2::new(-0.28 + m, -0.16)).norm() < 1e-12);
        assert!((p.robot_center - Vec2::new(-0.28 + m, -0.16 - 0.165)).norm() < 1e-12);
        assert!((p.normal - Vec2::new(0.0, 1.0)).norm() < 1e-12);
        assert!((p.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Lever = (c × n)_z = c.x · 1.
        assert!((p.lever - (-0.28 + m)).abs() < 1e-12);
        for k in 0..100 {
            let w = -1.0 + 0.05 * k as f64;
            assert!((set.generator(w) - set.point(w).generator()).norm() < 1e-15);
        }
        // Wrapping.
        let q = set.point(set.total_length() + 0.1);
        assert!((q.robot_center - set.point(0.1).robot_center).norm() < 1e-12);
    }

    #[test]
    fn concave_corner_clips_by_robot_radius() {
        // L of three boxes: the inner corner is concave; robots on both edges meeting there must
        // stay a robot radius away from the other edge.
        let (poly, _) = outline(&PaperObject::L.layout()).unwrap().centered();
        let params = ContactParams::default();
        let set = FeasibleSet::new(&poly, &params).unwrap();
        let concave: Vec<usize> = (0..poly.len())
            .filter(|&k| !poly.is_convex_vertex(k))
            .collect();
        assert_eq!(concave.len(), 1);
        let k = concave[0];
        let n = poly.len();
        // Edge ending at k and edge starting at k.
        let before = set
            .pieces()
            .iter()
            .rfind(|p| p.edge == (k + n - 1) % n)
            .unwrap();
        let after = set.pieces().iter().find(|p| p.edge == k).unwrap();
        let (a, b) = poly.edge((k + n - 1) % n);
        let len = (b - a).norm();
        // At a right-angle concave corner the disc may come to `radius + clearance` of it.
        let reach = params.robot_radius + params.body_clearance;
        assert!((before.s_end() - (len - reach)).abs() < 1e-12);
        assert!((after.s_start - reach).abs() < 1e-12);
    }

    #[test]
    fn notch_narrower_than_robot_is_excluded() {
        // A U with a 0.2 m wide slot: a robot (0.27 m across) cannot enter the slot.
        let v = |x, y| Vec2::new(x, y);
        let poly = Polygon::new(vec![
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(0.6, 1.0),
            v(0.6, 0.3),
            v(0.4, 0.3),
            v(0.4, 1.0),
            v(0.0, 1.0),
        ])
        .unwrap();
        let set = FeasibleSet::new(&poly, &ContactParams::default()).unwrap();
        assert!(set.pieces().iter().all(|p| ![3, 4, 5].contains(&p.edge)));
        for k in 0..2000 {
            let c = set.point(set.total_length() * k as f64 / 2000.0);
            assert!(poly.distance_to_boundary(c.robot_center) >= 0.135 - 1e-9);
            assert!(!poly.contains(c.robot_center));
        }
    }

    #[test]
    fn closest_and_cyclic_helpers() {
        let set = rect(0.56, 0.32);
        let c = set.closest(Vec2::new(0.0, -1.0)).unwrap();
        assert_eq!(c.edge, 0);
        assert!((c.robot_center - Vec2::new(0.0, -0.325)).norm() < 1e-12);
        let back = set.point(c.w);
        assert!((back.robot_center - c.robot_center).norm() < 1e-12);
        let t = set.total_length();
        assert!((set.cyclic_offset(0.1, t - 0.1) + 0.2).abs() < 1e-12);
        assert!((set.cyclic_distance(t - 0.1, 0.1) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn params_from_toml_use_defaults_and_reject_unknown_fields() {
        let p: ContactParams = toml::from_str("robot_radius = 0.2").unwrap();
        assert_eq!(p.robot_radius, 0.2);
        assert_eq!(p.sensor_length, ContactParams::default().sensor_length);
        assert!(toml::from_str::<ContactParams>("radius = 0.2").is_err());
        let p: ContactParams = toml::from_str("corner_margin = -0.1").unwrap();
        assert!(matches!(
            p.validate(),
            Err(ContactError::BadParam {
                field: "corner_margin",
                ..
            })
        ));
    }

    #[test]
    fn bad_params_and_tiny_object_are_errors() {
        let poly = Polygon::rectangle(0.5, 0.5).unwrap();
        let bad = ContactParams {
            robot_radius: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            FeasibleSet::new(&poly, &bad),
            Err(ContactError::BadParam {
                field: "robot_radius",
                ..
            })
        ));
        let tiny = Polygon::rectangle(0.05, 0.05).unwrap();
        assert!(matches!(
            FeasibleSet::new(&tiny, &ContactParams::default()),
            Err(ContactError::Empty { edges: 4, .. })
        ));
    }
}
