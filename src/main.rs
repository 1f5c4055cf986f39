//! The `pedplan` binary: parses flags and calls one library function per
//! subcommand (see `pedplan::cli`).

/// mimalloc instead of glibc's malloc: the server allocates and frees small
/// buffers on every request from several threads, where glibc's arenas cost
/// about a seventh of a plan request's CPU time (`docs/benchmarks.md`, HTTP).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `mi_option_purge_delay` in the `mi_option_e` enum of the vendored
/// mimalloc 3 header (`libmimalloc-sys` names no constant for it).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

fn main() -> std::process::ExitCode {
    // Keep freed memory for reuse instead of handing it back to the kernel
    // 10 ms later (mimalloc's default): under steady load the resident size
    // then stays at its high-water mark, as with glibc, instead of swinging
    // by ±15 % as pages are returned and faulted in again. The environment
    // variable MIMALLOC_PURGE_DELAY (milliseconds, -1 never) still decides
    // when set.
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: sets one integer option; any value is valid for this option.
        unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
    }
    pedplan::cli::main()
}
