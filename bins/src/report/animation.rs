//! The browser animation of a whole run: the samples, thinned to at most [`MAX_FRAMES`], as JSON
//! for a small script that draws them on a `<canvas>` with play/pause and a time slider.

use super::charts::{css, robot_color};
use super::snapshot::view_box;
use runlog::{RobotMode, RunLog};
use serde::Serialize;

/// Most frames embedded in a report; longer runs are thinned by a whole-number stride.
pub const MAX_FRAMES: usize = 5000;

/// What the animation script reads (`<script type="application/json" id="run-data">`).
#[derive(Debug, Serialize)]
pub struct AnimationData {
    /// Object outline in its own frame, m.
    pub shape: Vec<[f64; 2]>,
    /// Desired path `[x, y]`, m.
    pub path: Vec<[f64; 2]>,
    /// Drawn region `[xmin, ymin, xmax, ymax]`, m.
    pub view: [f64; 4],
    /// Robot disc radius, m.
    pub robot_radius: f64,
    /// Sensor protrusion, m.
    pub sensor_length: f64,
    /// Pushing limit f̄, N.
    pub max_force: f64,
    /// CSS colour of each robot.
    pub colors: Vec<String>,
    /// Mode names by a frame's mode index: the mode codes 0 to 6, then 7 for a lost robot
    /// ([`runlog::RobotMode::Lost`]).
    pub modes: Vec<&'static str>,
    /// Sample stride used for thinning.
    pub stride: usize,
    /// Frames: `[t, x, y, θ, path_error, then per robot x, y, θ, mode, f_meas, f_des]`.
    pub frames: Vec<Vec<f64>>,
}

/// Rounds to `digits` decimals, so the embedded JSON stays small (0.1 mm, 1 mN are plenty).
fn round(v: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    if v.is_finite() {
        (v * k).round() / k
    } else {
        0.0
    }
}

/// A robot's mode as the index of its name in [`AnimationData::modes`]: its code, lost after
/// the seven modes.
fn frame_mode(mode: RobotMode) -> u8 {
    let index = RobotMode::ALL.iter().position(|&m| m == mode);
    index.map_or(0, |i| i as u8)
}

/// Gathers the animation data of a run.
pub fn animation_data(log: &RunLog) -> AnimationData {
    let h = &log.header;
    let stride = log.samples.len().div_ceil(MAX_FRAMES).max(1);
    let mut picked: Vec<usize> = (0..log.samples.len()).step_by(stride).collect();
    // Show the final state too, even when the stride skips it.
    if let Some(last) = log.samples.len().checked_sub(1)
        && picked.last() != Some(&last)
    {
        if picked.len() >= MAX_FRAMES {
            picked.pop();
        }
        picked.push(last);
    }
    let frames = picked
        .into_iter()
        .map(|i| {
            let s = &log.samples[i];
            let mut f = vec![
                round(s.t, 3),
                round(s.object[0], 4),
                round(s.object[1], 4),
                round(s.object[2], 4),
                round(s.path_error, 5),
            ];
            for r in &s.robots {
                f.extend([
                    round(r.pose[0], 4),
                    round(r.pose[1], 4),
                    round(r.pose[2], 4),
                    f64::from(frame_mode(r.mode)),
                    round(r.f_meas, 3),
                    round(r.f_des, 3),
                ]);
            }
            f
        })
        .collect();
    AnimationData {
        shape: h.object_shape.clone(),
        path: h.path.iter().map(|p| [p[0], p[1]]).collect(),
        view: view_box(log),
        robot_radius: h.robot_radius,
        sensor_length: h.sensor_length,
        max_force: h.max_force,
        colors: (0..h.robots).map(|i| css(robot_color(i))).collect(),
        modes: RobotMode::ALL.iter().map(|m| m.name()).collect(),
        stride,
        frames,
    }
}

