//! The `pamd` binary.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = pamd::cli::Cli::parse();
    if !cli.drives_servos() {
        default_sigpipe();
    }
    match pamd::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}

/// Let a closed pipe end the process quietly (`pamd features x.wav | head`), as other
/// command-line tools do, instead of `println!` panicking on EPIPE. Commands that drive
/// servos keep Rust's ignored SIGPIPE, so a broken pipe can never skip the ease to rest.
fn default_sigpipe() {
    use nix::sys::signal::{SigHandler, Signal, signal};
    // SAFETY: `signal` is unsafe because a handler it installs must be async-signal-safe;
    // SIG_DFL installs no handler, so no code of ours runs in signal context. It is called
    // before any thread starts, so nothing else is changing signal dispositions meanwhile.
    if let Err(e) = unsafe { signal(Signal::SIGPIPE, SigHandler::SigDfl) } {
        eprintln!("warning: could not restore SIGPIPE: {e}");
    }
}
