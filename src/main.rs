//! `particula`: runs any scene — a built-in or a scene file — on any
//! compiled backend, with a progress bar, a summary table (or JSON),
//! pictures (PNG frames, an animated GIF), save and bit-identical resume,
//! validation of scene files and a side-by-side comparison of backends.
//!
//! `particula` with no arguments runs the demo on the fastest compiled
//! backend, prints the summary and writes `particula-demo.png`. See
//! `particula --help` and the README.

mod cli;
mod render;
mod save;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let bare = std::env::args_os().len() == 1;
    let args = cli::Cli::parse();
    match cli::main(args, bare) {
        Ok(code) => code,
        Err(e) => {
            // Every error's message names what is wrong and what to do.
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
