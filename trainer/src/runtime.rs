//! How a training process uses the CPU: burn-flex's kernels split their work over rayon's global
//! pool, and allocate and free a few hundred tensor buffers of up to some megabytes per step.

/// Runs `f` on one of rayon's workers and returns its result.
///
/// A parallel loop started from a thread outside the pool is queued for the workers and the
/// thread sleeps until it is done; started from a worker, it runs at once on that worker and
/// the others steal from it. A training step starts several hundred such loops (each
/// convolution's im2col, GEMM and col2im, the element-wise ops), so running the whole step on a
/// worker made it about 7 % faster on two cores (`bench/README.md`, "Trainer against PyTorch").
/// `f` must not wait for other work on the pool (a channel fed by a thread that uses the pool):
/// with one worker that would never end.
pub fn on_workers<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// Keeps freed memory in the process for the next allocation, as a caching allocator would.
///
/// glibc hands freed blocks above a threshold back to the kernel, and a step's tensor buffers
/// are above it: each step then got its memory back as fresh pages, zeroed by the kernel one
/// page fault at a time (a tenth of a step's samples in a profile, 200 000 faults in 18 steps,
/// 24 000 with this). Peak memory stays the same: the buffers of one step are those of the next.
/// Only glibc's allocator has these settings; elsewhere this does nothing.
pub fn retain_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes the allocator's tuning; both values are in range (the
    // mmap threshold's maximum is 32 MiB on 64-bit glibc).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}
