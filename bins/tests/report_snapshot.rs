//! Snapshot geometry read back from the SVG: equal scales on both axes, and the red force bar
//! a share f_meas / f̄ of the white sensor bar.

mod report_support;

use cotransport::report::snapshot::{snapshot_indices, snapshot_svg};
use report_support::blank_log;

/// The `points` of every element whose opening tag starts with `tag` and holds `needle`.
fn points_of(svg: &str, tag: &str, needle: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split('<')
        .filter(|e| e.starts_with(tag) && e.contains(needle))
        .filter_map(|e| {
            let start = e.find("points=\"")? + 8;
            let len = e[start..].find('"')?;
            Some(
                e[start..start + len]
                    .split_whitespace()
                    .filter_map(|p| {
                        let (x, y) = p.split_once(',')?;
                        Some((x.parse().ok()?, y.parse().ok()?))
                    })
                    .collect(),
            )
        })
        .collect()
}

fn extent(p: &[(f64, f64)]) -> (f64, f64) {
    let w = p.iter().map(|q| q.0).fold(f64::MIN, f64::max)
        - p.iter().map(|q| q.0).fold(f64::MAX, f64::min);
    let h = p.iter().map(|q| q.1).fold(f64::MIN, f64::max)
        - p.iter().map(|q| q.1).fold(f64::MAX, f64::min);
    (w, h)
}

#[test]
fn object_keeps_its_aspect_and_force_bar_its_share() {
    let mut log = blank_log(3, 3);
    // Robot 0 faces +x and pushes with 2 N of f̄ = 5 N: the red bar is 40 % of the white one.
    log.samples[1].robots[0].pose = [0.4, 1.0, 0.0];
    log.samples[1].robots[0].f_meas = 2.0;
    let svg = snapshot_svg(&log, 1, 600).unwrap();

    let polys = points_of(&svg, "polygon", "");
    assert_eq!(polys.len(), 1, "one object outline");
    let (w, h) = extent(&polys[0]);
    // The rectangle is 0.6 m × 0.4 m; pixel rounding allows about a pixel on each side.
    assert!((w / h - 1.5).abs() < 2.0 / h, "{w} × {h} px");

    let white = points_of(&svg, "polyline", "stroke=\"#FFFFFF\"");
    let red = points_of(&svg, "polyline", "stroke=\"#FF0000\"");
    assert_eq!(red.len(), 1, "only robot 0 exerts a force");
    let bar = |p: &Vec<(f64, f64)>| (p[1].0 - p[0].0).hypot(p[1].1 - p[0].1);
    let white0 = white.iter().map(bar).fold(0.0, f64::max);
    assert!((bar(&red[0]) / white0 - 0.4).abs() < 1.5 / white0);
    // The white bar spans radius + protrusion at the same scale as the object's 0.6 m.
    let scale = w / 0.6;
    assert!((white0 - 0.185 * scale).abs() < 2.0, "{white0} px");
}

#[test]
fn snapshot_times_are_evenly_spaced_and_include_both_ends() {
    assert_eq!(snapshot_indices(1001, 6), vec![0, 200, 400, 600, 800, 1000]);
    assert_eq!(snapshot_indices(3, 6), vec![0, 1, 2]);
    assert_eq!(snapshot_indices(1, 6), vec![0]);
    assert!(snapshot_indices(0, 6).is_empty());
    assert!(snapshot_svg(&blank_log(2, 3), 5, 300).is_err());
}
