//! Images: the float RGB + coverage film, and EXR / PNG reading and writing.
//!
//! Writes are atomic: a temporary file in the destination's folder, renamed
//! over the destination only when complete, so a failed run never leaves a
//! partial file nor touches an existing one.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::aov::Aovs;
use crate::error::{Error, Result};

/// A linear RGB image with per-pixel coverage; row 0 is the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB triples, row-major from the top-left.
    pub rgb: Vec<f32>,
    /// Coverage per pixel: the fraction of its samples that hit geometry.
    pub alpha: Vec<f32>,
    /// Extra channels (depth, normal, primitive), when asked for.
    pub aovs: Aovs,
}

impl Film {
    /// A black, uncovered image.
    pub fn new(width: u32, height: u32) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            rgb: vec![0.0; 3 * n],
            alpha: vec![0.0; n],
            aovs: Aovs::default(),
        }
    }

    fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// The RGB value at column `x`, row `y`.
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 3] {
        let i = 3 * self.index(x, y);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The coverage at column `x`, row `y`.
    pub fn coverage(&self, x: u32, y: u32) -> f32 {
        self.alpha[self.index(x, y)]
    }

    /// Sets a pixel.
    pub fn set(&mut self, x: u32, y: u32, rgb: [f32; 3], alpha: f32) {
        let i = self.index(x, y);
        self.rgb[3 * i..3 * i + 3].copy_from_slice(&rgb);
        self.alpha[i] = alpha;
    }

    /// Writes an EXR: f32 channels R, G, B (raw linear values) and A
    /// (coverage), the AOV channels the film has ([`crate::aov`]), and
    /// `attributes` as text header attributes.
    pub fn write_exr(&self, path: &Path, attributes: &[(String, String)]) -> Result<()> {
        use exr::prelude::*;
        let (w, h) = (self.width as usize, self.height as usize);
        let every = |v: &[f32], c: usize, n: usize| -> Vec<f32> {
            v.iter().skip(c).step_by(n).copied().collect()
        };
        let f32s = |name: &str, data: Vec<f32>| AnyChannel::new(name, FlatSamples::F32(data));
        let u32s =
            |name: &str, data: &[u32]| AnyChannel::new(name, FlatSamples::U32(data.to_vec()));
        let mut list = vec![
            f32s("R", every(&self.rgb, 0, 3)),
            f32s("G", every(&self.rgb, 1, 3)),
            f32s("B", every(&self.rgb, 2, 3)),
            f32s("A", self.alpha.clone()),
        ];
        let a = &self.aovs;
        if let Some(z) = &a.depth {
            list.push(f32s("Z", z.clone()));
        }
        if let Some(n) = &a.normal {
            for (c, name) in ["N.X", "N.Y", "N.Z"].into_iter().enumerate() {
                list.push(f32s(name, every(n, c, 3)));
            }
        }
        if let (Some(prim), Some(surface)) = (&a.prim, &a.surface) {
            list.push(u32s("prim.id", prim));
            list.push(u32s("prim.surface", surface));
        }
        let channels = AnyChannels::sort(SmallVec::from_vec(list));
        let layer_attributes = LayerAttributes {
            software_name: Some(Text::from(concat!("phongref ", env!("CARGO_PKG_VERSION")))),
            ..LayerAttributes::default()
        };
        let layer = Layer::new((w, h), layer_attributes, Encoding::SMALL_LOSSLESS, channels);
        let mut image = Image::from_layer(layer);
        for (k, v) in attributes {
            image.attributes.other.insert(
                Text::from(k.as_str()),
                AttributeValue::Text(Text::from(v.as_str())),
            );
        }
        write_atomic(path, |file| {
            image
                .write()
                .non_parallel()
                .to_buffered(&mut *file)
                .map_err(|e| std::io::Error::other(format!("cannot encode the EXR: {e}")))?;
            file.flush()?;
            // The exr crate writes text attributes in hash-map order, which
            // differs from run to run; sorted, one image always writes the
            // same bytes (a corpus's shards and its whole render agree byte
            // for byte). Sorted in the file, so the encoded image is never
            // held in memory beside the film (`crate::budget`).
            sort_exr_header_in_place(file.get_mut())
        })
    }

    /// Writes an 8-bit RGB PNG: `floor(255 * clamp(v, 0, 1) + 0.5)`, or the
    /// sRGB transfer curve first when `srgb`.
    pub fn write_png(&self, path: &Path, srgb: bool) -> Result<()> {
        let bytes: Vec<u8> = self.rgb.iter().map(|&v| to_u8(v, srgb)).collect();
        let img = image::RgbImage::from_raw(self.width, self.height, bytes)
            .ok_or_else(|| Error::Internal("image buffer size mismatch".into()))?;
        write_atomic(path, |file| {
            img.write_to(file, image::ImageFormat::Png)
                .map_err(|e| std::io::Error::other(e.to_string()))
        })
    }

    /// The size of an EXR's first layer (the one phongref reads), from its
    /// header alone; refused when any layer (all are decoded) declares
    /// more than [`crate::scene::MAX_PIXELS`].
    pub fn exr_size(path: &Path) -> Result<(u32, u32)> {
        let meta = exr::meta::MetaData::read_from_file(path, false)
            .map_err(|e| Error::in_file(path, format!("cannot read the EXR: {e}")))?;
        let mut first = None;
        for header in &meta.headers {
            let size = header.layer_size;
            let wh = checked_size(path, size.width() as u64, size.height() as u64)?;
            first.get_or_insert(wh);
        }
        first.ok_or_else(|| Error::in_file(path, "the EXR has no layers"))
    }

    /// The size a PNG (or another format the reader knows) declares, from
    /// its header alone; refused beyond [`crate::scene::MAX_PIXELS`].
    pub fn png_size(path: &Path) -> Result<(u32, u32)> {
        let mut reader = image::ImageReader::open(path).map_err(|e| Error::io(path, e))?;
        // The header alone; the decoder's own limits apply to the decode.
        reader.no_limits();
        let (w, h) = reader
            .into_dimensions()
            .map_err(|e| Error::in_file(path, format!("cannot read the image: {e}")))?;
        checked_size(path, w.into(), h.into())
    }

    /// Reads an EXR written by phongref or any tool: R, G, B (missing ones
    /// read 0) and A (missing reads 1). Its declared size is checked first
    /// ([`Film::exr_size`]), so a huge one is refused before any pixel is
    /// allocated.
    pub fn read_exr(path: &Path) -> Result<Film> {
        use exr::prelude::*;
        Film::exr_size(path)?;
        let image = read_all_flat_layers_from_file(path)
            .map_err(|e| crate::error::Error::in_file(path, format!("cannot read the EXR: {e}")))?;
        let layer = image
            .layer_data
            .first()
            .ok_or_else(|| crate::error::Error::in_file(path, "the EXR has no layers"))?;
        let (w, h) = (layer.size.width(), layer.size.height());
        let mut film = Film::new(w as u32, h as u32);
        film.alpha.fill(1.0);
        let n = film.alpha.len();
        for ch in &layer.channel_data.list {
            let values = || ch.sample_data.values_as_f32();
            let a = &mut film.aovs;
            match ch.name.to_string().as_str() {
                "R" => fill(&mut film.rgb, 0, 3, values()),
                "G" => fill(&mut film.rgb, 1, 3, values()),
                "B" => fill(&mut film.rgb, 2, 3, values()),
                "A" => fill(&mut film.alpha, 0, 1, values()),
                "Z" => fill(a.depth.get_or_insert_with(|| vec![0.0; n]), 0, 1, values()),
                name @ ("N.X" | "N.Y" | "N.Z") => {
                    let c = usize::from(name.as_bytes()[2] - b'X');
                    fill(
                        a.normal.get_or_insert_with(|| vec![0.0; 3 * n]),
                        c,
                        3,
                        values(),
                    );
                }
                "prim.id" => a.prim = Some(ids(&ch.sample_data)),
                "prim.surface" => a.surface = Some(ids(&ch.sample_data)),
                _ => {}
            }
        }
        Ok(film)
    }

    /// Reads the text header attributes of an EXR.
    pub fn read_exr_attributes(path: &Path) -> Result<HashMap<String, String>> {
        let meta = exr::meta::MetaData::read_from_file(path, false)
            .map_err(|e| Error::in_file(path, format!("cannot read the EXR: {e}")))?;
        let mut out = HashMap::new();
        for header in &meta.headers {
            for (k, v) in header
                .shared_attributes
                .other
                .iter()
                .chain(header.own_attributes.other.iter())
            {
                if let exr::meta::attribute::AttributeValue::Text(t) = v {
                    out.insert(k.to_string(), t.to_string());
                }
            }
        }
        Ok(out)
    }

    /// Reads a PNG (any bit depth, grey or colour, alpha ignored) as
    /// value / max, decoding the sRGB curve when `srgb`. Coverage reads 1.
    /// Its declared size is checked first ([`Film::png_size`]).
    pub fn read_png(path: &Path, srgb: bool) -> Result<Film> {
        Film::png_size(path)?;
        let img = image::open(path)
            .map_err(|e| Error::in_file(path, format!("cannot read the image: {e}")))?;
        let rgb = img.to_rgb32f();
        let mut film = Film::new(rgb.width(), rgb.height());
        film.alpha.fill(1.0);
        for (dst, &v) in film.rgb.iter_mut().zip(rgb.as_raw()) {
            *dst = if srgb { srgb_decode(v) } else { v };
        }
        Ok(film)
    }
}

