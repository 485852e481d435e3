//! The bus abstraction the CAN backends talk to, and an in-memory bus for tests and for the
//! HIL rig on machines without CAN (this kernel has no vcan).

use super::CanFrame;
use crate::{Device, HalError};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// A non-blocking CAN interface.
pub trait CanBus {
    /// Queues a frame for transmission.
    fn send(&mut self, frame: &CanFrame) -> Result<(), HalError>;
    /// The next received frame, `None` when nothing is pending.
    fn try_recv(&mut self) -> Result<Option<CanFrame>, HalError>;
}

impl<B: CanBus + ?Sized> CanBus for &mut B {
    fn send(&mut self, frame: &CanFrame) -> Result<(), HalError> {
        (**self).send(frame)
    }
    fn try_recv(&mut self) -> Result<Option<CanFrame>, HalError> {
        (**self).try_recv()
    }
}

#[derive(Debug)]
struct Queue {
    frames: VecDeque<CanFrame>,
    capacity: usize,
    dropped: u64,
}

impl Queue {
    fn new(capacity: usize) -> Arc<Mutex<Queue>> {
        Arc::new(Mutex::new(Queue {
            frames: VecDeque::with_capacity(capacity),
            capacity,
            dropped: 0,
        }))
    }
}

/// One end of an in-memory point-to-point bus: what one end sends the other receives, in order.
/// Each direction holds at most `capacity` frames (allocated up front); when full the oldest
/// frame is dropped and counted, like a receiver that could not keep up.
#[derive(Debug, Clone)]
pub struct InMemoryBus {
    tx: Arc<Mutex<Queue>>,
    rx: Arc<Mutex<Queue>>,
}

fn lock(q: &Mutex<Queue>) -> std::sync::MutexGuard<'_, Queue> {
    // Plain data; a panic elsewhere leaves it consistent.
    q.lock().unwrap_or_else(|e| e.into_inner())
}

impl InMemoryBus {
    /// Two connected ends.
    pub fn pair(capacity: usize) -> (InMemoryBus, InMemoryBus) {
        let capacity = capacity.max(1);
        let (a, b) = (Queue::new(capacity), Queue::new(capacity));
        (
            InMemoryBus {
                tx: a.clone(),
                rx: b.clone(),
            },
            InMemoryBus { tx: b, rx: a },
        )
    }

    /// Frames this end sent that the other end's queue had to drop.
    pub fn dropped(&self) -> u64 {
        lock(&self.tx).dropped
    }
}

impl CanBus for InMemoryBus {
    fn send(&mut self, frame: &CanFrame) -> Result<(), HalError> {
        if frame.id > 0x7FF || frame.len > 8 {
            return Err(HalError::Bus {
                device: Device::Motors,
                message: format!("malformed frame id {:#x} len {}", frame.id, frame.len),
            });
        }
        let mut q = lock(&self.tx);
        if q.frames.len() >= q.capacity {
            q.frames.pop_front();
            q.dropped += 1;
        }
        q.frames.push_back(*frame);
        Ok(())
    }

    fn try_recv(&mut self) -> Result<Option<CanFrame>, HalError> {
        Ok(lock(&self.rx).frames.pop_front())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_delivers_in_order_and_drops_oldest_when_full() {
        let (mut a, mut b) = InMemoryBus::pair(2);
        for id in 1..=3 {
            a.send(&CanFrame::new(id, &[id as u8]).unwrap()).unwrap();
        }
        assert_eq!(a.dropped(), 1);
        assert_eq!(b.try_recv().unwrap().unwrap().id, 2);
        assert_eq!(b.try_recv().unwrap().unwrap().id, 3);
        assert_eq!(b.try_recv().unwrap(), None);
        b.send(&CanFrame::new(9, &[]).unwrap()).unwrap();
        assert_eq!(a.try_recv().unwrap().unwrap().id, 9);
        assert!(CanFrame::new(0x800, &[]).is_none() && CanFrame::new(1, &[0; 9]).is_none());
    }
}
