//! `helmsman`: gait scripts and the coil rig from the command line. See
//! `host/README.md` for the commands and the exit codes.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
