//! `phongref bvh-bench`: BVH traversal on the fixed workloads.

use phongref::bvhbench;
use phongref::{Error, Result};

use super::args::{self, BenchArgs};

/// Runs the benchmark and prints its table or JSON; false if phongref's own
/// backends disagree with the reference (a peer's disagreement is reported,
/// not a failure).
pub fn run(args: BenchArgs) -> Result<bool> {
    let names = bvhbench::resolve(&args.backend)?;
    let threads =
        args::threads(args.threads)?.map_or_else(phongref::threads::available, |n| n.get());
    let mesh = bvhbench::Mesh::load_obj(&args.mesh)?;
    let single = !args.json && threads > 1;
    let rows = bvhbench::run(&mesh, &names, threads, single, args.reps, |what| {
        if !args.json {
            eprintln!("phongref: bvh-bench: {what} ...");
        }
    })?;
    let agree = bvhbench::own_backends_agree(&rows);
    if args.json {
        let reports: Vec<_> = rows.iter().map(|r| r.report()).collect();
        let value = if reports.len() == 1 {
            serde_json::to_value(&reports[0])
        } else {
            serde_json::to_value(&reports)
        };
        println!("{}", value.map_err(|e| Error::Internal(e.to_string()))?);
    } else {
        print!("{}", bvhbench::table(&rows));
    }
    for r in rows.iter().filter(|r| !r.verdict.agrees) {
        let what = if bvhbench::OWN.contains(&r.backend.as_str()) {
            "a bug in phongref"
        } else {
            "a finding about the library, not a failure of the run"
        };
        eprintln!(
            "phongref: bvh-bench: {} disagrees with {} ({what}): {}",
            r.backend,
            bvhbench::REFERENCE,
            r.verdict.disagreement.as_deref().unwrap_or_default()
        );
    }
    Ok(agree)
}
