//! Wavefront OBJ + MTL meshes through tobj, with the contract's rules for
//! triangulation, materials and normals.

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};
use crate::lighting::Material;
use crate::real::V3;

/// Marks a face with no material: the scene's OpenGL default applies.
pub const NO_MATERIAL: u32 = u32::MAX;

/// A triangle mesh in object space.
#[derive(Clone, Debug, Default)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Normals (not necessarily unit), indexed by `normal_indices`.
    pub normals: Vec<DVec3>,
    /// Position indices, three per triangle.
    pub indices: Vec<[u32; 3]>,
    /// Normal indices, three per triangle.
    pub normal_indices: Vec<[u32; 3]>,
    /// Scene material index per triangle, or [`NO_MATERIAL`].
    pub materials: Vec<u32>,
}

impl TriMesh {
    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.indices.len()
    }
    /// True if the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
    /// Appends `other`, offsetting its indices.
    fn append(&mut self, other: TriMesh) {
        let p0 = self.positions.len() as u32;
        let n0 = self.normals.len() as u32;
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.indices
            .extend(other.indices.iter().map(|t| t.map(|i| i + p0)));
        self.normal_indices
            .extend(other.normal_indices.iter().map(|t| t.map(|i| i + n0)));
        self.materials.extend(other.materials);
    }
}

/// What a light scan of the OBJ text finds before tobj parses it (tobj
/// neither reports lines nor says whether a corner lacked its `vn`).
struct Scan {
    all_corners_have_normals: bool,
    has_faces: bool,
}

fn scan(path: &Path, text: &str) -> Result<Scan> {
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    let mut faces = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => v += 1,
            Some("vt") => vt += 1,
            Some("vn") => vn += 1,
            Some("f") => faces.push((n + 1, line, [v, vt, vn])),
            _ => {}
        }
    }
    let mut all = !faces.is_empty();
    // Negative indices count back from the vertices defined so far;
    // positive ones may name any vertex of the file. Texture coordinates
    // are not used, but tobj resolves them: unchecked, a bad one overflows
    // its index arithmetic.
    for &(n, line, here) in &faces {
        let corners: Vec<&str> = line.split_whitespace().skip(1).collect();
        if corners.len() < 3 {
            return Err(Error::at_line(path, n, "a face needs at least 3 vertices"));
        }
        for corner in corners {
            if corner.split('/').count() > 3 {
                return Err(Error::at_line(
                    path,
                    n,
                    format!("face corner `{corner}` has more than 3 indices"),
                ));
            }
            let mut parts = corner.split('/');
            let vi = parse_index(path, n, parts.next(), (v, here[0]), "vertex")?;
            if vi.is_none() {
                return Err(Error::at_line(
                    path,
                    n,
                    format!("face corner `{corner}` has no vertex index"),
                ));
            }
            parse_index(path, n, parts.next(), (vt, here[1]), "texture coordinate")?;
            let ni = parse_index(path, n, parts.next(), (vn, here[2]), "normal")?;
            all &= ni.is_some();
        }
    }
    Ok(Scan {
        all_corners_have_normals: all,
        has_faces: !faces.is_empty(),
    })
}

fn plural(what: &str) -> String {
    match what {
        "vertex" => "vertices".to_string(),
        w => format!("{w}s"),
    }
}

/// Checks a 1-based (or negative, relative) OBJ index against `count`.
fn parse_index(
    path: &Path,
    line: usize,
    s: Option<&str>,
    counts: (i64, i64),
    what: &str,
) -> Result<Option<i64>> {
    let (count, so_far) = counts;
    let Some(s) = s.filter(|s| !s.is_empty()) else {
        return Ok(None);
    };
    let i: i64 = s
        .parse()
        .map_err(|_| Error::at_line(path, line, format!("`{s}` is not a {what} index")))?;
    let resolved = if i < 0 { so_far + i + 1 } else { i };
    if i == 0 || resolved < 1 || resolved > count {
        return Err(Error::at_line(
            path,
            line,
            format!(
                "{what} index {i} is out of range (the file has {count} {})",
                plural(what)
            ),
        ));
    }
    Ok(Some(resolved))
}

