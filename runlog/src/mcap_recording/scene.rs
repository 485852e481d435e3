//! What the 3D panel draws, as Foxglove's well-known messages: the frames of the object, its
//! reference and every robot (`foxglove.FrameTransforms`), the lab, the path, the object's outline,
//! the robots with their numbers and the path covered so far (`foxglove.SceneUpdate` on `/scene`),
//! and the forces as arrows (`/forces`). Bodies are frame-locked to their frames, so the scene
//! itself need only be sent now and then; the arrows change every sample.

use crate::{RunHeader, Sample};
use foxglove::messages::{
    ArrowPrimitive, Color, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive,
    Point3, Pose, Quaternion, SceneEntity, SceneUpdate, TextPrimitive, Timestamp, Vector3,
    line_primitive,
};

/// The world frame every other frame hangs from.
pub const WORLD: &str = "world";
/// The object's frame (centroid, heading).
pub const OBJECT: &str = "object";
/// The reference pose's frame.
pub const REFERENCE: &str = "reference";

/// Name of robot `i`'s frame.
pub fn robot_frame(i: usize) -> String {
    format!("robot_{i}")
}

/// Arrow length per newton of the pushing limit: an arrow as long as the robot's diameter at f̄.
fn arrow_scale(h: &RunHeader) -> f64 {
    2.0 * h.robot_radius.max(0.01) / h.max_force
}

/// Colour of robot `i`, as the report's charts draw it (`bins/src/report/charts.rs`).
pub fn robot_color(i: usize) -> Color {
    const PALETTE: [(u8, u8, u8); 8] = [
        (31, 119, 180),
        (44, 160, 44),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (23, 190, 207),
        (188, 189, 34),
        (127, 127, 127),
    ];
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    rgb(r, g, b, 1.0)
}

fn rgb(r: u8, g: u8, b: u8, a: f64) -> Color {
    Color {
        r: f64::from(r) / 255.0,
        g: f64::from(g) / 255.0,
        b: f64::from(b) / 255.0,
        a,
    }
}

fn yaw(theta: f64) -> Quaternion {
    let (s, c) = (0.5 * theta).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

fn pose(x: f64, y: f64, z: f64, theta: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(yaw(theta)),
    })
}

fn point(x: f64, y: f64, z: f64) -> Point3 {
    Point3 { x, y, z }
}

/// A Foxglove timestamp of `ns` nanoseconds since the start.
pub fn stamp(ns: u64) -> Timestamp {
    // The writer refuses times beyond u32 seconds before any message is built.
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// The transforms world → object, world → reference and world → robot_i at one sample.
pub fn transforms(s: &Sample, at: Timestamp) -> FrameTransforms {
    let tf = |child: String, p: [f64; 3]| FrameTransform {
        timestamp: Some(at),
        parent_frame_id: WORLD.into(),
        child_frame_id: child,
        translation: Some(Vector3 {
            x: p[0],
            y: p[1],
            z: 0.0,
        }),
        rotation: Some(yaw(p[2])),
    };
    let mut transforms = Vec::with_capacity(2 + s.robots.len());
    transforms.push(tf(OBJECT.into(), s.object));
    transforms.push(tf(REFERENCE.into(), s.reference));
    // A robot without a pose at this time (unseen by a hardware run's tracker) gets no
    // transform: Foxglove keeps it where it was last seen, rather than at a NaN.
    for (i, r) in s.robots.iter().enumerate() {
        if r.pose.iter().all(|v| v.is_finite()) {
            transforms.push(tf(robot_frame(i), r.pose));
        }
    }
    FrameTransforms { transforms }
}

fn entity(id: &str, frame: &str, at: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(at),
        frame_id: frame.into(),
        id: id.into(),
        // Zero lifetime: kept until replaced by the next update of the same id.
        lifetime: None,
        frame_locked: frame != WORLD,
        ..Default::default()
    }
}

fn line(
    kind: line_primitive::Type,
    points: Vec<Point3>,
    thickness: f64,
    color: Color,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: pose(0.0, 0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        ..Default::default()
    }
}

