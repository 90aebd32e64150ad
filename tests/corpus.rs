//! Whole corpora (docs/corpus.md): a generated corpus of 30 small scenes
//! rendered into a folder with its manifest, re-rendered incrementally,
//! rendered in 3 shards and merged, and compared folder against folder
//! with JUnit output.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{
    json_object, material, mesh, phongref_in, point, sphere, stderr, stdout, two_tone_obj,
    SceneText,
};
use phongref::film::Film;
use serde_json::Value;
use sha2::{Digest, Sha256};

/// Scenes in the generated corpus.
const SCENES: usize = 30;
/// The scenes that read the mesh (and its MTL).
const MESH_SCENES: [&str; 4] = ["m/s24.toml", "m/s25.toml", "m/s26.toml", "m/s27.toml"];
/// What varies from run to run in a manifest's statistics.
const TIMING: [&str; 4] = ["load_s", "build_s", "render_s", "mrays"];

/// A small scene, different for every `i`: 8 x 6 pixels.
fn sphere_scene(i: usize) -> String {
    let t = i as f64;
    SceneText::new()
        .camera([0.0, 0.0, 4.0], [0.0; 3], 40.0, 8, 6)
        .render("ambient = [0.1, 0.1, 0.1]")
        .light(point([2.0, 2.0, 3.0]))
        .material(material("m").kd([0.2 + 0.02 * t, 0.5, 0.3]).ks([0.4; 3]))
        .object(
            sphere()
                .center([0.1 * (t % 5.0) - 0.2, 0.0, 0.0])
                .radius(0.8)
                .material("m"),
        )
        .build()
}

/// A scene of the shared two-tone cube, turned by `i`.
fn mesh_scene(i: usize) -> String {
    SceneText::new()
        .camera([0.0, 0.5, 3.0], [0.0; 3], 45.0, 8, 6)
        .light(point([2.0, 3.0, 3.0]))
        .object(mesh("../meshes/two_tone.obj").rotate([10.0 * i as f64, 30.0, 0.0]))
        .build()
}

/// `corpus/` in `root`: 24 sphere scenes in `a/`, `b/` and `b/deep/`, 4
/// mesh scenes in `m/` sharing `meshes/two_tone.obj` and its MTL, one JSON
/// scene and one at the top; plus files that are not scenes.
fn write_corpus(root: &Path) -> Vec<String> {
    let mut names = Vec::new();
    let put = |rel: &str, text: &str| {
        let p = root.join("corpus").join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    for i in 0..24 {
        let dir = ["a", "b", "b/deep"][i / 8];
        let name = format!("{dir}/s{i:02}.toml");
        put(&name, &sphere_scene(i));
        names.push(name);
    }
    for (k, name) in MESH_SCENES.iter().enumerate() {
        put(name, &mesh_scene(k));
        names.push(name.to_string());
    }
    let (obj, mtl) = two_tone_obj();
    put("meshes/two_tone.obj", &obj);
    put("meshes/two_tone.mtl", &mtl);
    put("j/s28.json", JSON_SCENE);
    names.push("j/s28.json".into());
    put("top.toml", &sphere_scene(29));
    names.push("top.toml".into());
    put("notes.txt", "not a scene");
    put(".hidden/h.toml", "not searched");
    names.sort();
    assert_eq!(names.len(), SCENES);
    names
}

const JSON_SCENE: &str = r#"{
  "camera": {"eye": [0, 0, 4], "look_at": [0, 0, 0], "up": [0, 1, 0],
             "fov_y": 40, "width": 8, "height": 6, "near": 0.1, "far": 100},
  "light": [{"kind": "point", "position": [1, 2, 3]}],
  "object": [{"shape": "sphere", "radius": 0.7}]
}"#;

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Runs phongref in `root`; its exit code, the JSON it printed (if any)
/// and stderr.
fn run(root: &Path, args: &[&str]) -> (i32, Value, String) {
    let out = phongref_in(root, args);
    let json = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), json, stderr(&out))
}

/// A corpus render that must succeed; its summary.
fn render(root: &Path, out_dir: &str, extra: &[&str]) -> Value {
    let mut args = vec!["render", "corpus", "--out-dir", out_dir, "--json"];
    args.extend(extra);
    let (code, json, err) = run(root, &args);
    assert_eq!(code, 0, "{err}");
    json
}

