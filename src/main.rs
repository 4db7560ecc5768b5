/// Counts the heap in use, so `cogent plan --memory-limit` can bound it.
#[global_allocator]
static ALLOC: cogent::cli::budget::CountingAlloc = cogent::cli::budget::CountingAlloc;

fn main() {
    // Like other Unix tools, stop quietly when the reader of stdout goes away (`| head`).
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(cogent::cli::main());
}
