//! Where training samples come from. A trainer asks for the samples of one step at a time, and
//! element j of step s is a function of (seed, s, j) alone, so that a resumed run continues the
//! very stream it left. Two sources give the same [`Sample`] type, so everything after this seam
//! is shared:
//!
//! - [`DiskSource`]: a dataset's images, read into memory once, in a seeded order of epochs;
//! - `online::OnlineSource` (feature `render`): images rendered while training runs, a fresh lens
//!   for every one.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use rayon::prelude::*;

use crate::error::{DatasetError, Result};
use crate::reader::{Dataset, Entry, LoadOptions, Sample};

/// A stream of training samples indexed by step.
pub trait SampleSource: Send {
    /// The `batch_size` samples of training step `step`, in batch order.
    fn batch(&mut self, step: usize, batch_size: usize) -> Result<Vec<Sample>>;

    /// What the samples are, in one line that is the same for the same stream: a resumed run
    /// compares it with the one it started with.
    fn describe(&self) -> String;

    /// No batch at or after `step` will be asked for, so a source that works ahead can stop there.
    fn end_at(&mut self, _step: usize) {}
}

/// The order in which a fixed set of n samples is visited: batch element j of step s is the
/// (s·b + j)-th sample of an endless sequence of seeded permutations, one per epoch.
pub fn batch_indices(seed: u64, step: usize, batch_size: usize, n: usize) -> Vec<usize> {
    (0..batch_size)
        .map(|j| {
            let i = step * batch_size + j;
            let (epoch, pos) = (i / n, i % n);
            permutation(seed, epoch as u64, n)[pos]
        })
        .collect()
}

fn permutation(seed: u64, epoch: u64, n: usize) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(epoch);
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    p
}

/// The images of a dataset, held in memory as read (8-bit RGB, so that a thousand images at
/// 256×192 take about 150 MB with their ground truth).
pub struct DiskSource {
    description: String,
    samples: Vec<Sample>,
    seed: u64,
}

impl DiskSource {
    /// Reads `entries` of `dataset` (in parallel) as `options` asks.
    pub fn load(dataset: &Dataset, entries: &[&Entry], options: &LoadOptions, seed: u64) -> Result<DiskSource> {
        let samples = entries
            .par_iter()
            .map(|e| dataset.load(e, options))
            .collect::<Result<Vec<Sample>>>()?;
        Ok(DiskSource {
            description: format!("disk:{}", dataset.layout.root.display()),
            samples,
            seed,
        })
    }

    /// Keeps the samples for which `keep` holds; returns how many were left out.
    pub fn retain(&mut self, keep: impl FnMut(&Sample) -> bool) -> usize {
        let before = self.samples.len();
        self.samples.retain(keep);
        before - self.samples.len()
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

impl SampleSource for DiskSource {
    fn batch(&mut self, step: usize, batch_size: usize) -> Result<Vec<Sample>> {
        if self.samples.is_empty() {
            return Err(DatasetError::Invalid(format!(
                "{}: no samples to train on",
                self.description
            )));
        }
        Ok(batch_indices(self.seed, step, batch_size, self.samples.len())
            .into_iter()
            .map(|i| self.samples[i].clone())
            .collect())
    }

    fn describe(&self) -> String {
        self.description.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_order_is_a_seeded_sequence_of_permutations() {
        let n = 10;
        let epoch0: Vec<usize> = (0..5).flat_map(|s| batch_indices(3, s, 2, n)).collect();
        let mut sorted = epoch0.clone();
        sorted.sort();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>(), "one epoch visits every image once");
        assert_eq!(batch_indices(3, 7, 2, n), batch_indices(3, 7, 2, n));
        assert_ne!(
            epoch0,
            (0..5).flat_map(|s| batch_indices(4, s, 2, n)).collect::<Vec<_>>()
        );
    }
}
