//! The command line, thin over the library: [`args`] parses the flags, and
//! each command is one module that calls the library and decides what is
//! printed and written.

pub mod args;
mod bvh_bench;
mod compare;
mod manifest;
mod output;
mod progress;
mod raster;
mod raster_gpu;
mod render;
mod report;
mod scene;
mod shader;

use std::process::ExitCode;
use std::sync::OnceLock;

use args::Command;
use phongref::Cancel;

/// The token SIGINT and SIGTERM set, watched from its first use on: the
/// commands that render, rasterize, report or compare folders pass it to
/// the library, which stops, removes any temporary file and returns
/// `Error::Cancelled` (exit 130 or 143, by `main`); those that only write
/// a file at the end (a heatmap, a merged manifest, shaders) ask for it
/// just before, so that a signal during the write removes the temporary
/// file. Commands that never ask for it keep the default dispositions.
pub fn cancel_token() -> &'static Cancel {
    static TOKEN: OnceLock<Cancel> = OnceLock::new();
    TOKEN.get_or_init(|| {
        let cancel = Cancel::new();
        phongref::os::cancel_on_termination(&cancel);
        cancel
    })
}

/// Runs one command; the exit code on success (compare and bvh-bench have
/// verdicts of their own, and a corpus render exits 2 when a scene failed).
pub fn run(command: Command) -> phongref::Result<ExitCode> {
    let done = |()| ExitCode::SUCCESS;
    match command {
        Command::Render(a) => render::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Scene(a) => scene::run(a).map(done),
        Command::Raster(a) => raster::run(a).map(done),
        Command::Report(a) => report::run(a).map(done),
        Command::Shader(a) => shader::run(a).map(done),
        Command::BvhBench(a) => bvh_bench::run(a).map(|agree| {
            if agree {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }),
        Command::Manifest(a) => manifest::run(a).map(done),
    }
}
