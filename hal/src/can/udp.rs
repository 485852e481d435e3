//! [`CanBus`] over UDP in the cannelloni frame format ([`super::cannelloni`]): the robot's CAN
//! frames reach a CAN–Ethernet gateway that speaks cannelloni, a `cannelloni` tunnel into a
//! SocketCAN interface, or the HIL rig on this or another machine, with no kernel CAN.
//!
//! Each frame sent is one datagram (lowest latency; the format allows many per datagram, and
//! received ones may hold many). Datagrams from any address but the peer's, and datagrams that
//! break the format, are dropped and counted ([`UdpCanStats`]), never a panic. The socket is
//! non-blocking and the receive buffer and queue are allocated once, so a release of the
//! robot's loop allocates nothing.

use super::{CanBus, CanFrame, cannelloni};
use crate::{Device, HalError};
use std::collections::VecDeque;
use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};

/// What the bus counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UdpCanStats {
    /// Datagrams sent.
    pub sent: u64,
    /// Datagrams received and decoded.
    pub received: u64,
    /// Frames delivered.
    pub frames: u64,
    /// Datagrams dropped for breaking the format.
    pub malformed: u64,
    /// Well-formed frames not this project's (extended id, remote, error, CAN FD).
    pub skipped: u64,
    /// Datagrams from another address than the peer's.
    pub foreign: u64,
    /// Frames dropped because the receive queue was full (the oldest go).
    pub overflowed: u64,
    /// Frames not sent because no peer is known yet (a rig that has not heard its robot).
    pub unaddressed: u64,
    /// The last reason a datagram was dropped as malformed.
    pub last_malformed: Option<cannelloni::DecodeError>,
}

/// Where the bus sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Peer {
    /// A fixed address (the robot: its gateway or rig).
    Fixed(SocketAddr),
    /// The sender of the first well-formed datagram, fixed from then on (the rig: its robot).
    Learn(Option<SocketAddr>),
}

/// A CAN bus over UDP (cannelloni format).
#[derive(Debug)]
pub struct UdpCanBus {
    sock: UdpSocket,
    peer: Peer,
    device: Device,
    seq: u8,
    buf: Box<[u8; cannelloni::MAX_DATAGRAM]>,
    queue: VecDeque<CanFrame>,
    stats: UdpCanStats,
}

/// Frames held between `try_recv` calls (one datagram of the largest size holds 320).
const QUEUE: usize = 512;

fn io(device: Device, what: &str, e: std::io::Error) -> HalError {
    HalError::Io {
        device,
        message: format!("{what}: {e}"),
    }
}

impl UdpCanBus {
    fn open(bind: SocketAddr, peer: Peer, device: Device) -> Result<Self, HalError> {
        let sock = UdpSocket::bind(bind).map_err(|e| io(device, &format!("bind {bind}"), e))?;
        sock.set_nonblocking(true)
            .map_err(|e| io(device, "set_nonblocking", e))?;
        Ok(Self {
            sock,
            peer,
            device,
            seq: 0,
            buf: Box::new([0; cannelloni::MAX_DATAGRAM]),
            queue: VecDeque::with_capacity(QUEUE),
            stats: UdpCanStats::default(),
        })
    }

    /// A bus to `peer` (`HOST:PORT`, the gateway or the rig), from an ephemeral local port;
    /// only `peer`'s datagrams are taken.
    pub fn connect(peer: &str, device: Device) -> Result<Self, HalError> {
        let addr = resolve(peer, device)?;
        let bind: SocketAddr = if addr.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        Self::open(bind, Peer::Fixed(addr), device)
    }

    /// A bus listening on `bind` (`HOST:PORT`) that answers the first sender of a well-formed
    /// datagram and, from then on, only it (the HIL rig's end: one robot per port).
    pub fn serve(bind: &str, device: Device) -> Result<Self, HalError> {
        let addr = resolve(bind, device)?;
        Self::open(addr, Peer::Learn(None), device)
    }

    /// The local address (its port, when bound to port 0).
    pub fn local_addr(&self) -> Result<SocketAddr, HalError> {
        self.sock
            .local_addr()
            .map_err(|e| io(self.device, "local_addr", e))
    }

    /// The peer, once known.
    pub fn peer(&self) -> Option<SocketAddr> {
        match self.peer {
            Peer::Fixed(a) | Peer::Learn(Some(a)) => Some(a),
            Peer::Learn(None) => None,
        }
    }

    /// What the bus counted so far.
    pub fn stats(&self) -> UdpCanStats {
        self.stats
    }

    /// Reads every waiting datagram into the queue.
    fn pump(&mut self) -> Result<(), HalError> {
        loop {
            let (n, from) = match self.sock.recv_from(&mut self.buf[..]) {
                Ok(r) => r,
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                // A previous send to a closed port (ICMP unreachable): the peer is not there
                // yet or has gone; the feedback timeouts above say what that means.
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => continue,
                Err(e) => return Err(io(self.device, "recv", e)),
            };
            if self.peer().is_some_and(|p| p != from) {
                self.stats.foreign += 1;
                continue;
            }
            let queue = &mut self.queue;
            let overflowed = &mut self.stats.overflowed;
            match cannelloni::decode(&self.buf[..n], |f| {
                if queue.len() >= QUEUE {
                    queue.pop_front();
                    *overflowed += 1;
                }
                queue.push_back(f);
            }) {
                Ok(d) => {
                    self.stats.received += 1;
                    self.stats.frames += u64::from(d.frames);
                    self.stats.skipped += u64::from(d.skipped);
                    if let Peer::Learn(None) = self.peer {
                        self.peer = Peer::Learn(Some(from));
                    }
                }
                Err(e) => {
                    self.stats.malformed += 1;
                    self.stats.last_malformed = Some(e);
                }
            }
        }
    }
}

