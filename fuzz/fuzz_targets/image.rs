//! Bytes through `compare`'s image readers: written as `f.exr` and as
//! `f.png`, each read by its header ([`oracle::declared_size`]) and in full
//! ([`oracle::read_image`], in both PNG decodings): no panic, every error
//! names the file, and a decoded image has the size its header declared
//! (at most `MAX_PIXELS`), with buffers of that size.

#![no_main]

#[path = "common.rs"]
mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use phongref::oracle;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| common::scratch("image", &[]))
}

fuzz_target!(|data: &[u8]| {
    for name in ["f.exr", "f.png"] {
        let path = dir().join(name);
        std::fs::write(&path, data).unwrap();
        let declared = oracle::declared_size(&path);
        if let Err(e) = &declared {
            common::check_error(e);
        }
        for srgb in [false, true] {
            match oracle::read_image(&path, srgb) {
                Ok(film) => {
                    let size = declared.as_ref().expect("read, so its header was read");
                    assert_eq!((film.width, film.height), *size);
                    let n = film.width as usize * film.height as usize;
                    assert!(n as u64 <= phongref::scene::MAX_PIXELS);
                    assert_eq!((film.rgb.len(), film.alpha.len()), (3 * n, n));
                }
                Err(e) => common::check_error(&e),
            }
        }
    }
});