/// Loads an OBJ file; its MTL materials are appended to `materials` and
/// `names`, and the mesh's faces refer to them. Every MTL file the OBJ
/// names is appended to `mtl_files`, read or not (a missing one is not an
/// error, but creating it would change the render).
pub(super) fn load(
    path: &Path,
    materials: &mut Vec<Material<f64>>,
    names: &mut Vec<String>,
    mtl_files: &mut Vec<PathBuf>,
) -> Result<TriMesh> {
    let bytes = super::read_regular(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::in_file(path, "the OBJ file is not valid UTF-8"))?;
    let scan = scan(path, &text)?;
    if !scan.has_faces {
        return Err(Error::in_file(path, "the OBJ file has no faces"));
    }
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // The MTL goes through `mtl_text` first; its first error is kept here
    // (tobj would only say that some MTL failed).
    let mtl_error = std::cell::RefCell::new(None);
    let named = std::cell::RefCell::new(Vec::new());
    let dir = path.parent().unwrap_or(Path::new(""));
    let loaded = tobj::load_obj_buf(&mut without_lines(&text).as_bytes(), &options, |lib| {
        let lib = dir.join(lib);
        named.borrow_mut().push(lib.clone());
        match mtl_text(&lib) {
            Ok(Some(text)) => tobj::load_mtl_buf(&mut text.as_bytes()),
            Ok(None) => Err(tobj::LoadError::OpenFileFailed),
            Err(e) => {
                mtl_error.borrow_mut().get_or_insert(e);
                Err(tobj::LoadError::MaterialParseError)
            }
        }
    });
    mtl_files.extend(named.into_inner());
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let (models, mtl) =
        loaded.map_err(|e| Error::in_file(path, format!("cannot load the OBJ: {e}")))?;
    // A missing or unreadable MTL is not fatal: its faces get the default
    // material, as faces with no `usemtl` do.
    let mtl = mtl.unwrap_or_default();
    let first = materials.len() as u32;
    for m in &mtl {
        materials.push(mtl_material(m));
        names.push(m.name.clone());
    }
    let mut mesh = TriMesh::default();
    for model in models {
        let material = model
            .mesh
            .material_id
            .filter(|&id| id < mtl.len())
            .map_or(NO_MATERIAL, |id| first + id as u32);
        mesh.append(model_mesh(
            path,
            &model.mesh,
            material,
            scan.all_corners_have_normals,
        )?);
    }
    Ok(mesh)
}

/// An OBJ file's triangles alone, what `bvh-bench` traces: loaded by
/// [`load`], so through every check a scene's mesh passes (a regular UTF-8
/// file, the line scan of face indices, the MTL's lines, finite vertices,
/// at least one face), and refused, as a scene refuses an object, when a
/// vertex lies beyond the scene format's coordinate bound. The MTL's
/// materials are checked and dropped.
pub(crate) fn load_mesh(path: &Path) -> Result<TriMesh> {
    let mesh = load(path, &mut Vec::new(), &mut Vec::new(), &mut Vec::new())?;
    let limit = super::validate::MAX_COORDINATE;
    let reach = mesh
        .positions
        .iter()
        .fold(0.0f64, |m, p| m.max(p.abs().max_element()));
    if reach > limit {
        return Err(Error::in_file(
            path,
            format!("a vertex reaches {reach:.3e} from the origin; geometry must lie within +-{limit:e}"),
        ));
    }
    Ok(mesh)
}

