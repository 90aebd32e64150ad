//! Finding the line of a key in a scene file, for error messages.
//!
//! Validation works on parsed values, which have no positions; when it
//! rejects `light[2].cutoff` this module finds that key's line in the TOML
//! source. JSON sources get the key path only.

use toml::de::{DeTable, DeValue};

/// One step of a key path: a table key or an array index.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// A key in a table.
    Key(String),
    /// An element of an array.
    Index(usize),
}

/// Formats a path as `light[2].cutoff`.
pub fn path_string(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// The 1-based line of byte offset `offset` in `src`.
pub fn line_of(src: &str, offset: usize) -> usize {
    src.as_bytes()[..offset.min(src.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The line of the deepest part of `path` that exists in the TOML `src`.
pub fn toml_line(src: &str, path: &[Step]) -> Option<usize> {
    let doc = DeTable::parse(src).ok()?;
    let mut start = doc.span().start;
    let mut table = Some(doc.get_ref());
    let mut array = None;
    for step in path {
        let found = match (step, table, array) {
            (Step::Key(k), Some(t), _) => t
                .iter()
                .find(|(key, _)| key.get_ref().as_ref() == k.as_str())
                .map(|(key, value)| (key.span().start, value)),
            (Step::Index(i), _, Some(a)) => {
                let a: &toml::de::DeArray = a;
                a.into_iter()
                    .nth(*i)
                    .map(|value| (value.span().start, value))
            }
            _ => None,
        };
        let Some((at, value)) = found else { break };
        start = at;
        (table, array) = match value.get_ref() {
            DeValue::Table(t) => (Some(t), None),
            DeValue::Array(a) => (None, Some(a)),
            _ => (None, None),
        };
    }
    Some(line_of(src, start))
}
