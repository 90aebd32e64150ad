//! The report's text outputs: `report.md` (the tables), `report.csv` (one
//! row per measurement) and `index.html` (tables, plots and images).

use std::fmt::Write;

use super::plot::count_label;
use super::{Errors, ModeRow, Report, Series, MODE_HEATMAP_MAX};
use crate::oracle::fmt_g;

/// A number for the tables: 4 significant digits.
fn g(v: f64) -> String {
    if v.is_nan() {
        "n/a".into()
    } else {
        fmt_g(v, 4)
    }
}

fn renderer_name(r: &str) -> &str {
    match r {
        "raycast_mesh" => "ray cast of the mesh",
        "wgpu_flat" => "wgpu flat",
        "wgpu_gouraud" => "wgpu gouraud",
        "wgpu_phong" => "wgpu phong",
        r => r,
    }
}

/// The renderers of the image grid, in its column order: the wgpu modes
/// only when the report has them.
fn grid_renderers(report: &Report) -> Vec<&'static str> {
    let mut r = vec!["raycast_mesh", "flat", "gouraud", "phong"];
    if report.modes.iter().any(|m| m.renderer.starts_with("wgpu_")) {
        r.extend(["wgpu_flat", "wgpu_gouraud", "wgpu_phong"]);
    }
    r
}

/// The rows of every table: header, then cells.
struct Table {
    header: Vec<String>,
    /// Columns right-aligned (numbers).
    numeric: Vec<bool>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn new(header: &[(&str, bool)]) -> Table {
        Table {
            header: header.iter().map(|h| h.0.to_string()).collect(),
            numeric: header.iter().map(|h| h.1).collect(),
            rows: Vec::new(),
        }
    }
    fn markdown(&self) -> String {
        let mut s = format!("| {} |\n|", self.header.join(" | "));
        for &n in &self.numeric {
            s += if n { "---:|" } else { "---|" };
        }
        s += "\n";
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(|c| c.replace('|', "\\|")).collect();
            let _ = writeln!(s, "| {} |", cells.join(" | "));
        }
        s
    }
    fn html(&self) -> String {
        let mut s = String::from("<table>\n<tr>");
        for h in &self.header {
            let _ = write!(s, "<th>{}</th>", esc(h));
        }
        s += "</tr>\n";
        for r in &self.rows {
            s += "<tr>";
            for (c, &n) in r.iter().zip(&self.numeric) {
                let class = if n { " class=\"num\"" } else { "" };
                let _ = write!(s, "<td{class}>{}</td>", esc(c));
            }
            s += "</tr>\n";
        }
        s + "</table>\n"
    }
}

fn tessellation(report: &Report, row: &ModeRow) -> String {
    let level = &report.levels[row.level];
    if level.triangles == level.mesh_triangles {
        return level.label(); // OBJ meshes only: no plane grid to state
    }
    format!(
        "{}; planes {}x{}",
        level.label(),
        level.plane_grid,
        level.plane_grid
    )
}

fn modes_table(report: &Report) -> Table {
    let mut t = Table::new(&[
        ("renderer", false),
        ("tessellation", false),
        ("triangles", true),
        ("time (ms)", true),
        ("RMSE vs analytic", true),
        ("max vs analytic", true),
        ("FLIP vs analytic", true),
        ("RMSE vs mesh", true),
        ("max vs mesh", true),
    ]);
    for r in &report.modes {
        let mesh = |f: fn(&Errors) -> f64| r.vs_mesh.as_ref().map_or("-".into(), |e| g(f(e)));
        t.rows.push(vec![
            renderer_name(&r.renderer).to_string(),
            tessellation(report, r),
            r.triangles.to_string(),
            g(r.time.ms),
            g(r.vs_analytic.rmse),
            g(r.vs_analytic.max_abs),
            g(r.vs_analytic.flip_mean),
            mesh(|e| e.rmse),
            mesh(|e| e.max_abs),
        ]);
    }
    t
}