fn names(summary: &Value, key: &str) -> Vec<String> {
    summary[key]
        .as_array()
        .unwrap_or_else(|| panic!("no {key} in {summary}"))
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A manifest without the statistics that vary from run to run.
fn without_timing(mut manifest: Value) -> Value {
    for scene in manifest["scenes"].as_array_mut().unwrap() {
        let stats = scene["stats"].as_object_mut().expect("stats of a render");
        for key in TIMING {
            assert!(stats.remove(key).is_some(), "no {key}");
        }
    }
    manifest
}

/// Every file under `dir`, relative, with its bytes.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn a_corpus_renders_into_a_folder_with_its_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let expected = write_corpus(root);
    let (code, summary, err) = run(
        root,
        &["render", "corpus", "--out-dir", "out", "--pngs", "--json"],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(names(&summary, "rendered"), expected);
    assert_eq!(summary["scenes"], SCENES);
    assert_eq!(summary["manifest"], "out/manifest.json");
    // Without a terminal, a progress line a scene on stderr.
    for (k, name) in expected.iter().enumerate() {
        let line = format!("phongref: [{}/{SCENES}] {name}: rendered in ", k + 1);
        assert!(err.contains(&line), "no `{line}` in\n{err}");
    }
    let manifest = read_json(&root.join("out/manifest.json"));
    assert_eq!(manifest["manifest_version"], 1);
    assert_eq!(manifest["phongref"]["version"], env!("CARGO_PKG_VERSION"));
    assert!(manifest.get("shard").is_none());
    assert_eq!(manifest["settings"]["pngs"], true);
    assert_eq!(manifest["settings"]["precision"], "f64");
    let scenes = manifest["scenes"].as_array().unwrap();
    assert_eq!(scenes.len(), SCENES);
    for (entry, name) in scenes.iter().zip(&expected) {
        assert_eq!(entry["name"], name.as_str());
        assert_eq!(entry["scene"], format!("corpus/{name}"));
        assert_eq!(entry["error"], Value::Null);
        // The outputs at the scene's relative path, with their hashes.
        let stem = name.rsplit_once('.').unwrap().0;
        let outputs = entry["outputs"].as_array().unwrap();
        assert_eq!(outputs.len(), 2);
        for (out, ext) in outputs.iter().zip(["exr", "png"]) {
            let rel = format!("{stem}.{ext}");
            let path = root.join("out").join(&rel);
            assert_eq!(out["file"], rel.as_str());
            assert_eq!(out["sha256"], sha256(&path));
            assert_eq!(out["bytes"], std::fs::metadata(&path).unwrap().len());
        }
        // The statistics of `render --json`: 48 camera rays.
        assert_eq!(entry["stats"]["primary_rays"], 48);
        assert_eq!(entry["stats"]["nan_values"], 0);
        // The scene's hash, then its mesh and MTL.
        let inputs = entry["inputs"].as_array().unwrap();
        assert_eq!(inputs[0]["file"], format!("corpus/{name}"));
        assert_eq!(inputs[0]["sha256"], sha256(&root.join("corpus").join(name)));
        if MESH_SCENES.contains(&name.as_str()) {
            assert_eq!(inputs.len(), 3, "{entry}");
            for (input, file) in inputs[1..].iter().zip(["two_tone.obj", "two_tone.mtl"]) {
                let path = format!("corpus/m/../meshes/{file}");
                assert_eq!(input["file"], path.as_str());
                assert_eq!(input["sha256"], sha256(&root.join(&path)));
            }
        } else {
            assert_eq!(inputs.len(), 1, "{entry}");
        }
    }
    // A corpus's EXR is the one `render SCENE -o` writes, header and all.
    for name in ["b/deep/s17.toml", "m/s25.toml", "j/s28.json"] {
        let stem = name.rsplit_once('.').unwrap().0;
        let scene = format!("corpus/{name}");
        let single = phongref_in(root, &["render", &scene, "-o", "single.exr"]);
        assert!(single.status.success(), "{}", stderr(&single));
        assert_eq!(
            std::fs::read(root.join("single.exr")).unwrap(),
            std::fs::read(root.join(format!("out/{stem}.exr"))).unwrap(),
            "{name}"
        );
    }
    let text = phongref_in(root, &["render", "corpus", "--out-dir", "out", "--pngs"]);
    assert_eq!(
        stdout(&text),
        "30 scenes: 0 rendered, 30 skipped (unchanged), 0 failed; manifest out/manifest.json\n"
    );
}

#[test]
fn unchanged_scenes_are_skipped_and_changes_re_render() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let all = write_corpus(root);
    let manifest_path = root.join("out/manifest.json");
    assert_eq!(names(&render(root, "out", &[]), "rendered"), all);
    let first = std::fs::read(&manifest_path).unwrap();
    let outputs = files(&root.join("out"));

    // Nothing changed: nothing rendered, the manifest and images as they were.
    let again = render(root, "out", &[]);
    assert_eq!(names(&again, "rendered"), Vec::<String>::new());
    assert_eq!(names(&again, "skipped"), all);
    assert_eq!(std::fs::read(&manifest_path).unwrap(), first);
    assert_eq!(files(&root.join("out")), outputs);

    // One scene edited: that one only.
    std::fs::write(root.join("corpus/b/s09.toml"), sphere_scene(99)).unwrap();
    let edited = render(root, "out", &[]);
    assert_eq!(names(&edited, "rendered"), ["b/s09.toml"]);
    assert_eq!(names(&edited, "skipped").len(), SCENES - 1);
    let manifest = read_json(&manifest_path);
    let entry = &manifest["scenes"][all.iter().position(|n| n == "b/s09.toml").unwrap()];
    assert_eq!(
        entry["inputs"][0]["sha256"],
        sha256(&root.join("corpus/b/s09.toml"))
    );
    assert_ne!(
        std::fs::read(root.join("out/b/s09.exr")).unwrap(),
        outputs[Path::new("b/s09.exr")]
    );

    // The MTL the mesh scenes read: exactly those.
    let (_, mtl) = two_tone_obj();
    std::fs::write(
        root.join("corpus/meshes/two_tone.mtl"),
        mtl.replace("Kd 0.8 0.1 0.1", "Kd 0.1 0.8 0.1"),
    )
    .unwrap();
    assert_eq!(names(&render(root, "out", &[]), "rendered"), MESH_SCENES);

    // An output removed: its scene.
    std::fs::remove_file(root.join("out/a/s03.exr")).unwrap();
    assert_eq!(names(&render(root, "out", &[]), "rendered"), ["a/s03.toml"]);

    // Other settings, --force, another build: everything.
    assert_eq!(
        names(&render(root, "out", &["--no-shadows"]), "rendered"),
        all
    );
    assert_eq!(
        names(&render(root, "out", &["--no-shadows"]), "rendered").len(),
        0
    );
    assert_eq!(
        names(
            &render(root, "out", &["--no-shadows", "--force"]),
            "rendered"
        ),
        all
    );
    let mut other_build = read_json(&manifest_path);
    other_build["phongref"]["build"] = "git:0000000000000000000000000000000000000000".into();
    std::fs::write(&manifest_path, other_build.to_string()).unwrap();
    assert_eq!(
        names(&render(root, "out", &["--no-shadows"]), "rendered"),
        all
    );
}

