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

use args::Command;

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
