//! Any text as a scenario file: a validated scenario (whose object and path build) or a typed
//! error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(s) = scenario::Scenario::from_toml_str(&text, "fuzz") {
        let _ = s.object();
        let _ = s.path_poses();
    }
});
