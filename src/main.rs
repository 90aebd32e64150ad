//! The `phongref` command line: flags in `cli::args`, one module per
//! command in `cli/`, each a thin layer over the library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::Cli;

fn main() -> ExitCode {
    // Like other Unix filters, end quietly when the reader of stdout goes
    // away (`phongref ... | head`) instead of panicking in println!.
    // A file-size limit (`ulimit -f`) would kill the process mid-write with
    // SIGXFSZ; ignored, the write fails with EFBIG instead, which is an I/O
    // error like any other: the temporary file is removed, exit status 2.
    #[cfg(target_os = "linux")]
    // SAFETY: setting the dispositions of SIGPIPE and SIGXFSZ before any
    // thread starts has no other effect.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let cli = Cli::parse_from(cli::args::arguments());
    match cli::run(cli.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("phongref: error: {e}");
            ExitCode::from(2)
        }
    }
}
