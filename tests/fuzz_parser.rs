//! Property: the reference scenes, mutated (random byte edits, deleted,
//! duplicated and inserted lines, numbers replaced by extremes such as
//! 1e308, -0, nan and huge integers), in TOML and in JSON, never make `Scene::from_source`
//! panic, and every error it returns names the file it is about. The
//! cargo-fuzz targets in `fuzz/` explore further; this runs in CI.

use crate::common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use phongref::scene::Scene;
use phongref::Error;
use proptest::prelude::*;

/// What numbers are replaced with.
const EXTREMES: &[&str] = &[
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "0",
    "0.0",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "5e-324",
    "1e-320",
    "-1",
    "65536",
    "4294836225",
    "4294901761",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "99999999999999999999999999999",
    "1e15",
    "1.0000000000000002e15",
    "1e300",
    "1e9",
    "180",
    "90",
];

/// Lines of keys the reference scenes lack, inserted anywhere (their
/// numbers then mutated too).
const LINES: &[&str] = &[
    "[render]\nsamples_per_pixel = 4\n",
    "samples_per_pixel = 9\n",
    "samples = 16\n",
    "terminator = \"hanika\"\n",
    "tessellation = { kind = \"uv\", stacks = 4, slices = 8 }\n",
    "tessellation = { kind = \"ico\", subdivisions = 2 }\n",
    "scale = [1.0, -2.0, 3.0]\n",
    "scale = 0.5\n",
    "rotate = [90.0, 45.0, 1.0]\n",
    "[[object]]\nmesh = \"meshes/two_tone.obj\"\n",
    "[[object]]\nshape = \"plane\"\nsize = [1.0, 2.0]\n",
    "[[light]]\nkind = \"disk\"\ncenter = [0.0, 2.0, 0.0]\nnormal = [0.0, -1.0, 0.0]\nradius = 0.5\n",
];

/// The scenes mutated, as (file name, text): the reference scenes, each
/// also as JSON, and the other seeds of the scene fuzz target (which use
/// more keys; their meshes are the reference ones).
fn sources() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let seeds = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/scene");
    let mut files: Vec<_> = std::fs::read_dir(common::reference_dir())
        .unwrap()
        .chain(std::fs::read_dir(seeds).unwrap())
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        match path.extension().and_then(|e| e.to_str()) {
            Some("toml") => {
                let value: serde_json::Value = toml::from_str(&text).unwrap();
                out.push((
                    "mutant.json".into(),
                    serde_json::to_string_pretty(&value).unwrap(),
                ));
                out.push(("mutant.toml".into(), text));
            }
            Some("json") => out.push(("mutant.json".into(), text)),
            _ => {}
        }
    }
    out
}

#[derive(Clone, Debug)]
enum Edit {
    Byte(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    DeleteLine(usize),
    DuplicateLine(usize),
    InsertLine(usize, &'static str),
    Number(usize, &'static str),
}

fn edit() -> impl Strategy<Value = Edit> {
    let byte = || {
        prop_oneof![
            any::<u8>(),
            prop::sample::select(b"[]{}\"'=,.#\n\\-+e0123456789 _".to_vec()),
        ]
    };
    prop_oneof![
        1 => (any::<usize>(), byte()).prop_map(|(i, b)| Edit::Byte(i, b)),
        1 => (any::<usize>(), byte()).prop_map(|(i, b)| Edit::Insert(i, b)),
        1 => any::<usize>().prop_map(Edit::Delete),
        1 => any::<usize>().prop_map(Edit::DeleteLine),
        1 => any::<usize>().prop_map(Edit::DuplicateLine),
        2 => (any::<usize>(), prop::sample::select(LINES)).prop_map(|(i, l)| Edit::InsertLine(i, l)),
        4 => (any::<usize>(), prop::sample::select(EXTREMES)).prop_map(|(i, x)| Edit::Number(i, x)),
    ]
}

/// Byte ranges of the numbers in `text`: runs of `0-9 . e E + - _` that
/// hold a digit.
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let part = |b: u8| b.is_ascii_digit() || b".eE+-_".contains(&b);
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if part(text[i]) {
            let start = i;
            while i < text.len() && part(text[i]) {
                i += 1;
            }
            if text[start..i].iter().any(u8::is_ascii_digit) {
                out.push((start, i));
            }
        } else {
            i += 1;
        }
    }
    out
}

fn apply(mut text: Vec<u8>, edit: &Edit) -> Vec<u8> {
    let lines = |text: &[u8]| -> Vec<Vec<u8>> {
        text.split_inclusive(|&b| b == b'\n')
            .map(<[u8]>::to_vec)
            .collect()
    };
    match *edit {
        _ if text.is_empty() => {}
        Edit::Byte(i, b) => {
            let n = text.len();
            text[i % n] = b;
        }
        Edit::Insert(i, b) => text.insert(i % (text.len() + 1), b),
        Edit::Delete(i) => {
            text.remove(i % text.len());
        }
        Edit::DeleteLine(i) => {
            let mut l = lines(&text);
            let n = l.len();
            l.remove(i % n);
            text = l.concat();
        }
        Edit::DuplicateLine(i) => {
            let mut l = lines(&text);
            let k = i % l.len();
            l.insert(k, l[k].clone());
            text = l.concat();
        }
        Edit::InsertLine(i, line) => {
            let mut l = lines(&text);
            let k = i % (l.len() + 1);
            l.insert(k, line.as_bytes().to_vec());
            text = l.concat();
        }
        Edit::Number(i, x) => {
            let spans = numbers(&text);
            if !spans.is_empty() {
                let (a, b) = spans[i % spans.len()];
                text.splice(a..b, x.bytes());
            }
        }
    }
    text
}

/// The file an error is about, if it names one.
fn file_of(e: &Error) -> Option<&Path> {
    match e {
        Error::Input { at, .. } => at.file.as_deref(),
        Error::Io { path, .. } => Some(path),
        Error::Usage(_)
        | Error::Memory(_)
        | Error::Cancelled
        | Error::Gpu(_)
        | Error::Internal(_) => None,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_never_panic_and_errors_name_the_file(
        which in any::<prop::sample::Index>(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let sources = sources();
        let (name, text) = &sources[which.index(sources.len())];
        let bytes = edits.iter().fold(text.clone().into_bytes(), apply);
        let src = String::from_utf8_lossy(&bytes).into_owned();
        let file = common::reference_dir().join(name);
        let result = catch_unwind(AssertUnwindSafe(|| Scene::from_source(&file, &src)));
        let Ok(result) = result else {
            return Err(TestCaseError::fail(format!("from_source panicked on {name}:\n{src}")));
        };
        if let Err(e) = result {
            let msg = e.to_string();
            let about = file_of(&e);
            prop_assert!(about.is_some(), "the error names no file: {msg}");
            let about = about.unwrap();
            prop_assert!(msg.contains(&*about.display().to_string()), "{msg}");
            // The scene itself, or a mesh it names (or that mesh's MTL).
            let mesh_name = about.file_name().unwrap_or_default().to_string_lossy().into_owned();
            prop_assert!(
                about == file
                    || (!mesh_name.is_empty() && src.contains(&mesh_name))
                    || about.extension().is_some_and(|e| e == "mtl"),
                "error about {}, not {name}: {msg}\n{src}", about.display()
            );
            if about == file {
                prop_assert!(msg.contains(name.as_str()), "{msg}");
            }
        }
    }
}
