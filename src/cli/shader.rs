//! `phongref shader`: a mode's shaders written into a folder.

use phongref::gpu::export::{self, Lang};
use phongref::raster::Mode;
use phongref::Result;

use super::args::{LangArg, ShaderArgs};

/// Writes the shaders of the mode (or of every mode) and names each file.
pub fn run(args: ShaderArgs) -> Result<()> {
    let modes = match args.mode {
        Some(m) => vec![Mode::from(m)],
        None => Mode::ALL.to_vec(),
    };
    let lang = match args.lang {
        LangArg::Wgsl => Lang::Wgsl,
        LangArg::Glsl => Lang::Glsl,
    };
    // A signal while the files are written removes the temporary one.
    super::cancel_token();
    for path in export::write(&args.out, lang, &modes)? {
        println!("{}", path.display());
    }
    Ok(())
}
