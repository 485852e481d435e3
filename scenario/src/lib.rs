//! Scenario files: TOML schema, validation and the built-in defaults.