/// What an image could not hold as computed: the lighting equation's NaNs
/// (written as 0) and magnitudes beyond f32's range, infinities included
/// (written as `±f32::MAX`). Every value a renderer puts into a [`Film`]
/// passes through its store, so these counts are the honest record
/// of what the written image hides; a correct render has `nan_values == 0`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Repairs {
    /// Channel values that were NaN.
    pub nan_values: u64,
    /// Channel values that were infinite or beyond `±f32::MAX`.
    pub saturated_values: u64,
    /// The first pixel (row-major from the top-left) that held a NaN, as
    /// `(x, y)`.
    pub first_nan: Option<(u32, u32)>,
}

impl Repairs {
    /// The image value for `v`, computed at pixel `(x, y)`: NaN becomes 0
    /// and anything beyond f32's range `±f32::MAX`, each counted.
    #[inline]
    pub(crate) fn store(&mut self, v: f64, (x, y): (u32, u32)) -> f32 {
        // Under the fuzzer a NaN is a finding to stop at, not to count.
        #[cfg(fuzzing)]
        assert!(!v.is_nan(), "a NaN pixel value at ({x}, {y})");
        if v.is_nan() {
            self.nan_values += 1;
            self.note_nan((x, y));
            0.0
        } else if v.abs() > f32::MAX as f64 {
            self.saturated_values += 1;
            v.clamp(-f32::MAX as f64, f32::MAX as f64) as f32
        } else {
            v as f32
        }
    }

