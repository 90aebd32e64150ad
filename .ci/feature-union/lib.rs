//! Empty: this crate exists for its dependencies' features (Cargo.toml).
