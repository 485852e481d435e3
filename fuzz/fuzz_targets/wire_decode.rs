//! Any bytes into the wire decoder: a message or a typed error; what decodes encodes to a
//! canonical form — the same bytes, but for the pose of an object the frame does not see, a
//! field the format leaves free.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((h, m)) = comms::wire::decode_message(data) {
        let again = comms::wire::encode_message(&h, &m).expect("a decoded message encodes");
        let (h2, m2) = comms::wire::decode_message(&again).expect("an encoding decodes");
        assert_eq!(comms::wire::encode_message(&h2, &m2).expect("encodes"), again);
        if again != data {
            assert!(matches!(&m, comms::Message::Tracking(t) if t.object.is_none()));
        }
    }
    let _ = comms::wire::claimed_sender(data);
});
