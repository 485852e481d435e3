//! The bridge configuration shown in docs/ passes validation and maps what it says.

use mocap::BridgeConfig;
use std::path::Path;

#[test]
fn the_documented_natnet_configuration_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/examples/natnet.toml");
    let c = BridgeConfig::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(c.object.map(|(b, _)| b), Some(10));
    assert_eq!(
        c.robots.iter().map(|r| (r.0, r.1)).collect::<Vec<_>>(),
        [(0, 1), (1, 2), (2, 3), (3, 4)]
    );
    assert_eq!(c.file.natnet.port, mocap::config::DEFAULT_PORT);
}