/// The player: reads `#run-data`, draws frame k on `#anim`, wires `#play`, `#slider`, `#speed`.
pub const PLAYER_JS: &str = r#"
(function () {
  const D = JSON.parse(document.getElementById('run-data').textContent);
  const cv = document.getElementById('anim'), ctx = cv.getContext('2d');
  const slider = document.getElementById('slider'), play = document.getElementById('play');
  const speed = document.getElementById('speed'), clock = document.getElementById('clock');
  const F = D.frames, nR = D.colors.length, V = D.view;
  if (!F.length) { clock.textContent = 'no samples'; return; }
  // Fit the view into at most 1100 × 650 px with equal scales on both axes.
  const s = Math.min(1100 / (V[2] - V[0]), 650 / (V[3] - V[1]));
  cv.width = Math.ceil((V[2] - V[0]) * s); cv.height = Math.ceil((V[3] - V[1]) * s);
  const X = x => (x - V[0]) * s, Y = y => cv.height - (y - V[1]) * s;
  slider.max = F.length - 1;
  let k = 0, playing = false, last = null, simT = F[0][0];
  function draw() {
    const f = F[k];
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, cv.width, cv.height);
    // The object first, so the paths on the floor stay visible through it.
    const c = Math.cos(f[3]), sn = Math.sin(f[3]);
    ctx.beginPath();
    D.shape.forEach((p, i) => { const x = f[1] + c * p[0] - sn * p[1], y = f[2] + sn * p[0] + c * p[1]; i ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y)); });
    ctx.closePath(); ctx.fillStyle = 'rgba(200,200,200,0.8)'; ctx.fill(); ctx.lineWidth = 1; ctx.strokeStyle = '#000'; ctx.stroke();
    ctx.lineWidth = 1; ctx.strokeStyle = '#5a5a5a'; ctx.setLineDash([6, 4]);
    ctx.beginPath(); D.path.forEach((p, i) => i ? ctx.lineTo(X(p[0]), Y(p[1])) : ctx.moveTo(X(p[0]), Y(p[1]))); ctx.stroke();
    ctx.setLineDash([]); ctx.lineWidth = 3; ctx.strokeStyle = '#ff8c00';
    ctx.beginPath(); for (let i = 0; i <= k; i++) { const g = F[i]; i ? ctx.lineTo(X(g[1]), Y(g[2])) : ctx.moveTo(X(g[1]), Y(g[2])); } ctx.stroke();
    const len = D.robot_radius + D.sensor_length, bw = Math.max(2, 0.25 * D.robot_radius * s);
    for (let r = 0; r < nR; r++) {
      const o = 5 + 6 * r, x = f[o], y = f[o + 1], th = f[o + 2], mode = f[o + 3], fm = f[o + 4];
      ctx.beginPath(); ctx.arc(X(x), Y(y), D.robot_radius * s, 0, 2 * Math.PI);
      ctx.fillStyle = D.colors[r]; ctx.fill(); ctx.lineWidth = 1; ctx.strokeStyle = '#000'; ctx.stroke();
      const ex = x + Math.cos(th) * len, ey = y + Math.sin(th) * len;
      ctx.lineWidth = bw; ctx.lineCap = 'butt'; ctx.strokeStyle = '#fff';
      ctx.beginPath(); ctx.moveTo(X(x), Y(y)); ctx.lineTo(X(ex), Y(ey)); ctx.stroke();
      const share = D.max_force > 0 ? Math.min(1, Math.max(0, fm / D.max_force)) : 0;
      if (share > 0) {
        ctx.strokeStyle = '#f00'; ctx.beginPath(); ctx.moveTo(X(x), Y(y));
        ctx.lineTo(X(x + (ex - x) * share), Y(y + (ey - y) * share)); ctx.stroke();
      }
      ctx.fillStyle = '#000'; ctx.font = '12px sans-serif';
      ctx.fillText(r + ' ' + (D.modes[mode] || mode) + ' ' + fm.toFixed(2) + ' N', X(x) + D.robot_radius * s + 2, Y(y) - 2);
    }
    clock.textContent = 't = ' + f[0].toFixed(2) + ' s, path error ' + (100 * f[4]).toFixed(2) + ' cm';
    slider.value = k;
  }
  function tick(now) {
    if (!playing) return;
    if (last !== null) simT += (now - last) / 1000 * Number(speed.value);
    last = now;
    while (k < F.length - 1 && F[k + 1][0] <= simT) k++;
    draw();
    if (k >= F.length - 1) { playing = false; play.textContent = 'play'; return; }
    requestAnimationFrame(tick);
  }
  play.onclick = () => {
    playing = !playing; play.textContent = playing ? 'pause' : 'play';
    if (playing) { if (k >= F.length - 1) k = 0; simT = F[k][0]; last = null; requestAnimationFrame(tick); }
  };
  slider.oninput = () => { k = Number(slider.value); simT = F[k][0]; draw(); };
  draw();
})();
"#;
