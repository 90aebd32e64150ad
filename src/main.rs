//! The `phongref` command line: flags in `cli::args`, one module per
//! command in `cli/`, each a thin layer over the library.

#![deny(unsafe_code)]

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::Cli;

fn main() -> ExitCode {
    // Like other Unix filters, end quietly when the reader of stdout goes
    // away (`phongref ... | head`) instead of panicking in println!.
    phongref::os::restore_default_sigpipe();
    // A file-size limit (`ulimit -f`) would kill the process mid-write with
    // SIGXFSZ; ignored, the write fails with EFBIG instead, which is an I/O
    // error like any other: the temporary file is removed, exit status 2.
    phongref::os::ignore_sigxfsz();
    let cli = Cli::parse_from(cli::args::arguments());
    match cli::run(cli.command) {
        Ok(code) => code,
        // Interrupted: the shell's convention, 128 + the signal's number.
        Err(phongref::Error::Cancelled) => {
            let signal = phongref::os::termination_signal().unwrap_or(2);
            let name = if signal == 15 { "SIGTERM" } else { "SIGINT" };
            eprintln!("phongref: stopped by {name}");
            ExitCode::from(128 + signal as u8)
        }
        Err(e) => {
            eprintln!("phongref: error: {e}");
            ExitCode::from(2)
        }
    }
}
