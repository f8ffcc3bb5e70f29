//! How a training process uses the CPU: burn-flex's kernels split their work over rayon's global
//! pool, and allocate and free a few hundred tensor buffers of up to some megabytes per step.

/// Runs `f` on rayon's first worker and returns its result.
///
/// A parallel loop started from a thread outside the pool is queued for the workers and the
/// thread sleeps until it is done; started from a worker, it runs at once on that worker and
/// the others steal from it. A training step starts several hundred such loops (each
/// convolution's im2col, GEMM and col2im, the element-wise ops), so running the whole step on a
/// worker made it about 7 % faster on two cores (`bench/README.md`, "Trainer against PyTorch").
///
/// Always the same worker, because burn keeps a BatchNorm's running statistics per thread
/// (`RunningState`, for data-parallel training) and averages the threads' copies when they
/// meet: steps that landed on whichever worker was free updated different copies, which lost
/// updates and made the saved statistics depend on the machine's load. The other workers run
/// the broadcast's empty share and are free to steal at once.
///
/// `f` must not wait for other work on the pool (a channel fed by a thread that uses the pool):
/// with one worker that would never end.
pub fn on_workers<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let f = std::sync::Mutex::new(Some(f));
    let take = || f.lock().unwrap_or_else(std::sync::PoisonError::into_inner).take();
    let ran = rayon::broadcast(|worker| if worker.index() == 0 { take().map(|f| f()) } else { None });
    // Every worker takes its share of a broadcast, so `f` ran on worker 0; were it not so, it
    // would still be here, and run on this thread.
    ran.into_iter()
        .flatten()
        .next()
        .or_else(|| take().map(|f| f()))
        .expect("`f` runs exactly once, on worker 0 or here")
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

#[cfg(test)]
mod tests {
    use std::thread::{self, ThreadId};
    use std::time::Duration;

    use super::on_workers;

    /// Two steps at once from two threads: queued to the pool as plain jobs they would run on two
    /// workers; here both run on the same one, as every step of a run must.
    #[test]
    fn every_call_runs_on_the_same_worker() {
        let on_worker = || {
            on_workers(|| {
                thread::sleep(Duration::from_millis(30));
                (thread::current().id(), rayon::current_thread_index())
            })
        };
        let calls: Vec<(ThreadId, Option<usize>)> = thread::scope(|s| {
            let threads: Vec<_> = (0..2).map(|_| s.spawn(on_worker)).collect();
            threads
                .into_iter()
                .map(|t| t.join().unwrap())
                .chain([on_worker()])
                .collect()
        });
        assert!(calls.iter().all(|&c| c == (calls[0].0, Some(0))), "{calls:?}");
    }
}
