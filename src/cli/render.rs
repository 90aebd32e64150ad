//! `phongref render`: the reference image of a scene.

use std::process::ExitCode;
use std::time::Instant;

use phongref::aov::AovSet;
use phongref::corpus::{self, Shard};
use phongref::pipeline::{render_description, Prepared, RenderSummary};
use phongref::raycast::RenderOptions;
use phongref::{Error, Result};

use super::args::{self, RenderArgs};
use super::output::{self, Progress};
use super::progress::SceneProgress;

/// Renders one scene, or a corpus with `--out-dir`.
pub fn run(args: RenderArgs) -> Result<ExitCode> {
    if args.corpus.out_dir.is_some() {
        return render_corpus(&args);
    }
    single(args).map(|()| ExitCode::SUCCESS)
}

/// Renders, writes the EXR (and PNG) and prints the summary.
fn single(args: RenderArgs) -> Result<()> {
    let [scene] = args.scenes.as_slice() else {
        return Err(Error::Usage(
            "rendering several scenes needs --out-dir DIR (docs/corpus.md)".into(),
        ));
    };
    let (exr, png) = output::image_paths(scene, &args.out, "")?;
    let options = options(&args)?;
    let threads = args::threads(args.out.threads)?;
    let ((prepared, film, stats, render_s), threads) =
        phongref::threads::with_threads(threads, || -> Result<_> {
            let prepared = Prepared::load_for(scene, args.tessellate, &options)?;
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
    let described = render_description(args.tessellate, &options, &prepared.scene);
    let paths = (exr.as_path(), png.as_deref());
    output::write_images(
        &film,
        &stats.repairs,
        &prepared.scene,
        &described,
        paths,
        args.out.srgb,
    )?;
    if args.explain {
        output::explain_peak(args.out.json);
    }
    let summary = RenderSummary::new(&prepared, &stats, render_s, threads);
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

/// Renders a corpus into `--out-dir`, prints the summary; exit 2 when a
/// scene failed.
fn render_corpus(args: &RenderArgs) -> Result<ExitCode> {
    let c = &args.corpus;
    let job = corpus::Job {
        out_dir: c.out_dir.clone().unwrap_or_default(),
        options: options(args)?,
        tessellate: args.tessellate,
        pngs: c.pngs,
        srgb: args.out.srgb,
        force: c.force,
        shard: c.shard.as_deref().map(Shard::parse).transpose()?,
        cancel: super::cancel_token().clone(),
    };
    let threads = args::threads(args.out.threads)?;
    let scenes = job.scenes(&args.scenes)?;
    let build = corpus::Build::current()?;
    let guard = |out: &std::path::Path, scene: &phongref::Scene| {
        output::not_an_input(out, scene.input_files())
    };
    let (run, _) = phongref::threads::with_threads(threads, || {
        let mut progress = SceneProgress::new(scenes.len(), true);
        let run = job.run(&scenes, &build, &guard, &mut |e| progress.event(e));
        progress.finish();
        run
    })?;
    let run = run?;
    for ((_, outcome), entry) in run.outcomes.iter().zip(&run.manifest.scenes) {
        let nan = entry.stats.as_ref().map_or(0, |s| s.nan_values);
        if *outcome == corpus::Outcome::Rendered && nan > 0 {
            eprintln!(
                "phongref: warning: {}: the lighting equation produced {nan} NaN channel values (written as 0)",
                entry.name
            );
        }
    }
    if args.out.json {
        output::emit(&format!("{}\n", run.json()))?;
    } else {
        output::emit(&run.text())?;
    }
    Ok(if run.failures().is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}
