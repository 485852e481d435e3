//! A classic CAN 2.0A frame (11-bit id, up to 8 data bytes), plain `Copy` data.

/// One CAN frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CanFrame {
    /// 11-bit identifier.
    pub id: u16,
    /// Number of data bytes, 0..=8.
    pub len: u8,
    /// Data; bytes beyond `len` are zero.
    pub data: [u8; 8],
}

impl CanFrame {
    /// A frame from an id and a payload of at most 8 bytes (`None` otherwise, or for an id
    /// beyond 11 bits).
    pub fn new(id: u16, payload: &[u8]) -> Option<Self> {
        if id > 0x7FF || payload.len() > 8 {
            return None;
        }
        let mut data = [0u8; 8];
        data[..payload.len()].copy_from_slice(payload);
        Some(Self {
            id,
            len: payload.len() as u8,
            data,
        })
    }

    /// The payload.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(8))]
    }
}
