//! Records which source the binary is built from, for the build identity
//! of a corpus manifest (`phongref::corpus::identity`): the git commit, and
//! whether the files that make up the binary (`src/`, `build.rs`,
//! `Cargo.toml`, `Cargo.lock`) differ from it. Outside a git checkout (a
//! crates.io download, a tarball) or without git, nothing is recorded and
//! the binary identifies itself by its own SHA-256 at run time.

use std::path::Path;
use std::process::Command;

/// The files whose content is the binary's: what "dirty" looks at.
const SOURCES: [&str; 4] = ["src", "build.rs", "Cargo.toml", "Cargo.lock"];

fn main() {
    for source in SOURCES {
        println!("cargo:rerun-if-changed={source}");
    }
    let Some(commit) = commit() else {
        return;
    };
    // A new commit or a switch of branch changes the identity without
    // touching the sources.
    for git_file in git_files() {
        println!("cargo:rerun-if-changed={git_file}");
    }
    let dirty = git(&[&["status", "--porcelain", "--"][..], &SOURCES[..]].concat())
        .is_none_or(|status| !status.is_empty());
    println!("cargo:rustc-env=PHONGREF_GIT_COMMIT={commit}");
    println!("cargo:rustc-env=PHONGREF_GIT_DIRTY={}", u8::from(dirty));
}

/// The commit checked out, if this crate is tracked by the repository
/// git finds here (not merely inside some unrelated checkout).
fn commit() -> Option<String> {
    git(&["ls-files", "--error-unmatch", "build.rs"])?;
    git(&["rev-parse", "HEAD"]).filter(|c| c.len() == 40)
}

/// HEAD, the branch it names and the packed refs: the files a commit or
/// checkout rewrites. Only those that exist (cargo would rerun the script
/// on every build for a missing one).
fn git_files() -> Vec<String> {
    let mut names = vec!["HEAD".to_string(), "packed-refs".to_string()];
    names.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    names
        .iter()
        .filter_map(|name| git(&["rev-parse", "--git-path", name]))
        .filter(|path| Path::new(path).exists())
        .collect()
}

/// Runs git in the crate's folder; its trimmed output if it succeeded.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8(out.stdout).ok()?.trim().to_string())
}
