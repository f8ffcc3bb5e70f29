//! Splits by lens. The lens sets are divided per pose into *seen* sets (used by train and val)
//! and *held-out* sets (the last `held_out_per_pose` sets of each pose), which only test_unseen
//! uses, so that a test_unseen image always shows a lens that no training image shows. Val
//! sequences use seen lenses in scenes that train never shows.
//!
//! Split files list image names one a line, as WoodScape's `train.txt` does (`00012_FV.png`).

use std::path::Path;

use serde::{Deserialize, Serialize};
use svdist_camera::CameraName;

use crate::error::{DatasetError, Result};
use crate::layout::parse_image_name;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Val,
    TestUnseen,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::TestUnseen];

    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::TestUnseen => "test_unseen",
        }
    }

    /// The split file's name in the dataset root.
    pub fn file_name(self) -> String {
        format!("{}.txt", self.as_str())
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Split, String> {
        Split::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| format!("unknown split `{s}`; expected train, val or test_unseen"))
    }
}

/// Which lens sets training may see.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LensPartition {
    /// Per pose (CameraName::ALL order), the sets train and val use.
    pub seen: [Vec<usize>; 4],
    /// Per pose, the sets only test_unseen uses.
    pub held_out: [Vec<usize>; 4],
}

impl LensPartition {
    /// `poses[i]` is the pose of set i; the last `held_out_per_pose` sets of each pose are held out.
    pub fn new(poses: &[CameraName], held_out_per_pose: usize) -> LensPartition {
        let mut seen: [Vec<usize>; 4] = Default::default();
        let mut held_out: [Vec<usize>; 4] = Default::default();
        for cam in CameraName::ALL {
            let ids: Vec<usize> = (0..poses.len()).filter(|&i| poses[i] == cam).collect();
            let cut = ids.len().saturating_sub(held_out_per_pose);
            seen[cam.index()] = ids[..cut].to_vec();
            held_out[cam.index()] = ids[cut..].to_vec();
        }
        LensPartition { seen, held_out }
    }

    /// The pool a sequence of `split` draws the lens of pose `cam` from.
    pub fn pool(&self, split: Split, cam: CameraName) -> &[usize] {
        match split {
            Split::Train | Split::Val => &self.seen[cam.index()],
            Split::TestUnseen => &self.held_out[cam.index()],
        }
    }

    pub fn held_out_ids(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.held_out.iter().flatten().copied().collect();
        v.sort_unstable();
        v
    }
}

/// The split of each sequence: train first, then val, then test_unseen.
pub fn sequence_splits(train: usize, val: usize, test: usize) -> Vec<Split> {
    std::iter::repeat_n(Split::Train, train)
        .chain(std::iter::repeat_n(Split::Val, val))
        .chain(std::iter::repeat_n(Split::TestUnseen, test))
        .collect()
}

/// A split file's text: one `{name}.png` a line.
pub fn split_file_text<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names.into_iter().map(|n| format!("{n}.png\n")).collect()
}

/// Image names (without `.png`) of a split file; blank lines are skipped.
pub fn parse_split_file(text: &str, path: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if parse_image_name(line).is_none() {
            return Err(DatasetError::corrupt(
                path,
                format!("line {}: `{line}` is not an image name like 00012_FV.png", i + 1),
            ));
        }
        out.push(line.strip_suffix(".png").unwrap_or(line).to_owned());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_set_per_pose_is_held_out() {
        let poses: Vec<CameraName> = (0..12).map(|i| CameraName::ALL[i % 4]).collect();
        let p = LensPartition::new(&poses, 1);
        assert_eq!(p.held_out_ids(), vec![8, 9, 10, 11]);
        assert_eq!(p.pool(Split::Train, CameraName::MVL), &[1, 5]);
        assert_eq!(p.pool(Split::TestUnseen, CameraName::RV), &[11]);
        assert_eq!(
            sequence_splits(2, 1, 1),
            vec![Split::Train, Split::Train, Split::Val, Split::TestUnseen]
        );
        let names = parse_split_file("00001_FV.png\n\n00002_RV.png\n", Path::new("t.txt")).unwrap();
        assert_eq!(names, vec!["00001_FV", "00002_RV"]);
        let e = parse_split_file("00001_FV.png\nbanana\n", Path::new("t.txt"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.txt: line 2"), "{e}");
    }
}