fn reference_table(report: &Report) -> Table {
    let r = &report.reference;
    let mut t = Table::new(&[
        ("row", false),
        ("time (ms)", true),
        ("RMSE", true),
        ("max", true),
        ("pixels over 1e-3", true),
    ]);
    t.rows.push(vec![
        "analytic ray cast, no shadows (reference a)".into(),
        g(r.no_shadows.ms),
        "-".into(),
        "-".into(),
        "-".into(),
    ]);
    t.rows.push(vec![
        "analytic ray cast, shadows".into(),
        g(r.shadows.ms),
        "-".into(),
        "-".into(),
        "-".into(),
    ]);
    t.rows.push(vec![
        "shadows left out: with against without".into(),
        "-".into(),
        g(r.shadows_left_out.rmse),
        g(r.shadows_left_out.max_abs),
        r.shadows_left_out.over_1e3.to_string(),
    ]);
    t.rows.push(vec![
        "f32 against f64 (the reference's own precision error, shadows on)".into(),
        g(r.f32_time.ms),
        g(r.f32_vs_f64.rmse),
        g(r.f32_vs_f64.max_abs),
        r.f32_vs_f64.over_1e3.to_string(),
    ]);
    t
}

fn series_table(s: &Series) -> Table {
    let mut t = Table::new(&[
        ("samples", true),
        ("time (ms)", true),
        ("RMSE", true),
        ("max", true),
    ]);
    for p in &s.points {
        t.rows.push(vec![
            p.samples.to_string(),
            g(p.time.ms),
            g(p.errors.rmse),
            g(p.errors.max_abs),
        ]);
    }
    t.rows.push(vec![
        format!("reference: {}", s.reference_samples),
        g(s.reference_time.ms),
        "-".into(),
        "-".into(),
    ]);
    t.rows.push(vec![
        "fitted slope of ln RMSE vs ln samples".into(),
        "-".into(),
        format!("{:.3}", s.slope),
        "-".into(),
    ]);
    t
}

fn summary(report: &Report) -> String {
    let s = &report.scene;
    format!(
        "Scene `{}` ({} x {}, {}, {} lights, {} objects; SHA-256 {}), phongref {}, {} build, \
         {} threads, {} s in all{}.\n\nTimes: {}.\n\n{}\n",
        s.file,
        s.width,
        s.height,
        s.model,
        s.lights,
        s.objects,
        &s.sha256[..s.sha256.len().min(12)],
        report.version,
        report.build,
        report.threads,
        g(report.total_s),
        if report.config.quick {
            ", `--quick`"
        } else {
            ""
        },
        report.timing,
        report.gpu.text()
    )
}

const MODES_TEXT: &str = "Errors are over R, G and B of every pixel, both renderers without \
shadows. *vs analytic*: against the exact ray cast at the pixel centres the rasterizer samples, \
so tessellation and interpolation error together; *vs mesh*: against the ray cast of the very \
triangles drawn, so interpolation error alone. *ray cast of the mesh* vs analytic is the \
tessellation error alone. At each level every sphere is a uv sphere of stacks x 2 stacks and \
every plane a grid of n x n quads.";

/// [`MODES_TEXT`], and for a scene with OBJ meshes how their levels were
/// made.
fn modes_text(report: &Report) -> String {
    let mut s = MODES_TEXT.to_string();
    if let Some(lod) = &report.lod {
        let counts: Vec<String> = lod
            .meshes
            .iter()
            .map(|(i, n)| {
                let n: Vec<String> = n.iter().map(|c| c.to_string()).collect();
                format!("object {i}: {} triangles", n.join(" / "))
            })
            .collect();
        let _ = write!(
            s,
            " Each OBJ mesh is simplified to a fraction of its triangles at each level \
             (the reference is always the full mesh, so *ray cast of the mesh* vs analytic is \
             the simplification error alone): {}; {}; at least {} triangles per mesh; {} s in all. \
             A level marked *stalled* kept more than 10 % over its target: the simplifier could \
             not collapse further without breaking the mesh.",
            counts.join("; "),
            lod.simplifier,
            lod.floor,
            g(lod.simplify_s)
        );
    }
    s
}

