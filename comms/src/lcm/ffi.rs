//! The few liblcm calls the transport needs. The `lcm` crate's `Lcm` cannot take a provider URL,
//! is not `Send`, and drops undecodable packets silently; we need all three, so we call the C
//! library directly (the `lcm` crate already links it).

use std::os::raw::{c_char, c_int, c_uint, c_void};

/// Opaque `lcm_t`.
#[repr(C)]
pub struct LcmT {
    _private: [u8; 0],
}

/// Opaque `lcm_subscription_t`.
#[repr(C)]
pub struct LcmSubscriptionT {
    _private: [u8; 0],
}

/// `lcm_recv_buf_t`.
#[repr(C)]
pub struct LcmRecvBuf {
    /// Payload.
    pub data: *mut c_void,
    /// Payload length, bytes.
    pub data_size: u32,
    /// Receive time, µs since the epoch.
    pub recv_utime: i64,
    /// The instance that received it.
    pub lcm: *mut LcmT,
}

/// `lcm_msg_handler_t`.
pub type LcmHandler = Option<
    unsafe extern "C" fn(rbuf: *const LcmRecvBuf, channel: *const c_char, user: *mut c_void),
>;

#[link(name = "lcm")]
unsafe extern "C" {
    pub fn lcm_create(provider: *const c_char) -> *mut LcmT;
    pub fn lcm_destroy(lcm: *mut LcmT);
    pub fn lcm_subscribe(
        lcm: *mut LcmT,
        channel: *const c_char,
        handler: LcmHandler,
        user: *mut c_void,
    ) -> *mut LcmSubscriptionT;
    pub fn lcm_unsubscribe(lcm: *mut LcmT, sub: *mut LcmSubscriptionT) -> c_int;
    pub fn lcm_subscription_set_queue_capacity(sub: *mut LcmSubscriptionT, n: c_int) -> c_int;
    pub fn lcm_publish(
        lcm: *mut LcmT,
        channel: *const c_char,
        data: *const c_void,
        len: c_uint,
    ) -> c_int;
    pub fn lcm_handle_timeout(lcm: *mut LcmT, timeout_ms: c_int) -> c_int;
}