/// The scene at one sample: the lab's outline, the desired path, the object's outline, the
/// robots (disc, sensor and number) and the path the object covered up to `covered`'s end.
pub fn scene(h: &RunHeader, covered: &[[f64; 2]], at: Timestamp) -> SceneUpdate {
    let [lo, hi] = h.lab;
    let mut lab = entity("lab", WORLD, at);
    lab.lines.push(line(
        line_primitive::Type::LineLoop,
        vec![
            point(lo[0], lo[1], 0.0),
            point(hi[0], lo[1], 0.0),
            point(hi[0], hi[1], 0.0),
            point(lo[0], hi[1], 0.0),
        ],
        0.01,
        rgb(60, 60, 60, 1.0),
    ));
    let mut path = entity("path", WORLD, at);
    path.lines.push(line(
        line_primitive::Type::LineStrip,
        h.path.iter().map(|p| point(p[0], p[1], 0.001)).collect(),
        0.006,
        rgb(90, 90, 90, 1.0),
    ));
    let mut trail = entity("covered", WORLD, at);
    trail.lines.push(line(
        line_primitive::Type::LineStrip,
        covered.iter().map(|p| point(p[0], p[1], 0.002)).collect(),
        0.012,
        rgb(255, 140, 0, 1.0),
    ));
    let mut object = entity("object", OBJECT, at);
    object.lines.push(line(
        line_primitive::Type::LineLoop,
        h.object_shape
            .iter()
            .map(|v| point(v[0], v[1], 0.05))
            .collect(),
        0.01,
        rgb(40, 40, 40, 1.0),
    ));
    let mut entities = vec![lab, path, trail, object];
    let reach = h.robot_radius + h.sensor_length;
    for i in 0..h.robots {
        let frame = robot_frame(i);
        let mut e = entity(&frame, &frame, at);
        e.cylinders.push(CylinderPrimitive {
            pose: pose(0.0, 0.0, 0.03, 0.0),
            size: Some(Vector3 {
                x: 2.0 * h.robot_radius,
                y: 2.0 * h.robot_radius,
                z: 0.06,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(robot_color(i)),
        });
        e.lines.push(line(
            line_primitive::Type::LineStrip,
            vec![point(0.0, 0.0, 0.065), point(reach, 0.0, 0.065)],
            0.01,
            rgb(255, 255, 255, 1.0),
        ));
        e.texts.push(TextPrimitive {
            pose: pose(0.0, 0.0, 0.2, 0.0),
            billboard: true,
            font_size: 18.0,
            scale_invariant: true,
            color: Some(rgb(0, 0, 0, 1.0)),
            text: i.to_string(),
        });
        entities.push(e);
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

fn arrow(length: f64, at_x: f64, z: f64, theta: f64, color: Color) -> ArrowPrimitive {
    ArrowPrimitive {
        pose: pose(at_x, 0.0, z, theta),
        shaft_length: length,
        shaft_diameter: 0.012,
        head_length: 0.03,
        head_diameter: 0.03,
        color: Some(color),
    }
}

/// The forces at one sample: each robot's measured (red) and desired (blue) contact force as an
/// arrow from its sensor's tip along its heading, and the desired wrench's force (green) at the
/// object's centroid, all as long as the robot's diameter at the pushing limit.
pub fn forces(h: &RunHeader, s: &Sample, at: Timestamp) -> SceneUpdate {
    let k = arrow_scale(h);
    let reach = h.robot_radius + h.sensor_length;
    let mut entities = Vec::with_capacity(1 + s.robots.len());
    for (i, r) in s.robots.iter().enumerate() {
        let frame = robot_frame(i);
        let mut e = entity(&format!("force_{i}"), &frame, at);
        if r.f_meas > 0.0 {
            e.arrows
                .push(arrow(k * r.f_meas, reach, 0.04, 0.0, rgb(220, 30, 30, 1.0)));
        }
        if r.f_des > 0.0 {
            e.arrows
                .push(arrow(k * r.f_des, reach, 0.07, 0.0, rgb(30, 80, 220, 0.8)));
        }
        entities.push(e);
    }
    let mut wrench = entity("wrench", OBJECT, at);
    let f = s.wrench[0].hypot(s.wrench[1]);
    if f > 0.0 {
        let dir = s.wrench[1].atan2(s.wrench[0]);
        wrench
            .arrows
            .push(arrow(k * f, 0.0, 0.08, dir, rgb(30, 160, 60, 1.0)));
    }
    entities.push(wrench);
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}
