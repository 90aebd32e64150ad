//! `phongref render`: the reference image of a scene.

use std::time::Instant;

use phongref::aov::AovSet;
use phongref::pipeline::{exr_attributes, Prepared};
use phongref::raycast::{RenderOptions, RenderStats};
use phongref::{Error, Result};

use super::args::{self, RenderArgs};
use super::output::{self, Progress};

/// Renders, writes the EXR (and PNG) and prints the summary.
pub fn run(args: RenderArgs) -> Result<()> {
    let (exr, png) = output::image_paths(&args.scene, &args.out, "")?;
    let options = options(&args)?;
    let threads = args::threads(args.out.threads)?;
    let ((prepared, film, stats, render_s), threads) =
        phongref::threads::with_threads(threads, || -> Result<_> {
            let prepared = Prepared::load_for(&args.scene, args.tessellate, &options)?;
            for out in std::iter::once(&exr).chain(png.iter()) {
                output::not_an_input(out, prepared.scene.input_files())?;
            }
            if args.explain {
                output::explain(&prepared.plan(&options).explain(), args.out.json);
            }
            let cancel = super::cancel_token();
            let explain = (args.explain, args.out.json);
            output::before_render(&prepared, &options, args.tessellate, explain)?;
            let cam = &prepared.scene.camera;
            let progress = Progress::new(cam.width as u64 * cam.height as u64);
            let start = Instant::now();
            let rendered = prepared.render_cancellable(&options, &|n| progress.inc(n), cancel);
            progress.finish();
            let (film, stats) = rendered?;
            Ok((prepared, film, stats, start.elapsed().as_secs_f64()))
        })
        .and_then(|(r, n)| r.map(|r| (r, n)))?;
    let described = format!(
        "render tessellate={} {}",
        args.tessellate,
        options.describe(&prepared.scene)
    );
    film.write_exr(&exr, &exr_attributes(&prepared.scene, &described))?;
    if let Some(png) = &png {
        film.write_png(png, args.out.srgb)?;
    }
    output::warn_repairs(&stats.repairs);
    if args.explain {
        output::explain_peak(args.out.json);
    }
    let summary = Summary {
        prepared: &prepared,
        stats: &stats,
        render_s,
        threads,
    };
    if args.out.json {
        println!("{}", summary.json());
    } else {
        println!(
            "{}: {}x{} in {}",
            exr.display(),
            film.width,
            film.height,
            summary.text()
        );
    }
    Ok(())
}

/// The render options the flags ask for, checked flag by flag.
fn options(args: &RenderArgs) -> Result<RenderOptions> {
    for (flag, options) in [
        (
            "--spp",
            RenderOptions {
                samples_per_pixel: args.spp,
                ..RenderOptions::default()
            },
        ),
        (
            "--light-samples",
            RenderOptions {
                light_samples: args.light_samples,
                ..RenderOptions::default()
            },
        ),
    ] {
        options
            .check()
            .map_err(|e| Error::Usage(format!("{flag}: {e}")))?;
    }
    Ok(RenderOptions {
        precision: args.precision.into(),
        no_shadows: args.no_shadows,
        light_samples: args.light_samples,
        samples_per_pixel: args.spp,
        terminator: args.terminator.map(Into::into),
        general: args.general,
        single_rays: args.single_rays,
        aovs: match &args.aov {
            Some(list) => AovSet::parse(list).map_err(|e| Error::Usage(format!("--aov: {e}")))?,
            None => AovSet::default(),
        },
    })
}

/// What the summary line and `--json` report.
struct Summary<'a> {
    prepared: &'a Prepared,
    stats: &'a RenderStats,
    render_s: f64,
    threads: usize,
}

impl Summary<'_> {
    fn mrays(&self) -> f64 {
        let rays = self.stats.primary_rays + self.stats.shadow_rays;
        rays as f64 / self.render_s.max(1e-9) / 1e6
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "load_s": self.prepared.load_s,
            "build_s": self.prepared.build_s,
            "render_s": self.render_s,
            "primary_rays": self.stats.primary_rays,
            "shadow_rays": self.stats.shadow_rays,
            "mrays": self.mrays(),
            "threads": self.threads,
            "nan_values": self.stats.repairs.nan_values,
            "saturated_values": self.stats.repairs.saturated_values,
        })
    }

    fn text(&self) -> String {
        format!(
            "{:.3} s (load {:.3} s, build {:.3} s), {} primary + {} shadow rays, {:.2} Mrays/s, {} threads",
            self.render_s,
            self.prepared.load_s,
            self.prepared.build_s,
            self.stats.primary_rays,
            self.stats.shadow_rays,
            self.mrays(),
            self.threads
        )
    }
}