#[test]
fn three_shards_merge_into_the_unsharded_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let all = write_corpus(root);
    render(root, "whole", &["--pngs"]);
    for k in 0..3 {
        let shard = format!("{k}/3");
        let summary = render(root, "parts", &["--pngs", "--shard", &shard]);
        // Scene i of the sorted list belongs to shard i mod 3.
        let mine: Vec<String> = all
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 3 == k)
            .map(|(_, n)| n.clone())
            .collect();
        assert_eq!(names(&summary, "rendered"), mine, "shard {shard}");
        assert_eq!(summary["manifest"], format!("parts/manifest.{k}-of-3.json"));
        let m = read_json(&root.join(format!("parts/manifest.{k}-of-3.json")));
        assert_eq!(m["shard"], serde_json::json!({ "index": k, "count": 3 }));
    }
    let merge = |inputs: &[&str]| {
        let mut args = vec!["manifest", "merge"];
        args.extend(inputs);
        args.extend(["-o", "parts/manifest.json"]);
        phongref_in(root, &args)
    };
    let shards = [
        "parts/manifest.2-of-3.json",
        "parts/manifest.0-of-3.json",
        "parts/manifest.1-of-3.json",
    ];
    let merged = merge(&shards);
    assert!(merged.status.success(), "{}", stderr(&merged));
    assert_eq!(stderr(&merged), "", "no warning: the outputs are beside it");
    assert_eq!(
        without_timing(read_json(&root.join("parts/manifest.json"))),
        without_timing(read_json(&root.join("whole/manifest.json")))
    );
    // The images are bit-identical.
    let whole = files(&root.join("whole"));
    let parts = files(&root.join("parts"));
    let images = |f: &BTreeMap<PathBuf, Vec<u8>>| {
        f.iter()
            .filter(|(p, _)| !p.to_string_lossy().ends_with(".json"))
            .map(|(p, b)| (p.clone(), b.clone()))
            .collect::<BTreeMap<_, _>>()
    };
    assert_eq!(images(&whole).len(), 2 * SCENES);
    assert_eq!(images(&whole), images(&parts));
    // The merged manifest serves the next unsharded run: nothing to render.
    assert_eq!(
        names(&render(root, "parts", &["--pngs"]), "rendered").len(),
        0
    );

    // A shard missing, or given twice: refused.
    std::fs::remove_file(root.join("parts/manifest.json")).unwrap();
    let missing = merge(&shards[..2]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(
        stderr(&missing).contains("shard 1/3 is missing"),
        "{}",
        stderr(&missing)
    );
    let twice = merge(&[shards[0], shards[0], shards[1]]);
    assert_eq!(twice.status.code(), Some(2));
    assert!(
        stderr(&twice).contains("shard 2/3 is in both"),
        "{}",
        stderr(&twice)
    );
    assert!(!root.join("parts/manifest.json").exists());
    // Merged away from the shards' outputs: merged, with a warning.
    let mut args = vec!["manifest", "merge"];
    args.extend(shards);
    args.extend(["-o", "elsewhere/manifest.json"]);
    let away = phongref_in(root, &args);
    assert!(away.status.success(), "{}", stderr(&away));
    assert!(
        stderr(&away).contains("60 of the 60 outputs the manifest names are not in elsewhere"),
        "{}",
        stderr(&away)
    );
}