    /// [`Repairs::store`] for the three channels of a colour.
    #[inline]
    pub(crate) fn store_rgb(&mut self, c: [f64; 3], at: (u32, u32)) -> [f32; 3] {
        c.map(|v| self.store(v, at))
    }

    /// Adds `other`'s counts; the first NaN is the earlier of the two, so
    /// the result does not depend on the order parts are merged.
    pub(crate) fn merge(&mut self, other: &Repairs) {
        self.nan_values += other.nan_values;
        self.saturated_values += other.saturated_values;
        if let Some(at) = other.first_nan {
            self.note_nan(at);
        }
    }

    /// Keeps `(x, y)` as the first NaN if it comes before the one kept.
    fn note_nan(&mut self, (x, y): (u32, u32)) {
        if self.first_nan.is_none_or(|(fx, fy)| (y, x) < (fy, fx)) {
            self.first_nan = Some((x, y));
        }
    }

    /// A warning for stderr when NaN was found, naming the count and the
    /// first pixel.
    pub fn warning(&self) -> Option<String> {
        let (x, y) = self.first_nan?;
        Some(format!(
            "the lighting equation produced {} NaN channel value{} (written as 0), \
             the first at pixel ({x}, {y})",
            self.nan_values,
            if self.nan_values == 1 { "" } else { "s" }
        ))
    }
}

