//! The report's plots: error against run time, log-log, drawn with
//! plotters once as SVG (real text) and once as PNG (text from the built-in
//! bitmap font, see [`super::glyphs`]).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::glyphs::Glyphs;
use super::{Files, Report};
use crate::error::{Error, Result};
use crate::oracle::fmt_g;

/// Plot size in pixels (SVG user units).
const SIZE: (u32, u32) = (960, 600);

/// Okabe and Ito's colour-blind-safe palette.
const ORANGE: RGBColor = RGBColor(230, 159, 0);
const SKY: RGBColor = RGBColor(86, 180, 233);
const GREEN: RGBColor = RGBColor(0, 158, 115);
const VERMILLION: RGBColor = RGBColor(213, 94, 0);
const BLUE: RGBColor = RGBColor(0, 114, 178);
const GREY: RGBColor = RGBColor(90, 90, 90);
const PURPLE: RGBColor = RGBColor(204, 121, 167);
const YELLOW: RGBColor = RGBColor(200, 180, 40);
const BLACK: RGBColor = RGBColor(0, 0, 0);

/// One series: a polyline with labelled markers.
struct Line {
    name: String,
    color: RGBColor,
    /// (x, y, label), x increasing.
    points: Vec<(f64, f64, String)>,
    /// Where the point labels go, in pixels from the point.
    label_offset: (i32, i32),
}

/// A log-log chart.
struct Chart {
    title: String,
    x_desc: String,
    y_desc: String,
    lines: Vec<Line>,
    /// Vertical markers: (x, label).
    marks: Vec<(f64, String)>,
}

/// Triangle counts as the points are labelled: 48, 960, 3.9k, 102k.
pub fn count_label(n: u64) -> String {
    match n {
        0..=999 => n.to_string(),
        1000..=9_999 => format!("{:.1}k", n as f64 / 1e3),
        _ => format!("{:.0}k", n as f64 / 1e3),
    }
}

fn modes_chart(report: &Report) -> Chart {
    let style = [
        ("flat", ORANGE, (6, -18)),
        ("gouraud", SKY, (6, 6)),
        ("phong", GREEN, (6, -18)),
        ("raycast_mesh", GREY, (6, 6)),
        ("wgpu_flat", PURPLE, (6, 6)),
        ("wgpu_gouraud", YELLOW, (6, -18)),
        ("wgpu_phong", BLACK, (6, 6)),
    ];
    let lines = style
        .iter()
        .filter(|(renderer, ..)| report.modes.iter().any(|r| r.renderer == *renderer))
        .map(|&(renderer, color, label_offset)| Line {
            name: match renderer {
                "raycast_mesh" => "ray cast of the mesh".to_string(),
                r if r.starts_with("wgpu_") => format!("wgpu {}", &r[5..]),
                r => format!("raster {r}"),
            },
            color,
            points: report
                .modes
                .iter()
                .filter(|r| r.renderer == renderer)
                .map(|r| (r.time.ms, r.vs_analytic.rmse, count_label(r.triangles)))
                .collect(),
            label_offset,
        })
        .collect();
    Chart {
        title: format!(
            "{}: error against the analytic reference",
            report.scene.name
        ),
        x_desc: match &report.gpu.adapter {
            Some(adapter) => format!(
                "render time, ms (median; CPU on {} threads, wgpu on {adapter})",
                report.threads
            ),
            None => format!("render time, ms (median, {} threads)", report.threads),
        },
        y_desc: "RMSE".into(),
        lines,
        marks: vec![(
            report.reference.no_shadows.ms,
            format!(
                "analytic ray cast {} ms",
                fmt_g(report.reference.no_shadows.ms, 3)
            ),
        )],
    }
}

fn convergence_chart(report: &Report) -> Chart {
    let line = |s: &super::Series, name: &str, color, label_offset| Line {
        name: format!("{name} (slope {:.2})", s.slope),
        color,
        points: s
            .points
            .iter()
            .map(|p| (p.time.ms, p.errors.rmse, p.samples.to_string()))
            .collect(),
        label_offset,
    };
    Chart {
        title: format!(
            "{}: convergence ({}x{})",
            report.scene.name, report.spp.width, report.spp.height
        ),
        x_desc: format!("render time, ms (median, {} threads)", report.threads),
        y_desc: "RMSE".into(),
        lines: vec![
            line(
                &report.spp,
                &format!("samples per pixel (ref {})", report.spp.reference_samples),
                VERMILLION,
                (6, -18),
            ),
            line(
                &report.light_samples,
                &format!(
                    "area-light samples (ref {})",
                    report.light_samples.reference_samples
                ),
                BLUE,
                (6, 6),
            ),
        ],
        marks: Vec::new(),
    }
}

