//! The `pedplan` binary: parses flags and calls one library function per
//! subcommand (see `pedplan::cli`).

fn main() -> std::process::ExitCode {
    pedplan::cli::main()
}
