//! `phongref manifest merge`: the shards' manifests joined into one.

use phongref::corpus::{self, Manifest};
use phongref::Result;

use super::args::{ManifestArgs, ManifestCommand, MergeArgs};
use super::output;

/// Runs a `manifest` subcommand.
pub fn run(args: ManifestArgs) -> Result<()> {
    match args.command {
        ManifestCommand::Merge(a) => merge(a),
    }
}

/// Reads every manifest, merges, writes; warns when the merged manifest's
/// outputs are not beside it (the shards' outputs not yet gathered).
fn merge(a: MergeArgs) -> Result<()> {
    phongref::film::check_output(&a.output)?;
    output::not_an_input(&a.output, a.manifests.iter().map(|p| p.as_path()))?;
    let manifests = a
        .manifests
        .iter()
        .map(|p| Manifest::read(p).map(|m| (p.clone(), m)))
        .collect::<Result<Vec<_>>>()?;
    let merged = corpus::merge(&manifests)?;
    // A signal during the write removes its temporary file.
    super::cancel_token();
    merged.write(&a.output)?;
    let dir = a.output.parent().unwrap_or(std::path::Path::new(""));
    let outputs: Vec<_> = merged.scenes.iter().flat_map(|e| &e.outputs).collect();
    let absent = outputs
        .iter()
        .filter(|o| !dir.join(&o.file).exists())
        .count();
    if absent > 0 {
        eprintln!(
            "phongref: warning: {absent} of the {} outputs the manifest names are not in {} (gather the shards' outputs there)",
            outputs.len(),
            dir.display()
        );
    }
    let failed = merged.failed().count();
    output::emit(&format!(
        "{}: {} from {}{}\n",
        a.output.display(),
        corpus::count(merged.scenes.len(), "scene"),
        corpus::count(manifests.len(), "manifest"),
        if failed > 0 {
            format!(", {failed} of them failed to render")
        } else {
            String::new()
        }
    ))
}
