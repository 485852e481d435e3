//! The `lcm` crate's `Message` trait for our types, delegating to the pure-Rust codec, so code
//! using `lcm::Lcm::publish`/`subscribe` directly gets the same bytes and checks.

use super::codec::{ReadSource, Reader, Writer};
use super::types::{Body, Header, LcmType, Stamped};
use crate::robot_io::TrackedRobot;
use std::io::{Error, ErrorKind, Read, Result, Write};

fn encode_to<T: LcmType>(v: &T, buffer: &mut dyn Write) -> Result<()> {
    let mut w = Writer::new();
    v.encode_fields(&mut w)
        .map_err(|e| Error::new(ErrorKind::InvalidInput, e))?;
    buffer.write_all(&w.into_bytes())
}

fn decode_from<T: LcmType>(buffer: &mut dyn Read) -> Result<T> {
    let mut src = ReadSource::new(buffer);
    T::decode_fields(&mut Reader::new(&mut src)).map_err(|e| Error::new(ErrorKind::InvalidData, e))
}

fn size_of<T: LcmType>(v: &T) -> usize {
    // The trait wants a size without a way to fail; an unencodable value has no size worth
    // preallocating for, and encode reports the error.
    let mut w = Writer::new();
    match v.encode_fields(&mut w) {
        Ok(()) => w.into_bytes().len(),
        Err(_) => 0,
    }
}

macro_rules! impl_lcm_message {
    ($($t:ty),* $(,)?) => {$(
        impl lcm::Message for $t {
            fn hash() -> u64 {
                <$t as LcmType>::fingerprint()
            }
            fn encode(&self, buffer: &mut dyn Write) -> Result<()> {
                encode_to(self, buffer)
            }
            fn decode(buffer: &mut dyn Read) -> Result<Self> {
                decode_from(buffer)
            }
            fn size(&self) -> usize {
                size_of(self)
            }
        }
    )*};
}

impl_lcm_message!(Header, TrackedRobot);

impl<T: Body> lcm::Message for Stamped<T> {
    fn hash() -> u64 {
        <Self as LcmType>::fingerprint()
    }
    fn encode(&self, buffer: &mut dyn Write) -> Result<()> {
        encode_to(self, buffer)
    }
    fn decode(buffer: &mut dyn Read) -> Result<Self> {
        decode_from(buffer)
    }
    fn size(&self) -> usize {
        size_of(self)
    }
}