/// Adds `delta` to every channel of the top-left `n` pixels of an EXR.
fn alter(path: &Path, n: usize, delta: f32) {
    let mut film = Film::read_exr(path).unwrap();
    for v in &mut film.rgb[..3 * n] {
        *v += delta;
    }
    film.write_exr(path, &[]).unwrap();
}

/// The RMSE of two EXRs over every channel, written out here.
fn rmse(a: &Path, b: &Path) -> f64 {
    let (a, b) = (Film::read_exr(a).unwrap(), Film::read_exr(b).unwrap());
    let sq: f64 = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .map(|(x, y)| f64::from(x - y).powi(2))
        .sum();
    (sq / a.rgb.len() as f64).sqrt()
}

fn copy_tree(from: &Path, to: &Path) {
    for (rel, bytes) in files(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

#[test]
fn folders_compare_with_junit_json_and_heatmaps() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let all = write_corpus(root);
    render(root, "ref", &[]);
    copy_tree(&root.join("ref"), &root.join("img"));
    std::fs::remove_file(root.join("img/manifest.json")).unwrap();
    alter(&root.join("img/a/s02.exr"), 4, 0.25);
    alter(&root.join("img/m/s26.exr"), 48, -0.01);
    // A PNG beside an EXR: the EXR is compared.
    std::fs::write(root.join("img/top.png"), b"not read").unwrap();
    let compare = |extra: &[&str]| {
        let mut args = vec!["compare", "ref", "img", "--fail-above", "rmse=0.001"];
        args.extend(extra);
        phongref_in(root, &args)
    };
    let out = compare(&["--junit", "report/junit.xml", "--heatmap-dir", "heat"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let text = stdout(&out);
    let (lines, table) = text.split_once("verdict   cases\n").expect("the table");
    let failing: Vec<&str> = lines
        .lines()
        .filter(|l| l.starts_with("FAILURE "))
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    assert_eq!(failing, ["a/s02", "m/s26"], "{text}");
    assert_eq!(
        lines.lines().filter(|l| l.starts_with("PASS ")).count(),
        SCENES - 2
    );
    assert_eq!(
        table,
        "PASS      28\nWARNING   0\nFAILURE   2 (0 missing or unreadable)\ntotal     30\n"
    );

    // The JUnit file: 30 cases, the two failures with their metric lines
    // and heatmaps.
    let xml = std::fs::read_to_string(root.join("report/junit.xml")).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("JUnit XML parses");
    let suite = doc
        .descendants()
        .find(|n| n.has_tag_name("testsuite"))
        .unwrap();
    assert_eq!(suite.attribute("tests"), Some("30"));
    assert_eq!(suite.attribute("failures"), Some("2"));
    let cases: Vec<_> = suite
        .children()
        .filter(|n| n.has_tag_name("testcase"))
        .collect();
    let case_names: Vec<&str> = cases.iter().map(|c| c.attribute("name").unwrap()).collect();
    let stems: Vec<&str> = all.iter().map(|n| n.rsplit_once('.').unwrap().0).collect();
    assert_eq!(case_names, stems);
    let failed: Vec<&str> = cases
        .iter()
        .filter(|c| c.children().any(|n| n.has_tag_name("failure")))
        .map(|c| c.attribute("name").unwrap())
        .collect();
    assert_eq!(failed, ["a/s02", "m/s26"]);
    for case in &cases {
        let property = |name: &str| {
            case.descendants()
                .find(|n| n.has_tag_name("property") && n.attribute("name") == Some(name))
                .and_then(|n| n.attribute("value"))
                .unwrap_or_else(|| panic!("no property {name}"))
                .to_string()
        };
        let heatmap = property("heatmap");
        let stem = case.attribute("name").unwrap();
        assert_eq!(heatmap, format!("heat/{stem}.png"));
        let png = image::open(root.join(&heatmap)).expect("a heatmap PNG");
        assert!(png.width() > 8, "the image and its scale bar");
        assert_eq!(property("image"), format!("img/{stem}.exr"));
        if let Some(failure) = case.children().find(|n| n.has_tag_name("failure")) {
            let body = failure.text().unwrap_or_default();
            assert!(
                body.contains("RMS error = ") && body.contains("rmse"),
                "{body}"
            );
        }
    }

    // --json: the single comparison's object per scene; the RMSE as
    // computed here.
    let json = json_object(&compare(&["--json"]));
    assert_eq!(json.len(), SCENES);
    for stem in ["a/s02", "m/s26"] {
        let (r, i) = (format!("ref/{stem}.exr"), format!("img/{stem}.exr"));
        let expected = rmse(&root.join(r), &root.join(i));
        let got = json[stem]["rmse"].as_f64().unwrap();
        assert!(
            (got - expected).abs() <= 1e-9 * expected,
            "{stem}: {got} vs {expected}"
        );
        assert_eq!(json[stem]["verdict"], "FAILURE");
    }
    assert_eq!(json["top"]["verdict"], "PASS");
    assert_eq!(json["top"]["rmse"], 0.0);

    // A missing and an unreadable image fail and name the file.
    std::fs::remove_file(root.join("img/b/s10.exr")).unwrap();
    std::fs::write(root.join("img/b/s11.exr"), b"garbage").unwrap();
    let out = compare(&["--junit", "junit.xml"]);
    assert_eq!(out.status.code(), Some(1));
    let text = stdout(&out);
    assert!(
        text.contains("FAILURE  b/s10  missing image: img/b/s10.exr (or .png)"),
        "{text}"
    );
    assert!(
        text.contains("FAILURE  b/s11  cannot read img/b/s11.exr"),
        "{text}"
    );
    assert!(
        text.contains("FAILURE   4 (2 missing or unreadable)\n"),
        "{text}"
    );
    let xml = std::fs::read_to_string(root.join("junit.xml")).unwrap();
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let message = |name: &str| {
        doc.descendants()
            .find(|n| n.has_tag_name("testcase") && n.attribute("name") == Some(name))
            .and_then(|c| c.children().find(|n| n.has_tag_name("failure")))
            .and_then(|f| f.attribute("message"))
            .map(str::to_string)
    };
    assert_eq!(
        message("b/s10").as_deref(),
        Some("missing image: img/b/s10.exr (or .png)")
    );
    assert!(message("b/s11").unwrap().contains("img/b/s11.exr"));
    assert_eq!(message("a/s00"), None);

    // The same folder against itself: every case passes, exit 0.
    let same = phongref_in(root, &["compare", "ref", "ref", "--fail-above", "rmse=0"]);
    assert_eq!(same.status.code(), Some(0), "{}", stdout(&same));
}

#[test]
fn folder_arguments_that_make_no_sense_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    write_corpus(root);
    render(root, "ref", &[]);
    let refused = |args: &[&str], why: &str| {
        let out = phongref_in(root, args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(why), "{args:?}: {}", stderr(&out));
    };
    refused(
        &["compare", "ref", "ref/top.exr"],
        "is a folder but ref/top.exr is not",
    );
    refused(
        &["compare", "ref", "ref", "--heatmap", "h.png"],
        "--heatmap-dir",
    );
    refused(
        &["compare", "ref/top.exr", "ref/top.exr", "--junit", "j.xml"],
        "two folders",
    );
    refused(
        &["compare", "ref", "ref", "--mask", "ref/top.exr"],
        "a mask image fits one size",
    );
    refused(&["compare", "corpus/a", "corpus/b"], "no image");
    refused(
        &["compare", "ref", "ref", "--junit", "ref/top.exr"],
        "ref/top.exr: the output would overwrite the input ref/top.exr",
    );
    refused(
        &["compare", "ref", "ref", "--heatmap-dir", "ref"],
        "among the images",
    );
    refused(
        &["render", "corpus/top.toml", "corpus/a"],
        "needs --out-dir",
    );
    refused(
        &["render", "corpus", "--out-dir", "o", "--shard", "3/3"],
        "K must be below N",
    );
    refused(&["render", "corpus", "--pngs"], "--out-dir");
    refused(
        &["render", "corpus/meshes", "--out-dir", "o"],
        "no scene (*.toml, *.json) in corpus/meshes",
    );
    std::fs::create_dir_all(root.join("o")).unwrap();
    std::fs::write(root.join("o/manifest.json"), "{\n  \"scenes\": 3\n}").unwrap();
    refused(
        &["render", "corpus", "--out-dir", "o"],
        "o/manifest.json:2: not a phongref manifest",
    );
    std::fs::remove_dir_all(root.join("o")).unwrap();
    refused(
        &["render", "corpus", "--out-dir", "o", "-o", "x.exr"],
        "cannot be used with",
    );
    assert!(!root.join("o").exists());
}

#[test]
fn outputs_that_would_collide_are_refused_before_anything_renders() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    write_corpus(root);
    std::fs::write(root.join("corpus/a/s01.json"), JSON_SCENE).unwrap();
    let (code, _, err) = run(root, &["render", "corpus", "--out-dir", "out"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(
            "corpus/a/s01.json and corpus/a/s01.toml would write the same outputs (a/s01.*)"
        ),
        "{err}"
    );
    assert!(!root.join("out").exists(), "nothing written");
    // Scenes given as files are named by their file names: two top.toml.
    std::fs::create_dir_all(root.join("other")).unwrap();
    std::fs::write(root.join("other/top.toml"), sphere_scene(1)).unwrap();
    let (code, _, err) = run(
        root,
        &[
            "render",
            "corpus/top.toml",
            "other/top.toml",
            "--out-dir",
            "out",
        ],
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("would write the same outputs (top.*)"),
        "{err}"
    );
    assert!(!root.join("out").exists());
}

#[test]
fn a_failing_scene_does_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let all = write_corpus(root);
    std::fs::write(root.join("corpus/b/s12.toml"), "[camera]\nfov_y = 40.0\n").unwrap();
    let (code, summary, _) = run(root, &["render", "corpus", "--out-dir", "out", "--json"]);
    assert_eq!(code, 2);
    let others: Vec<String> = all.iter().filter(|n| *n != "b/s12.toml").cloned().collect();
    assert_eq!(names(&summary, "rendered"), others);
    let failed = &summary["failed"].as_array().unwrap()[..];
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0]["scene"], "b/s12.toml");
    let error = failed[0]["error"].as_str().unwrap();
    assert!(
        error.contains("corpus/b/s12.toml") && error.contains("missing field"),
        "{error}"
    );
    let manifest = read_json(&root.join("out/manifest.json"));
    let entry = &manifest["scenes"][all.iter().position(|n| n == "b/s12.toml").unwrap()];
    assert_eq!(entry["error"], error);
    assert_eq!(entry["outputs"], serde_json::json!([]));
    assert!(!root.join("out/b/s12.exr").exists());
    // The text summary names it; the next run tries it again, only it.
    let out = phongref_in(root, &["render", "corpus", "--out-dir", "out"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stdout(&out).starts_with("30 scenes: 0 rendered, 29 skipped (unchanged), 1 failed;"),
        "{}",
        stdout(&out)
    );
    assert!(
        stdout(&out).contains("failed: b/s12.toml: corpus/b/s12.toml"),
        "{}",
        stdout(&out)
    );
}
