//! Cross-crate tests only (see `tests/`).
