//! `phongref report`: every shading mode against the reference, error
//! against run time.

use phongref::report;
use phongref::scene::Scene;
use phongref::{Error, Result};

use super::args::{self, ReportArgs};
use super::output::{self, Progress};

/// Runs the sweeps, writes the report folder and prints the headline
/// figures.
pub fn run(args: ReportArgs) -> Result<()> {
    let (scene, name) = match &args.scene {
        Some(path) => (
            Scene::load(path)?,
            path.file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string(),
        ),
        None => (report::default_scene()?, report::DEFAULT_NAME.to_string()),
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| report::default_dir(&name));
    if dir.is_file() {
        return Err(Error::Usage(format!(
            "{}: is a file, not an output folder",
            dir.display()
        )));
    }
    if args.explain {
        output::explain(&report::reference_plan(&scene).explain(), false);
    }
    let config = report::Config {
        lod_ratios: args.lod_ratios.clone(),
        lod_floor: args.lod_floor,
        cancel: super::cancel_token().clone(),
        ..report::Config::new(args.quick)
    };
    let threads = args::threads(args.threads)?;
    let (result, _) = phongref::threads::with_threads(threads, || {
        let progress = Progress::new(report::planned_work(&scene, &config));
        let result = report::run(&scene, &name, &config, &dir, &|n| progress.inc(n));
        progress.finish();
        result
    })?;
    print!("{}", report::summary_text(&result?, &dir));
    Ok(())
}