/// The OBJ with its polyline (`l`) statements blanked: lines are not
/// surfaces, and tobj would turn one of three or more points into a face.
fn without_lines(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        if line.split_whitespace().next() != Some("l") {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

/// The MTL file `path` reduced to what phongref reads (`newmtl`, `Ka`,
/// `Kd`, `Ks`, `Ke`, `Ns`; other statements become blank lines), checked
/// line by line, with a one-number colour `Kd r` expanded to `Kd r r r` as
/// the MTL format defines. `None` if it cannot be read: not fatal. tobj
/// itself panics on a colour of fewer than three numbers.
fn mtl_text(path: &Path) -> Result<Option<String>> {
    let Ok(bytes) = super::read_regular(path) else {
        return Ok(None);
    };
    let Ok(text) = String::from_utf8(bytes) else {
        return Err(Error::in_file(path, "the MTL file is not valid UTF-8"));
    };
    let mut out = String::with_capacity(text.len());
    let mut material = "";
    for (n, line) in text.lines().enumerate() {
        let err = |m: String| Error::at_line(path, n + 1, m);
        let words: Vec<&str> = line.split_whitespace().collect();
        // The words after the key, if all are numbers.
        let numbers: Option<Vec<f64>> = words.iter().skip(1).map(|w| w.parse().ok()).collect();
        // Ranges are checked here, where the line is known; tobj reads the
        // same text.
        let in_range = |k: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
                Ok(())
            } else {
                let m = format!("MTL material `{material}`: `{k}` must be finite and >= 0");
                Err(err(m))
            }
        };
        match (words.first().copied(), numbers.as_deref()) {
            (Some("newmtl"), _) if words.len() == 1 => {
                return Err(err("`newmtl` needs a material name".into()))
            }
            (Some("newmtl"), _) => {
                material = line.trim()["newmtl".len()..].trim();
                out.push_str(line.trim());
            }
            (Some(k @ ("Ka" | "Kd" | "Ks" | "Ke")), Some(v @ ([_] | [_, _, _]))) => {
                in_range(k, v)?;
                // `Kd r` is `Kd r r r`, tobj's text written out.
                match v {
                    [_] => out.push_str(&format!("{k} {0} {0} {0}", words[1])),
                    _ => out.push_str(line.trim()),
                }
            }
            (Some(k @ ("Ka" | "Kd" | "Ks" | "Ke")), _) => {
                return Err(err(format!("`{k}` needs 1 or 3 numbers")))
            }
            (Some("Ns"), Some(v @ [_])) => {
                in_range("Ns", v)?;
                out.push_str(line.trim());
            }
            (Some("Ns"), _) => return Err(err("`Ns` needs one number".into())),
            _ => {}
        }
        out.push('\n');
    }
    Ok(Some(out))
}

/// The material tobj read from the text [`mtl_text`] checked (every value
/// finite and >= 0); an absent colour or `Ns` is 0.
fn mtl_material(m: &tobj::Material) -> Material<f64> {
    let get = |c: Option<[f64; 3]>| V3::of(c.unwrap_or([0.0; 3]));
    Material {
        ka: get(m.ambient),
        kd: get(m.diffuse),
        ks: get(m.specular),
        shininess: m.shininess.unwrap_or(0.0),
        emission: get(m.emissive),
    }
}

fn triples(v: &[f64]) -> Vec<DVec3> {
    v.chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect()
}

fn model_mesh(path: &Path, m: &tobj::Mesh, material: u32, use_vn: bool) -> Result<TriMesh> {
    let positions = triples(&m.positions);
    if !positions.iter().all(|p| p.is_finite()) {
        return Err(Error::in_file(
            path,
            "a vertex position is not finite (nan or inf)",
        ));
    }
    let indices: Vec<[u32; 3]> = m
        .indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let (normals, normal_indices) = if use_vn && m.normal_indices.len() == m.indices.len() {
        let normals = triples(&m.normals);
        if !normals.iter().all(|n| n.is_finite()) {
            return Err(Error::in_file(
                path,
                "a vertex normal is not finite (nan or inf)",
            ));
        }
        let ni = m
            .normal_indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        (normals, ni)
    } else {
        (area_weighted_normals(&positions, &indices), indices.clone())
    };
    let count = indices.len();
    Ok(TriMesh {
        positions,
        normals,
        indices,
        normal_indices,
        materials: vec![material; count],
    })
}

/// Per vertex index, the sum of `(v1 - v0) x (v2 - v0)` over the triangles
/// that use it: area-weighted, not normalised, no welding.
pub fn area_weighted_normals(positions: &[DVec3], indices: &[[u32; 3]]) -> Vec<DVec3> {
    let mut normals = vec![DVec3::ZERO; positions.len()];
    for t in indices {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals
}
