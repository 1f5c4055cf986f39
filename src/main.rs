//! The `pedplan` binary: parses flags and calls one library function per
//! subcommand (see `pedplan::cli`).

/// mimalloc instead of glibc's malloc: the server allocates and frees small
/// buffers on every request from several threads, where glibc's arenas cost
/// about a seventh of a plan request's CPU time (`docs/benchmarks.md`, HTTP).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    pedplan::cli::main()
}
