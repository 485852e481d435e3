//! Synthesized NatNet frames, written from the protocol's layout (docs/tracking.md) as Motive
//! would send them: the fixture of the parser's and the bridge's tests, and of the bridge's
//! end-to-end test, where no Motive is at hand. Every section can be filled (marker sets,
//! skeletons, assets, labeled markers, force plates, devices), so the parser is shown to walk
//! past what it does not keep.

use crate::natnet::Version;

/// One rigid body to write.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthBody {
    /// Streaming id.
    pub id: i32,
    /// Position `[x, y, z]`, m, Motive's axes.
    pub position: [f32; 3],
    /// Quaternion `[qx, qy, qz, qw]`.
    pub orientation: [f32; 4],
    /// Tracking flag.
    pub tracked: bool,
}

/// A frame to write.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthFrame {
    /// Frame number.
    pub number: i32,
    /// Rigid bodies.
    pub bodies: Vec<SynthBody>,
    /// Motive's frame time, s.
    pub timestamp: f64,
    /// Mid-exposure, data-received and transmit stamps, clock ticks.
    pub ticks: [u64; 3],
    /// Fill the sections the bridge does not use (markers, skeletons, …) with some data.
    pub clutter: bool,
}

impl SynthFrame {
    /// A frame with `bodies`, stamps from `exposure_s` and `transmit_s` on a clock of
    /// `frequency` ticks per s (data received half-way between), no clutter.
    pub fn new(
        number: i32,
        bodies: Vec<SynthBody>,
        exposure_s: f64,
        transmit_s: f64,
        frequency: f64,
    ) -> Self {
        let t = |s: f64| (s * frequency).round() as u64;
        Self {
            number,
            bodies,
            timestamp: exposure_s,
            ticks: [
                t(exposure_s),
                t(0.5 * (exposure_s + transmit_s)),
                t(transmit_s),
            ],
            clutter: false,
        }
    }
}

/// A rotation about axis `axis` (0 x, 1 y, 2 z) by `angle` rad, as `[qx, qy, qz, qw]`.
pub fn axis_quaternion(axis: usize, angle: f64) -> [f32; 4] {
    let mut q = [0.0f32; 4];
    q[axis] = (0.5 * angle).sin() as f32;
    q[3] = (0.5 * angle).cos() as f32;
    q
}

struct Out {
    bytes: Vec<u8>,
    v: Version,
}

impl Out {
    fn i32(&mut self, x: i32) {
        self.bytes.extend(x.to_le_bytes());
    }
    fn f32(&mut self, x: f32) {
        self.bytes.extend(x.to_le_bytes());
    }
    /// A section: its count, from 4.1 its size, then what `body` writes.
    fn section(&mut self, count: usize, body: impl FnOnce(&mut Out)) {
        self.i32(count as i32);
        let size_at = self.bytes.len();
        if self.v.has_section_sizes() {
            self.i32(0);
        }
        let start = self.bytes.len();
        body(self);
        if self.v.has_section_sizes() {
            let size = (self.bytes.len() - start) as i32;
            self.bytes[size_at..size_at + 4].copy_from_slice(&size.to_le_bytes());
        }
    }
    fn body(&mut self, b: &SynthBody) {
        self.i32(b.id);
        for x in b.position {
            self.f32(x);
        }
        for x in b.orientation {
            self.f32(x);
        }
        self.f32(0.0004);
        self.bytes
            .extend((if b.tracked { 1i16 } else { 0i16 }).to_le_bytes());
    }
    fn channels(&mut self, id: i32, per_channel: &[usize]) {
        self.i32(id);
        self.i32(per_channel.len() as i32);
        for &n in per_channel {
            self.i32(n as i32);
            for k in 0..n {
                self.f32(k as f32 * 0.5);
            }
        }
    }
}

/// The datagram Motive would send for `f` in stream version `v`.
pub fn frame_datagram(f: &SynthFrame, v: Version) -> Vec<u8> {
    let mut o = Out {
        bytes: Vec::new(),
        v,
    };
    let c = f.clutter;
    o.i32(f.number);
    o.section(if c { 2 } else { 0 }, |o| {
        if c {
            for (name, n) in [("robot0", 4usize), ("all", 3)] {
                o.bytes.extend(name.as_bytes());
                o.bytes.push(0);
                o.i32(n as i32);
                for k in 0..n * 3 {
                    o.f32(k as f32 * 0.01);
                }
            }
        }
    });
    o.section(if c { 1 } else { 0 }, |o| {
        if c {
            for _ in 0..3 {
                o.f32(0.25);
            }
        }
    });
    o.section(f.bodies.len(), |o| {
        for b in &f.bodies {
            o.body(b);
        }
    });
    o.section(if c { 1 } else { 0 }, |o| {
        if c {
            o.i32(77);
            o.i32(2);
            for id in [771, 772] {
                o.body(&SynthBody {
                    id,
                    position: [1.0, 2.0, 3.0],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    tracked: true,
                });
            }
        }
    });
    if v.has_section_sizes() {
        o.section(if c { 1 } else { 0 }, |o| {
            if c {
                // An asset: id, one rigid body, no markers (the bridge skips it by size).
                o.i32(90);
                o.i32(1);
                o.body(&SynthBody {
                    id: 901,
                    position: [0.0; 3],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    tracked: true,
                });
                o.i32(0);
            }
        });
    }
    o.section(if c { 2 } else { 0 }, |o| {
        if c {
            for id in [5i32 << 16 | 1, 5 << 16 | 2] {
                o.i32(id);
                for x in [0.1f32, 0.2, 0.3, 0.014] {
                    o.f32(x);
                }
                o.bytes.extend(4i16.to_le_bytes());
                o.f32(0.0002);
            }
        }
    });
    o.section(if c { 1 } else { 0 }, |o| {
        if c {
            o.channels(3, &[2, 0, 1]);
        }
    });
    o.section(if c { 2 } else { 0 }, |o| {
        if c {
            o.channels(4, &[1]);
            o.channels(6, &[]);
        }
    });
    o.i32(0x0102_0304); // timecode
    o.i32(0); // subframe
    o.bytes.extend(f.timestamp.to_le_bytes());
    for t in f.ticks {
        o.bytes.extend(t.to_le_bytes());
    }
    if v.has_section_sizes() {
        o.i32(1_767_000_000);
        o.i32(123_456);
    }
    o.bytes.extend(0i16.to_le_bytes());
    o.i32(0); // end-of-data tag
    let mut d = Vec::with_capacity(4 + o.bytes.len());
    d.extend(crate::natnet::NAT_FRAMEOFDATA.to_le_bytes());
    d.extend((o.bytes.len() as u16).to_le_bytes());
    d.extend(o.bytes);
    d
}
