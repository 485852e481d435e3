//! End-to-end tests of the cotransport framework live in `tests/tests/`; this library is empty.
