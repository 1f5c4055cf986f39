//! The `pedplan` binary: parses flags and calls one library function per
//! subcommand (see `pedplan::cli`).

/// jemalloc instead of glibc's malloc. The server allocates and frees small
/// buffers on every request from several threads, and glibc's arenas took
/// about a seventh of a plan request's CPU time. jemalloc also holds the least
/// resident memory of the allocators measured (`docs/benchmarks.md`, HTTP
/// service and Soak).
#[global_allocator]
static GLOBAL: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

fn main() -> std::process::ExitCode {
    pedplan::cli::main()
}