/// `(w, h)` if an image of that size may be read: at least one pixel, at
/// most [`crate::scene::MAX_PIXELS`].
fn checked_size(path: &Path, w: u64, h: u64) -> Result<(u32, u32)> {
    let max = crate::scene::MAX_PIXELS;
    if w == 0 || h == 0 {
        return Err(Error::in_file(path, "the image has no pixels"));
    }
    if w.saturating_mul(h) > max {
        return Err(Error::in_file(
            path,
            format!("the image declares {w} x {h} pixels, more than the {max} phongref reads"),
        ));
    }
    Ok((w as u32, h as u32))
}

/// Sorts the attributes of the EXR header at the start of `bytes` by name,
/// in place; `None` (and `bytes` untouched) for a multi-part file or a
/// header that does not end within `bytes`.
fn sorted_exr_attributes(bytes: &mut [u8]) -> Option<()> {
    const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];
    const MULTIPART: u8 = 0x10; // bit 12 of the version field
    if bytes.get(..4)? != MAGIC || bytes.get(5)? & MULTIPART != 0 {
        return None;
    }
    let zero_after = |at: usize| {
        bytes
            .get(at..)?
            .iter()
            .position(|&b| b == 0)
            .map(|p| at + p)
    };
    let (start, mut at) = (8, 8);
    let mut records = Vec::new();
    loop {
        let name_end = zero_after(at)?;
        if name_end == at {
            break;
        }
        let size_at = zero_after(name_end + 1)? + 1;
        let size = i32::from_le_bytes(bytes.get(size_at..size_at + 4)?.try_into().ok()?);
        let end = size_at + 4 + usize::try_from(size).ok()?;
        if end > bytes.len() {
            return None;
        }
        records.push((bytes[at..name_end].to_vec(), at..end));
        at = end;
    }
    records.sort_by(|a, b| a.0.cmp(&b.0));
    let sorted: Vec<u8> = records
        .iter()
        .flat_map(|(_, r)| bytes[r.clone()].to_vec())
        .collect();
    bytes[start..at].copy_from_slice(&sorted);
    Some(())
}

/// Sorts the attributes of the EXR header at the start of `file`
/// ([`sorted_exr_attributes`]) where it lies: a sorted header has the
/// same length, so the offsets after it stay true. Reads a growing prefix
/// until the header ends within it.
fn sort_exr_header_in_place(file: &mut Abandonable) -> std::io::Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let mut want = 4096u64;
    loop {
        let mut head = Vec::new();
        file.seek(SeekFrom::Start(0))?;
        (&mut *file).take(want).read_to_end(&mut head)?;
        if sorted_exr_attributes(&mut head).is_some() {
            file.seek(SeekFrom::Start(0))?;
            file.write_all(&head)?;
            return file.flush();
        }
        if (head.len() as u64) < want {
            return Err(std::io::Error::other(
                "the EXR encoder wrote a header phongref cannot read",
            ));
        }
        want *= 2;
    }
}

/// Writes `values` into every `stride`-th element of `dst` from `first`.
fn fill(dst: &mut [f32], first: usize, stride: usize, values: impl Iterator<Item = f32>) {
    for (d, v) in dst.iter_mut().skip(first).step_by(stride).zip(values) {
        *d = v;
    }
}

/// An id channel: exact when stored as u32, else rounded from floats.
fn ids(samples: &exr::prelude::FlatSamples) -> Vec<u32> {
    match samples {
        exr::prelude::FlatSamples::U32(v) => v.clone(),
        other => other.values_as_f32().map(|v| v as u32).collect(),
    }
}

/// The PNG encoding of one channel value.
pub fn to_u8(v: f32, srgb: bool) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    let v = if srgb { srgb_encode(v) } else { v };
    (255.0 * v + 0.5).floor() as u8
}

