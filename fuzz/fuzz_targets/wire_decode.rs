//! Any bytes into the wire decoder: a message or a typed error; what decodes encodes back to
//! the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((h, m)) = comms::wire::decode_message(data) {
        let again = comms::wire::encode_message(&h, &m).expect("a decoded message encodes");
        assert_eq!(again, data);
    }
    let _ = comms::wire::claimed_sender(data);
});
