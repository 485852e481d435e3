//! Any bytes as an LCM log: events or a typed error, then a rebuilt run log or a typed error,
//! with and without the corpus key (fuzz/corpus/lcmlog/keyed.key).
#![no_main]

use runlog::recording::{RebuildOptions, parse_log, run_log_from_events};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let key = comms::auth::RunKey::new(b"fuzz corpus key, not a secret!!").expect("long enough");
    if let Ok(read) = parse_log(data, "fuzz") {
        for k in [None, Some(&key)] {
            let opts = RebuildOptions {
                key: k,
                run_id: None,
                roster: None,
                ..Default::default()
            };
            let _ = run_log_from_events(&read.events, "fuzz", opts);
        }
    }
});
