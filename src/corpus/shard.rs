//! `--shard K/N`: the K-th of N deterministic slices of a sorted list, so
//! that N jobs of a CI matrix, a Slurm array or a Kubernetes indexed Job
//! share a corpus without talking to each other.
//!
//! Item `i` of the sorted list belongs to shard `i mod N`: the slices are
//! disjoint, cover the list, differ in size by at most one, and mix the
//! folders of a corpus (a folder of heavy scenes is not one shard's).

use std::fmt;

use crate::error::{Error, Result};

/// Shard `index` of `count` (0 <= index < count).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// K, from 0 (as `JOB_COMPLETION_INDEX` and `SLURM_ARRAY_TASK_ID` with
    /// `--array=0-(N-1)` count).
    pub index: u32,
    /// N, at least 1.
    pub count: u32,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(spec: &str) -> Result<Shard> {
        let bad = |why: &str| Error::Usage(format!("--shard {spec}: {why}"));
        let (k, n) = spec
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, such as 0/3"))?;
        let number = |s: &str, what: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| bad(&format!("{what} `{s}` is not a whole number")))
        };
        let (index, count) = (number(k, "K")?, number(n, "N")?);
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index >= count {
            return Err(bad(&format!("K must be below N (0 to {})", count - 1)));
        }
        Ok(Shard { index, count })
    }

    /// This shard's items of the sorted `items`, in order.
    pub fn select<T>(&self, items: Vec<T>) -> Vec<T> {
        items
            .into_iter()
            .enumerate()
            .filter(|(i, _)| *i as u64 % u64::from(self.count) == u64::from(self.index))
            .map(|(_, item)| item)
            .collect()
    }

    /// The manifest a shard writes, `manifest.K-of-N.json`: shards sharing
    /// one output folder do not overwrite each other's.
    pub fn manifest_name(&self) -> String {
        format!("manifest.{}-of-{}.json", self.index, self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_are_disjoint_cover_and_balance() {
        for count in 1..6u32 {
            for len in [0usize, 1, 7, 30] {
                let items: Vec<usize> = (0..len).collect();
                let mut seen = Vec::new();
                for index in 0..count {
                    let part = Shard { index, count }.select(items.clone());
                    assert!(part.len() >= len / count as usize);
                    assert!(part.len() <= len.div_ceil(count as usize));
                    assert!(part.windows(2).all(|w| w[0] < w[1]), "in order");
                    seen.extend(part);
                }
                seen.sort();
                assert_eq!(seen, items, "{count} shards of {len}");
            }
        }
    }

    #[test]
    fn parses_and_refuses() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        assert_eq!(Shard { index: 2, count: 3 }.to_string(), "2/3");
        for (spec, why) in [
            ("3/3", "K must be below N (0 to 2)"),
            ("0/0", "N must be at least 1"),
            ("1", "expected K/N"),
            ("a/3", "K `a` is not a whole number"),
            ("-1/3", "K `-1` is not a whole number"),
        ] {
            let err = Shard::parse(spec).unwrap_err().to_string();
            assert!(err.contains(why) && err.contains(spec), "{spec}: {err}");
        }
    }
}
