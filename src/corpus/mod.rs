//! Whole test corpora: folders of scenes rendered into folders of
//! references, incrementally and in shards, and folders of images judged
//! against them with CI-native reports (`phongref render DIR --out-dir`,
//! `phongref manifest merge`, `phongref compare REF_DIR IMAGE_DIR`;
//! docs/corpus.md).
//!
//! - [`discover`]: the files of a folder, named by their relative paths,
//!   and the check that no two write the same outputs;
//! - [`render`]: the corpus render ([`Job`]) and its incremental rule;
//! - [`manifest`]: the manifest's schema, and [`merge`] of shards;
//! - [`shard`]: `--shard K/N`;
//! - [`identity`]: the build identity a manifest records;
//! - [`compare_dir`]: folder against folder;
//! - [`junit`]: the JUnit XML of a folder comparison.

pub mod compare_dir;
pub mod discover;
pub mod identity;
pub mod junit;
pub mod manifest;
pub mod render;
pub mod shard;

pub use identity::Build;
pub use manifest::{merge, Manifest};
pub use render::{Job, Outcome, Run};
pub use shard::Shard;

/// `n` and the noun, singular for one: `1 scene`, `30 scenes`.
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_is_singular() {
        assert_eq!(super::count(1, "scene"), "1 scene");
        assert_eq!(super::count(0, "scene"), "0 scenes");
        assert_eq!(super::count(30, "manifest"), "30 manifests");
    }
}