/// An axis tick: plain decimals from 0.001 to 99999 (`0.01`, `250`),
/// else `2e-5`.
pub fn tick(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return fmt_g(v, 2);
    }
    if (1e-3..1e5).contains(&v) {
        let digits = (-(v.log10().floor()) + 1.0).max(0.0) as usize;
        let s = format!("{v:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return s;
    }
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let m = format!("{m:.1}");
    let m = m.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{}", e as i32)
}

/// A log range covering `values` with a margin.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if hi == 0.0 {
        return 0.1..10.0;
    }
    let (lo, hi) = if lo == hi {
        (lo / 2.0, hi * 2.0)
    } else {
        (lo, hi)
    };
    lo / 1.8..hi * 1.8
}

/// Font sizes of one backend.
struct Fonts {
    title: f64,
    axis: f64,
    tick: f64,
    label: f64,
}

/// For the SVG: a browser's sans-serif.
const SVG_FONTS: Fonts = Fonts {
    title: 20.0,
    axis: 15.0,
    tick: 13.0,
    label: 12.0,
};

/// For the PNG: sizes whose plotters layout estimate matches the 8 x 8
/// bitmap font at scale 1 (18) and 2 (35), so legend boxes fit their text.
const PNG_FONTS: Fonts = Fonts {
    title: 35.0,
    axis: 18.0,
    tick: 18.0,
    label: 18.0,
};

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Chart,
    fonts: &Fonts,
) -> std::result::Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let xs = c
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.0))
        .chain(c.marks.iter().map(|m| m.0));
    let ys = c.lines.iter().flat_map(|l| l.points.iter().map(|p| p.1));
    let (x_range, y_range) = (log_range(xs), log_range(ys));
    let mut chart = ChartBuilder::on(root)
        .caption(&c.title, ("sans-serif", fonts.title))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x_range.clone().log_scale(), y_range.clone().log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(&c.x_desc)
        .y_desc(&c.y_desc)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", fonts.tick))
        .axis_desc_style(("sans-serif", fonts.axis))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .draw()
        .map_err(e)?;
    for (x, label) in &c.marks {
        chart
            .draw_series(LineSeries::new(
                [(*x, y_range.start), (*x, y_range.end)],
                GREY.mix(0.6).stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((*x, y_range.end))
                    + Text::new(
                        label.clone(),
                        (-4, 4),
                        ("sans-serif", fonts.label)
                            .into_font()
                            .color(&GREY)
                            .pos(Pos::new(HPos::Right, VPos::Top)),
                    ),
            ))
            .map_err(e)?;
    }
    for line in &c.lines {
        let color = line.color;
        let pts: Vec<(f64, f64)> = line.points.iter().map(|p| (p.0, p.1)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(e)?
            .label(&line.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(e)?;
        let font = ("sans-serif", fonts.label).into_font().color(&color);
        chart
            .draw_series(line.points.iter().map(|(x, y, label)| {
                EmptyElement::at((*x, *y))
                    + Text::new(label.clone(), line.label_offset, font.clone())
            }))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .label_font(("sans-serif", fonts.axis))
        .background_style(WHITE.mix(0.9))
        .border_style(GREY)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

fn svg(c: &Chart) -> Result<String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        draw(&root, c, &SVG_FONTS)
            .map_err(|e| Error::Internal(format!("cannot draw the plot: {e}")))?;
    }
    Ok(out)
}

fn png(c: &Chart) -> Result<image::RgbImage> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = Glyphs(BitMapBackend::with_buffer(&mut buf, SIZE)).into_drawing_area();
        draw(&root, c, &PNG_FONTS)
            .map_err(|e| Error::Internal(format!("cannot draw the plot: {e}")))?;
    }
    image::RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| Error::Internal("plot buffer size mismatch".into()))
}

fn write_chart(files: &mut Files, stem: &str, c: &Chart) -> Result<()> {
    files.text(&format!("{stem}.svg"), &svg(c)?)?;
    let img = png(c)?;
    let path = files.path(&format!("{stem}.png"))?;
    crate::film::write_atomic(&path, |f| {
        img.write_to(f, image::ImageFormat::Png)
            .map_err(|e| std::io::Error::other(e.to_string()))
    })
}

/// Writes `error_vs_time.{svg,png}` and `convergence.{svg,png}`.
pub(super) fn write_all(report: &Report, files: &mut Files) -> Result<()> {
    write_chart(files, "error_vs_time", &modes_chart(report))?;
    write_chart(files, "convergence", &convergence_chart(report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_read_plainly() {
        let t: Vec<String> = [
            1e-5, 2.5e-5, 1e-3, 0.02, 0.5, 1.0, 3.0, 10.0, 250.0, 1000.0, 2e6,
        ]
        .iter()
        .map(|&v| tick(v))
        .collect();
        assert_eq!(
            t,
            ["1e-5", "2.5e-5", "0.001", "0.02", "0.5", "1", "3", "10", "250", "1000", "2e6"]
        );
        assert_eq!(count_label(48), "48");
        assert_eq!(count_label(6016), "6.0k");
        assert_eq!(count_label(97792), "98k");
    }
}