/// The sRGB transfer curve (IEC 61966-2-1), linear to encoded.
pub fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB curve, encoded to linear.
pub fn srgb_decode(v: f32) -> f32 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Checks that `path` can be an output: not a directory, and its folder
/// exists or can be created.
pub fn check_output(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::Usage(format!(
            "{}: is a directory, not an output file",
            path.display()
        )));
    }
    Ok(())
}

/// The identity of an existing file, links followed: its device and
/// inode (elsewhere than Unix, its canonical path). Two paths name one
/// file exactly when their identities are equal, whatever their spelling:
/// symbolic links, hard links, `a/../b` and `b` alike.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FileId(#[cfg(unix)] (u64, u64), #[cfg(not(unix))] PathBuf);

impl FileId {
    /// The identity of `path`, `None` if it does not exist (or cannot be
    /// looked at).
    pub fn of(path: &Path) -> Option<FileId> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let m = std::fs::metadata(path).ok()?;
            Some(FileId((m.dev(), m.ino())))
        }
        #[cfg(not(unix))]
        {
            path.canonicalize().ok().map(FileId)
        }
    }
}

/// A command's inputs by [`FileId`]: the one check that an output (or an
/// output folder) is none of them. Built once, it answers in constant time
/// per output, so a folder comparison of thousands of images looks each
/// file up once.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    by_id: std::collections::HashMap<FileId, PathBuf>,
}

impl Inputs {
    /// The inputs among `paths` that exist (a missing one cannot be
    /// overwritten); of several names of one file the first is kept.
    pub fn new<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Inputs {
        let mut by_id = std::collections::HashMap::new();
        for path in paths {
            if let Some(id) = FileId::of(path) {
                by_id.entry(id).or_insert_with(|| path.to_path_buf());
            }
        }
        Inputs { by_id }
    }

    /// The input that `path` is (the same file, through any link), if any.
    pub fn find(&self, path: &Path) -> Option<&Path> {
        self.by_id.get(&FileId::of(path)?).map(PathBuf::as_path)
    }

    /// Refuses `output` if it is one of the inputs.
    pub fn check(&self, output: &Path) -> Result<()> {
        match self.find(output) {
            Some(input) => Err(Error::Usage(format!(
                "{}: the output would overwrite the input {}",
                output.display(),
                input.display()
            ))),
            None => Ok(()),
        }
    }
}

/// Refuses an output that is one of `inputs`: the same file by device and
/// inode ([`FileId`]), so a symbolic link or a hard link to an input is
/// refused as the input itself is (names are not compared: `a/../b` and
/// `b` are one file, and two names of one inode are too). An output that
/// does not exist yet is no input. Every command that writes files calls
/// this (or [`Inputs::check`]) before it writes, with everything it reads.
pub fn not_an_input<'a>(output: &Path, inputs: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    Inputs::new(inputs).check(output)
}

/// A file that refuses further writes once the process was asked to
/// terminate ([`crate::os::termination_requested`]): a write under way
/// gives up within one buffer's worth of bytes.
pub(crate) struct Abandonable<'f>(&'f mut std::fs::File);

impl std::io::Seek for Abandonable<'_> {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        self.0.seek(to)
    }
}

impl std::io::Read for Abandonable<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0.read(buf)
    }
}

impl std::io::Write for Abandonable<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if crate::os::termination_requested() {
            // Not `Interrupted`: `write_all` would retry that.
            return Err(std::io::Error::other("cancelled by a termination signal"));
        }
        self.0.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

