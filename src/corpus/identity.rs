//! Which phongref made an output: the version and a build identity that,
//! unlike the version, changes with the code.
//!
//! A binary built from a clean git checkout is identified by its commit
//! (`git:<sha>`), the same on every machine that builds that commit, so
//! the shards of a CI matrix agree. A binary built from modified sources,
//! or outside git, is identified by the SHA-256 of its own file
//! (`exe-sha256:<hex>`), which changes with every change of code. The
//! commit is recorded by `build.rs`.

use sha2::{Digest, Sha256};

use crate::error::{Error, Result};

/// The phongref that renders, as a manifest records it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Build {
    /// The crate version (`0.1.0`).
    pub version: String,
    /// The identity two runs must share for an output to be reused.
    pub build: String,
    /// The git commit built from, when known (also when modified).
    pub commit: Option<String>,
    /// Whether the sources differed from `commit` (then `build` is the
    /// binary's hash).
    pub dirty: bool,
}

impl Build {
    /// This binary's identity. Hashing the executable reads it once, and
    /// only for a build from modified sources or outside git.
    pub fn current() -> Result<Build> {
        let commit = option_env!("PHONGREF_GIT_COMMIT");
        let dirty = option_env!("PHONGREF_GIT_DIRTY") == Some("1");
        Ok(Build {
            version: env!("CARGO_PKG_VERSION").to_string(),
            build: identity(commit, dirty, exe_sha256)?,
            commit: commit.map(str::to_string),
            dirty,
        })
    }
}

/// `git:<commit>` for a clean commit, else `exe-sha256:<hash>` from
/// `exe_hash`.
fn identity(
    commit: Option<&str>,
    dirty: bool,
    exe_hash: impl FnOnce() -> Result<String>,
) -> Result<String> {
    match commit {
        Some(c) if !dirty => Ok(format!("git:{c}")),
        _ => Ok(format!("exe-sha256:{}", exe_hash()?)),
    }
}

/// The SHA-256 of the running executable.
fn exe_sha256() -> Result<String> {
    let exe = std::env::current_exe()
        .map_err(|e| Error::Internal(format!("cannot find the running executable: {e}")))?;
    let bytes = std::fs::read(&exe).map_err(|e| Error::io(&exe, e))?;
    Ok(crate::scene::hex(&Sha256::digest(&bytes)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clean_commit_names_the_build_and_anything_else_hashes_the_binary() {
        let never = || -> Result<String> { panic!("no hash needed for a clean commit") };
        assert_eq!(identity(Some("ab12"), false, never).unwrap(), "git:ab12");
        let hash = || Ok("ffee".to_string());
        assert_eq!(
            identity(Some("ab12"), true, hash).unwrap(),
            "exe-sha256:ffee"
        );
        assert_eq!(identity(None, false, hash).unwrap(), "exe-sha256:ffee");
    }

    #[test]
    fn the_binary_hash_is_the_sha256_of_the_file() {
        let exe = std::env::current_exe().unwrap();
        let expected = crate::scene::hex(&Sha256::digest(std::fs::read(exe).unwrap()));
        assert_eq!(expected.len(), 64);
        assert_eq!(exe_sha256().unwrap(), expected);
        let build = Build::current().unwrap();
        assert_eq!(build.version, env!("CARGO_PKG_VERSION"));
        match &build.commit {
            Some(commit) if !build.dirty => assert_eq!(build.build, format!("git:{commit}")),
            _ => assert_eq!(build.build, format!("exe-sha256:{expected}")),
        }
    }
}