fn reference_text(report: &Report) -> String {
    let mut s = String::from(
        "The reference is the analytic ray cast in f64 at 1 sample per pixel (the pixel \
         centre, as the rasterizer samples).",
    );
    if let Some(n) = report.reference.light_samples {
        let _ = write!(s, " Area lights use {n} samples in the reference.");
    }
    let _ = write!(s, " {}", repairs_text(report));
    s
}

/// The NaN and overflow counts over every image of the report.
fn repairs_text(report: &Report) -> String {
    let r = &report.repairs;
    format!(
        "Over every image of the report, {} NaN values (written as 0) and {} values \
         beyond f32's range (written as ±f32::MAX).",
        r.nan_values, r.saturated_values
    )
}

/// `report.md`.
pub(super) fn markdown(report: &Report) -> String {
    let mut s = format!("# phongref report: {}\n\n", report.scene.name);
    s += &summary(report);
    s += "\n## Shading modes against the references\n\n";
    s += &modes_text(report);
    s += "\n\n";
    s += &modes_table(report).markdown();
    s += "\n![error against run time](error_vs_time.png)\n";
    s += "\n## The reference\n\n";
    s += &reference_text(report);
    s += "\n\n";
    s += &reference_table(report).markdown();
    s += "\n## Convergence\n";
    for series in [&report.spp, &report.light_samples] {
        let _ = write!(
            s,
            "\n### {}\n\n{}; {} x {} pixels, against {} samples.\n\n",
            series.name, series.description, series.width, series.height, series.reference_samples
        );
        s += &series_table(series).markdown();
    }
    s += "\n![convergence](convergence.png)\n";
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `report.csv`: one row per measurement.
pub(super) fn csv(report: &Report) -> String {
    let mut s = String::from(
        "section,renderer,tessellation,triangles,samples,time_ms,runs,rmse,mae,max_abs,flip_mean,rmse_vs_mesh,max_vs_mesh,slope\n",
    );
    let mut row = |cells: [String; 14]| {
        let cells: Vec<String> = cells.iter().map(|c| csv_field(c)).collect();
        s += &cells.join(",");
        s += "\n";
    };
    let e = String::new;
    let num = |v: f64| format!("{v}");
    for r in &report.modes {
        row([
            "modes".into(),
            r.renderer.clone(),
            tessellation(report, r),
            r.triangles.to_string(),
            "1".into(),
            num(r.time.ms),
            r.time.runs.to_string(),
            num(r.vs_analytic.rmse),
            num(r.vs_analytic.mae),
            num(r.vs_analytic.max_abs),
            num(r.vs_analytic.flip_mean),
            r.vs_mesh.map_or(e(), |m| num(m.rmse)),
            r.vs_mesh.map_or(e(), |m| num(m.max_abs)),
            e(),
        ]);
    }
    let rf = &report.reference;
    for (name, time, err) in [
        ("analytic_no_shadows", Some(rf.no_shadows), None),
        ("analytic_shadows", Some(rf.shadows), None),
        ("shadows_left_out", None, Some(rf.shadows_left_out)),
        ("f32_vs_f64", Some(rf.f32_time), Some(rf.f32_vs_f64)),
    ] {
        row([
            "reference".into(),
            name.into(),
            e(),
            e(),
            "1".into(),
            time.map_or(e(), |t| num(t.ms)),
            time.map_or(e(), |t| t.runs.to_string()),
            err.map_or(e(), |m| num(m.rmse)),
            err.map_or(e(), |m| num(m.mae)),
            err.map_or(e(), |m| num(m.max_abs)),
            err.map_or(e(), |m| num(m.flip_mean)),
            e(),
            e(),
            e(),
        ]);
    }
    for series in [&report.spp, &report.light_samples] {
        let section = format!("convergence_{}", series.name);
        for p in &series.points {
            row([
                section.clone(),
                "analytic".into(),
                e(),
                e(),
                p.samples.to_string(),
                num(p.time.ms),
                p.time.runs.to_string(),
                num(p.errors.rmse),
                num(p.errors.mae),
                num(p.errors.max_abs),
                num(p.errors.flip_mean),
                e(),
                e(),
                e(),
            ]);
        }
        row([
            section,
            "fitted_slope".into(),
            e(),
            e(),
            e(),
            e(),
            e(),
            e(),
            e(),
            e(),
            e(),
            e(),
            e(),
            num(series.slope),
        ]);
    }
    s
}

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn img(src: &str, caption: &str) -> String {
    format!(
        "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\"></a><figcaption>{1}</figcaption></figure>",
        esc(src),
        esc(caption)
    )
}

/// Inline Markdown-ish text: `*x*` as emphasis and `` `x` `` as code.
fn prose(s: &str) -> String {
    let mut out = String::new();
    let (mut em, mut code) = (false, false);
    for c in esc(s).chars() {
        match c {
            '*' if !code => {
                out += if em { "</em>" } else { "<em>" };
                em = !em;
            }
            '`' => {
                out += if code { "</code>" } else { "<code>" };
                code = !code;
            }
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1280px;\
padding:0 1em;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:14px}\
td,th{border:1px solid #ccc;padding:3px 8px}th{background:#f3f3f3}td.num{text-align:right;\
font-variant-numeric:tabular-nums}img{image-rendering:pixelated;max-width:100%}\
figure{display:inline-block;margin:4px;text-align:center;font-size:12px}\
figure img{height:192px;width:auto}.grid figure img{height:150px}.plot img{width:960px}.grid td{vertical-align:top}";

/// Picks one image of a row.
type Pick = fn(&ModeRow) -> Option<&str>;

/// `index.html`: everything in one page.
pub(super) fn page(report: &Report) -> String {
    let name = esc(&report.scene.name);
    let mut s = format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>phongref report: {name}</title><style>{STYLE}</style></head><body>\n\
         <h1>phongref report: {name}</h1>\n<p>{}</p>\n",
        prose(&summary(report)).replace("\n\n", "</p><p>")
    );
    s += "<p>Files: <a href=\"report.md\">report.md</a>, <a href=\"report.json\">report.json</a>, \
          <a href=\"report.csv\">report.csv</a>";
    if let Some(copy) = &report.scene.copy {
        let _ = write!(s, ", <a href=\"{0}\">{0}</a>", esc(copy));
    }
    s += ".</p>\n";
    s += "<h2>Error against run time</h2>\n<div class=\"plot\">";
    s += "<img src=\"error_vs_time.svg\" alt=\"error against run time, log-log\"></div>\n";
    s += "<p>Each point is one tessellation level, labelled with its triangle count; lower is \
          more accurate, left is faster. The vertical line is the analytic ray cast's time.</p>\n";
    s += "<h2>Shading modes against the references</h2>\n";
    let _ = writeln!(s, "<p>{}</p>", prose(&modes_text(report)));
    s += &modes_table(report).html();
    s += "<h2>The reference</h2>\n";
    let _ = writeln!(s, "<p>{}</p>", prose(&reference_text(report)));
    s += &reference_table(report).html();
    s += &img("images/analytic.png", "analytic, no shadows (reference a)");
    s += &img("images/analytic_shadows.png", "analytic, shadows");
    s += &img("images/analytic_f32.png", "analytic, f32");
    s += &img(
        "heatmaps/shadows_left_out.png",
        "shadows left out (own scale)",
    );
    s += &img("heatmaps/f32_vs_f64.png", "f32 against f64 (own scale)");
    s += "\n<p>The float references: <a href=\"images/analytic.exr\">analytic.exr</a> and \
          <a href=\"images/analytic_shadows.exr\">analytic_shadows.exr</a>; check your own \
          renderer's image against them with <code>phongref compare</code>.</p>\n";
    s += "<h2>Convergence</h2>\n<div class=\"plot\">";
    s += "<img src=\"convergence.svg\" alt=\"convergence, log-log\"></div>\n";
    for series in [&report.spp, &report.light_samples] {
        let _ = writeln!(
            s,
            "<h3>{}</h3>\n<p>{}; {} x {} pixels, against {} samples.</p>",
            esc(&series.name),
            esc(&series.description),
            series.width,
            series.height,
            series.reference_samples
        );
        s += &series_table(series).html();
        for p in &series.points {
            let unit = if series.name == "spp" {
                "spp"
            } else {
                "light samples"
            };
            s += &img(&p.image, &format!("{} {unit}", p.samples));
        }
        s += &img(
            &format!("convergence/{}_reference.png", series.name),
            &format!("reference, {} samples", series.reference_samples),
        );
        s += "\n";
    }
    let _ = writeln!(
        s,
        "<h2>Images</h2>\n<p>Per level: each renderer's image, its error against the analytic \
         reference and against the mesh ray cast (heatmaps on one scale, black 0 to pale \
         yellow {} or more).</p>",
        fmt_g(MODE_HEATMAP_MAX, 3)
    );
    s += "<table class=\"grid\">\n<tr><th>level</th>";
    let renderers = grid_renderers(report);
    for &r in &renderers {
        let _ = write!(s, "<th>{}</th>", renderer_name(r));
    }
    s += "</tr>\n";
    for (li, level) in report.levels.iter().enumerate() {
        let rows: [(&str, Pick); 3] = [
            ("image", |r| Some(r.image.as_str())),
            ("vs analytic", |r| Some(r.heatmap_analytic.as_str())),
            ("vs mesh", |r| r.heatmap_mesh.as_deref()),
        ];
        for (k, (what, pick)) in rows.iter().enumerate() {
            s += "<tr>";
            if k == 0 {
                let _ = write!(
                    s,
                    "<th rowspan=\"3\">{}<br>{} triangles</th>",
                    esc(&level.label()),
                    count_label(level.triangles)
                );
            }
            for &renderer in &renderers {
                s += "<td>";
                if let Some(src) = report.row(renderer, li).and_then(pick) {
                    s += &img(src, what);
                }
                s += "</td>";
            }
            s += "</tr>\n";
        }
    }
    s += "</table>\n</body></html>\n";
    s
}

/// What `phongref report` prints when done: where the report is and its
/// headline figures.
pub fn summary_text(report: &Report, dir: &std::path::Path) -> String {
    let mut s = format!(
        "{}: report on {} in {} s ({} threads, {} build)\n",
        dir.join("index.html").display(),
        report.scene.name,
        fmt_g(report.total_s, 3),
        report.threads,
        report.build
    );
    if let (Some(first), Some(last)) = (report.levels.first(), report.levels.last()) {
        let _ = writeln!(
            s,
            "  RMSE vs analytic at {} / {} triangles:",
            first.triangles, last.triangles
        );
        let (fi, li) = (0, report.levels.len() - 1);
        let renderers = [
            "flat",
            "gouraud",
            "phong",
            "wgpu_flat",
            "wgpu_gouraud",
            "wgpu_phong",
            "raycast_mesh",
        ];
        for r in renderers {
            if let (Some(a), Some(b)) = (report.row(r, fi), report.row(r, li)) {
                let _ = writeln!(
                    s,
                    "    {:<22} {:>10} / {:<10} ({} / {} ms)",
                    renderer_name(r),
                    g(a.vs_analytic.rmse),
                    g(b.vs_analytic.rmse),
                    g(a.time.ms),
                    g(b.time.ms)
                );
            }
        }
    }
    let rf = &report.reference;
    let _ = writeln!(
        s,
        "  shadows left out: RMSE {}, max {}; f32 vs f64: RMSE {}, max {}",
        g(rf.shadows_left_out.rmse),
        g(rf.shadows_left_out.max_abs),
        g(rf.f32_vs_f64.rmse),
        g(rf.f32_vs_f64.max_abs)
    );
    let _ = writeln!(
        s,
        "  convergence slopes: spp {:.2}, area-light samples {:.2}",
        report.spp.slope, report.light_samples.slope
    );
    let _ = writeln!(s, "  {}", repairs_text(report));
    s
}