fn resolve(addr: &str, device: Device) -> Result<SocketAddr, HalError> {
    addr.to_socket_addrs()
        .map_err(|e| io(device, &format!("address {addr:?}"), e))?
        .next()
        .ok_or_else(|| HalError::Io {
            device,
            message: format!("address {addr:?} resolves to nothing"),
        })
}

impl CanBus for UdpCanBus {
    fn send(&mut self, frame: &CanFrame) -> Result<(), HalError> {
        if frame.id > 0x7FF || frame.len > 8 {
            return Err(HalError::Bus {
                device: self.device,
                message: format!("malformed frame id {:#x} len {}", frame.id, frame.len),
            });
        }
        let Some(peer) = self.peer() else {
            self.stats.unaddressed += 1;
            return Ok(());
        };
        let mut out = [0u8; cannelloni::HEADER_LEN + cannelloni::frame_len(8)];
        let n = cannelloni::encode(self.seq, std::slice::from_ref(frame), &mut out).ok_or_else(
            || HalError::Bus {
                device: self.device,
                message: "a frame did not fit its datagram".into(),
            },
        )?;
        self.seq = self.seq.wrapping_add(1);
        match self.sock.send_to(&out[..n], peer) {
            Ok(_) => {
                self.stats.sent += 1;
                Ok(())
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => Err(HalError::Bus {
                device: self.device,
                message: "transmit queue full".into(),
            }),
            // Nobody listens at the peer yet: the frame is lost, as on a bus with no other
            // node; the drive's and the robot's timeouts take it from there.
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(io(self.device, "send", e)),
        }
    }

    fn try_recv(&mut self) -> Result<Option<CanFrame>, HalError> {
        if self.queue.is_empty() {
            self.pump()?;
        }
        Ok(self.queue.pop_front())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn recv_within(bus: &mut UdpCanBus, n: usize) -> Vec<CanFrame> {
        let until = Instant::now() + Duration::from_secs(2);
        let mut v = Vec::new();
        while v.len() < n && Instant::now() < until {
            match bus.try_recv().unwrap() {
                Some(f) => v.push(f),
                None => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        v
    }

    #[test]
    fn a_robot_and_its_rig_exchange_frames_and_strangers_are_counted() {
        let mut rig = UdpCanBus::serve("127.0.0.1:0", Device::Motors).unwrap();
        let at = rig.local_addr().unwrap().to_string();
        let mut robot = UdpCanBus::connect(&at, Device::Motors).unwrap();
        // Before the robot speaks the rig has no one to answer.
        rig.send(&CanFrame::new(1, &[1]).unwrap()).unwrap();
        assert_eq!(rig.stats().unaddressed, 1);
        let sent: Vec<_> = (0..5u8)
            .map(|k| CanFrame::new(0x100 + u16::from(k), &[k; 3]).unwrap())
            .collect();
        for f in &sent {
            robot.send(f).unwrap();
        }
        assert_eq!(recv_within(&mut rig, 5), sent);
        assert_eq!(
            rig.peer().map(|a| a.port()),
            Some(robot.local_addr().unwrap().port())
        );
        rig.send(&CanFrame::new(0x7ff, &[9, 9]).unwrap()).unwrap();
        assert_eq!(
            recv_within(&mut robot, 1),
            [CanFrame::new(0x7ff, &[9, 9]).unwrap()]
        );
        // A stranger, and a malformed datagram from the robot's own port.
        let stranger = UdpSocket::bind("127.0.0.1:0").unwrap();
        stranger.send_to(&[2, 0, 0, 0, 0], &at).unwrap();
        let mut raw = [0u8; 32];
        let n = cannelloni::encode(0, &[CanFrame::new(5, &[5]).unwrap()], &mut raw).unwrap();
        stranger.send_to(&raw[..n], &at).unwrap();
        robot
            .sock
            .send_to(&[2, 0, 0, 0, 1, 0, 0], rig.local_addr().unwrap())
            .unwrap();
        robot.send(&CanFrame::new(0x200, &[]).unwrap()).unwrap();
        assert_eq!(
            recv_within(&mut rig, 1),
            [CanFrame::new(0x200, &[]).unwrap()]
        );
        let st = rig.stats();
        assert_eq!((st.foreign, st.malformed, st.frames), (2, 1, 6), "{st:?}");
        assert_eq!(
            st.last_malformed,
            Some(cannelloni::DecodeError::Truncated { index: 0, count: 1 })
        );
    }

    #[test]
    fn no_one_listening_is_no_error_and_a_bad_address_is_named() {
        let free = UdpSocket::bind("127.0.0.1:0").unwrap();
        let at = free.local_addr().unwrap().to_string();
        drop(free);
        let mut robot = UdpCanBus::connect(&at, Device::Motors).unwrap();
        for _ in 0..3 {
            robot.send(&CanFrame::new(1, &[]).unwrap()).unwrap();
            assert_eq!(robot.try_recv().unwrap(), None);
        }
        let e = UdpCanBus::connect("no-such-host.invalid:1", Device::Motors).unwrap_err();
        assert!(e.to_string().contains("no-such-host.invalid"), "{e}");
        let e = UdpCanBus::connect("127.0.0.1", Device::Motors).unwrap_err();
        assert!(e.to_string().contains("127.0.0.1"), "{e}");
    }
}
