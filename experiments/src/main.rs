/// mimalloc, not the system allocator: burn's training passes allocate and free tensors of
/// tens of MB every step, which glibc's malloc hands back to the kernel each time (mmap,
/// page faults, munmap with TLB shoot-downs: a third of a student's step was kernel time).
/// Measured side by side in docs/students.md ("Training speed"): mimalloc v2, because v3
/// slowed inference and jemalloc training.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    glint_experiments::cli::main_entry()
}
