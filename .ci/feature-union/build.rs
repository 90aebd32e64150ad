// Empty: with a build script, cargo resolves the build-dependencies'
// features into the host graph (Cargo.toml).
fn main() {}
