//! [`CanBus`] over a Linux SocketCAN interface (feature `can`).

use super::{CanBus, CanFrame};
use crate::{Device, HalError};
use socketcan::{CanSocket, EmbeddedFrame, Id, Socket, StandardId};
use std::io::ErrorKind;

/// A non-blocking raw CAN socket (`can0`, `vcan0` …). Only classic data frames with standard
/// ids are passed on; extended-id, remote and error frames are skipped.
pub struct SocketCanBus {
    sock: CanSocket,
    device: Device,
}

fn io(device: Device, what: &str, e: std::io::Error) -> HalError {
    HalError::Io {
        device,
        message: format!("{what}: {e}"),
    }
}

impl SocketCanBus {
    /// Opens `ifname` non-blocking; `device` names the bus in errors (usually `Device::Motors`).
    pub fn open(ifname: &str, device: Device) -> Result<Self, HalError> {
        let sock = CanSocket::open(ifname).map_err(|e| io(device, &format!("open {ifname}"), e))?;
        sock.set_nonblocking(true)
            .map_err(|e| io(device, "set_nonblocking", e))?;
        Ok(Self { sock, device })
    }
}

impl CanBus for SocketCanBus {
    fn send(&mut self, f: &CanFrame) -> Result<(), HalError> {
        let frame = StandardId::new(f.id)
            .and_then(|id| socketcan::CanFrame::new(id, f.payload()))
            .ok_or_else(|| HalError::Bus {
                device: self.device,
                message: format!("malformed frame id {:#x} len {}", f.id, f.len),
            })?;
        match self.sock.write_frame(&frame) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::WouldBlock => Err(HalError::Bus {
                device: self.device,
                message: "transmit queue full".into(),
            }),
            Err(e) => Err(io(self.device, "write", e)),
        }
    }

    fn try_recv(&mut self) -> Result<Option<CanFrame>, HalError> {
        loop {
            match self.sock.read_frame() {
                Ok(socketcan::CanFrame::Data(d)) => {
                    if let Id::Standard(id) = d.id()
                        && let Some(f) = CanFrame::new(id.as_raw(), d.data())
                    {
                        return Ok(Some(f));
                    }
                }
                Ok(_) => {}
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(None),
                Err(e) => return Err(io(self.device, "read", e)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_interface_is_an_io_error() {
        // This machine has no CAN; where a vcan0 exists this still fails for the bogus name.
        let e = SocketCanBus::open("nocan-xyz0", Device::Motors)
            .err()
            .unwrap();
        assert!(
            matches!(
                e,
                HalError::Io {
                    device: Device::Motors,
                    ..
                }
            ),
            "{e}"
        );
    }
}