/// Test hook: `PHONGREF_TEST_PAUSE_BEFORE_RENAME_MS` holds every finished
/// write that long before its rename (waking early on a termination
/// signal), so that tests can signal a process while it writes.
fn test_pause() {
    let Some(ms) = std::env::var("PHONGREF_TEST_PAUSE_BEFORE_RENAME_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    else {
        return;
    };
    let until = std::time::Instant::now() + std::time::Duration::from_millis(ms);
    while std::time::Instant::now() < until && !crate::os::termination_requested() {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Writes through `write` to a temporary file next to `path`, then renames it
/// over `path`. On any error the temporary file is removed and `path` is
/// untouched; likewise when the process receives a termination signal it
/// watches ([`crate::os::cancel_on_termination`]) before the rename, which
/// gives [`Error::Cancelled`].
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<Abandonable>) -> std::io::Result<()>,
) -> Result<()> {
    check_output(path)?;
    let dir: PathBuf = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".phongref-")
        .tempfile_in(&dir)
        .map_err(|e| Error::io(path, e))?;
    let cancelled = || crate::os::termination_requested();
    {
        let mut buf = std::io::BufWriter::new(Abandonable(tmp.as_file_mut()));
        let written = write(&mut buf).and_then(|()| buf.flush());
        if cancelled() {
            return Err(Error::Cancelled);
        }
        written.map_err(|e| Error::io(path, e))?;
    }
    test_pause();
    if cancelled() {
        return Err(Error::Cancelled);
    }
    // Temporary files are created private (0600); outputs are ordinary files.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let perms = std::fs::Permissions::from_mode(0o644);
        std::fs::set_permissions(tmp.path(), perms).map_err(|e| Error::io(path, e))?;
    }
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn inputs_are_told_by_identity_not_by_name() {
        let d = tempfile::tempdir().unwrap();
        let p = |n: &str| d.path().join(n);
        std::fs::write(p("a"), "a").unwrap();
        std::fs::write(p("b"), "a").unwrap();
        std::fs::hard_link(p("a"), p("hard")).unwrap();
        std::os::unix::fs::symlink(p("a"), p("soft")).unwrap();
        std::fs::create_dir(p("sub")).unwrap();
        let inputs = Inputs::new([p("a").as_path(), p("missing").as_path()]);
        for same in ["a", "hard", "soft", "sub/../a"] {
            assert_eq!(inputs.find(&p(same)), Some(p("a").as_path()), "{same}");
            let err = inputs.check(&p(same)).unwrap_err().to_string();
            assert!(
                err.ends_with(&format!(
                    "the output would overwrite the input {}",
                    p("a").display()
                )),
                "{err}"
            );
        }
        // A copy is another file; a file that does not exist is no input.
        for other in ["b", "missing", "sub"] {
            assert!(inputs.check(&p(other)).is_ok(), "{other}");
        }
        assert_eq!(FileId::of(&p("hard")), FileId::of(&p("soft")));
        assert_ne!(FileId::of(&p("a")), FileId::of(&p("b")));
        assert!(not_an_input(&p("soft"), [p("hard").as_path()]).is_err());
    }

    #[test]
    fn an_exr_is_the_same_bytes_every_time_it_is_written() {
        let mut film = Film::new(3, 2);
        film.set(1, 1, [0.25, 0.5, 2.0], 1.0);
        let attributes: Vec<(String, String)> = (0..6)
            .map(|i| (format!("phongref:key{}", 5 - i), format!("value {i}")))
            .collect();
        let d = tempfile::tempdir().unwrap();
        let first = d.path().join("first.exr");
        film.write_exr(&first, &attributes).unwrap();
        // Six attributes in hash-map order would come out in one of 720
        // orders; every write must give the first one's bytes.
        for k in 0..8 {
            let again = d.path().join(format!("{k}.exr"));
            film.write_exr(&again, &attributes).unwrap();
            assert_eq!(
                std::fs::read(&again).unwrap(),
                std::fs::read(&first).unwrap()
            );
        }
        assert_eq!(Film::read_exr(&first).unwrap().rgb, film.rgb);
        let read = Film::read_exr_attributes(&first).unwrap();
        for (k, v) in &attributes {
            assert_eq!(read.get(k), Some(v));
        }
        // A header longer than the first prefix read back (4096 bytes).
        let long = vec![("phongref:options".to_string(), "x".repeat(20_000))];
        let big = d.path().join("big.exr");
        film.write_exr(&big, &long).unwrap();
        assert_eq!(
            Film::read_exr_attributes(&big).unwrap()["phongref:options"],
            long[0].1
        );
        assert_eq!(Film::read_exr(&big).unwrap().rgb, film.rgb);
        let mut not_exr = *b"not an EXR header";
        assert_eq!(sorted_exr_attributes(&mut not_exr), None);
        assert_eq!(&not_exr, b"not an EXR header");
    }
}
