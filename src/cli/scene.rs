//! `phongref scene`: the resolved scene as JSON.

use phongref::Result;

use super::args::SceneArgs;
use super::output;

/// Prints the scene's matrices, lights, materials and objects.
pub fn run(a: SceneArgs) -> Result<()> {
    let scene = phongref::scene::Scene::load(&a.scene)?;
    output::emit(&phongref::export::pretty(&phongref::export::scene_json(
        &scene,
    )))
}
