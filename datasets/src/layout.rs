//! Where every file of a dataset lives (docs/DESIGN.md, "Data on disk"): WoodScape's folders and
//! names, plus distance, instances and the manifest.
//!
//! ```text
//! DATASET/
//!   manifest.json
//!   train.txt  val.txt  test_unseen.txt                 split files, one image name a line
//!   rgb_images/{frame:05}_{CAM}.png
//!   previous_images/{frame:05}_{CAM}_prev.png
//!   semantic_annotations/gtLabels/{frame:05}_{CAM}.png
//!   semantic_annotations/rgbLabels/{frame:05}_{CAM}.png
//!   distance/{frame:05}_{CAM}.exr
//!   instance_annotations/{frame:05}_{CAM}.png            16-bit instance ids
//!   instance_annotations/{frame:05}_{CAM}.json           WoodScape's polygons (crate::annotations)
//!   box_2d_annotations/{frame:05}_{CAM}.txt
//!   motion_annotations/gtLabels/{frame:05}_{CAM}.png
//!   motion_annotations/rgbLabels/{frame:05}_{CAM}.png
//!   calibration_data/calibration/{frame:05}_{CAM}.json
//!   vehicle_data/rgb_images/{frame:05}_{CAM}.json
//!   vehicle_data/previous_images/{frame:05}_{CAM}.json   (WoodScape's name: no `_prev`)
//!   optical_flow/backward/{frame:05}_{CAM}.png           with `[outputs] flow` (crate::flow)
//!   optical_flow/forward/{frame:05}_{CAM}.png
//!   scene_flow/forward/{frame:05}_{CAM}.exr
//! ```

use std::path::{Path, PathBuf};

use svdist_camera::CameraName;

pub const MANIFEST: &str = "manifest.json";

/// One kind of per-image file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FileKind {
    Rgb,
    Previous,
    GtLabels,
    RgbLabels,
    Distance,
    Instance,
    /// `instance_annotations/*.json`: WoodScape's polygons, traced from the instance map.
    InstancePolygons,
    Boxes2d,
    MotionGtLabels,
    MotionRgbLabels,
    Calibration,
    VehicleData,
    VehicleDataPrevious,
    /// Optical flow t → t − 1 (KITTI flow PNG), with `[outputs] flow`.
    FlowBackward,
    /// Optical flow t → t + 1 (KITTI flow PNG), with `[outputs] flow`.
    FlowForward,
    /// Scene flow t → t + 1 (float32 EXR), with `[outputs] flow`.
    SceneFlowForward,
}

impl FileKind {
    /// Every file an svdist dataset has per image, in the order the writer writes them.
    pub const ALL: [FileKind; 13] = [
        FileKind::Rgb,
        FileKind::Previous,
        FileKind::GtLabels,
        FileKind::RgbLabels,
        FileKind::Distance,
        FileKind::Instance,
        FileKind::InstancePolygons,
        FileKind::Boxes2d,
        FileKind::MotionGtLabels,
        FileKind::MotionRgbLabels,
        FileKind::Calibration,
        FileKind::VehicleData,
        FileKind::VehicleDataPrevious,
    ];

    /// The optional motion files (`[outputs] flow`, [`crate::flow`]); not in [`FileKind::ALL`].
    pub const FLOW: [FileKind; 3] = [
        FileKind::FlowBackward,
        FileKind::FlowForward,
        FileKind::SceneFlowForward,
    ];

    /// Folder, relative to the dataset root.
    pub fn folder(self) -> &'static str {
        match self {
            FileKind::Rgb => "rgb_images",
            FileKind::Previous => "previous_images",
            FileKind::GtLabels => "semantic_annotations/gtLabels",
            FileKind::RgbLabels => "semantic_annotations/rgbLabels",
            FileKind::Distance => "distance",
            FileKind::Instance | FileKind::InstancePolygons => "instance_annotations",
            FileKind::Boxes2d => "box_2d_annotations",
            FileKind::MotionGtLabels => "motion_annotations/gtLabels",
            FileKind::MotionRgbLabels => "motion_annotations/rgbLabels",
            FileKind::Calibration => "calibration_data/calibration",
            FileKind::VehicleData => "vehicle_data/rgb_images",
            FileKind::VehicleDataPrevious => "vehicle_data/previous_images",
            FileKind::FlowBackward => "optical_flow/backward",
            FileKind::FlowForward => "optical_flow/forward",
            FileKind::SceneFlowForward => "scene_flow/forward",
        }
    }

    pub fn file_name(self, image: &str) -> String {
        match self {
            FileKind::Previous => format!("{image}_prev.png"),
            FileKind::Distance | FileKind::SceneFlowForward => format!("{image}.exr"),
            FileKind::Calibration
            | FileKind::VehicleData
            | FileKind::VehicleDataPrevious
            | FileKind::InstancePolygons => format!("{image}.json"),
            FileKind::Boxes2d => format!("{image}.txt"),
            FileKind::Rgb
            | FileKind::GtLabels
            | FileKind::RgbLabels
            | FileKind::Instance
            | FileKind::MotionGtLabels
            | FileKind::MotionRgbLabels
            | FileKind::FlowBackward
            | FileKind::FlowForward => format!("{image}.png"),
        }
    }
}

/// The image name WoodScape uses: `{frame:05}_{CAM}`.
pub fn image_name(frame: u64, camera: CameraName) -> String {
    format!("{frame:05}_{}", camera.as_str())
}

/// Splits `00012_FV` (with or without `.png`, or `_prev.png`) into frame and camera.
pub fn parse_image_name(name: &str) -> Option<(u64, CameraName)> {
    let stem = name.strip_suffix(".png").unwrap_or(name);
    let stem = stem.strip_suffix("_prev").unwrap_or(stem);
    let (frame, cam) = stem.split_once('_')?;
    if frame.is_empty() || !frame.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((frame.parse().ok()?, cam.parse().ok()?))
}

/// The paths of one dataset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    pub root: PathBuf,
}

impl Layout {
    pub fn new(root: impl Into<PathBuf>) -> Layout {
        Layout { root: root.into() }
    }

    pub fn manifest(&self) -> PathBuf {
        self.root.join(MANIFEST)
    }

    pub fn folder(&self, kind: FileKind) -> PathBuf {
        self.root.join(kind.folder())
    }

    pub fn path(&self, kind: FileKind, frame: u64, camera: CameraName) -> PathBuf {
        self.folder(kind).join(kind.file_name(&image_name(frame, camera)))
    }

    /// Every folder the writer creates, each once (two kinds share `instance_annotations`).
    pub fn folders(&self) -> Vec<PathBuf> {
        let mut out: Vec<PathBuf> = Vec::new();
        for dir in FileKind::ALL.iter().map(|k| self.folder(*k)) {
            if !out.contains(&dir) {
                out.push(dir);
            }
        }
        out
    }

    /// The folders of the optional motion files (`[outputs] flow`).
    pub fn flow_folders(&self) -> Vec<PathBuf> {
        FileKind::FLOW.iter().map(|k| self.folder(*k)).collect()
    }

    /// Every folder a dataset may have, the optional ones too (for scans of leftovers).
    pub fn all_folders(&self) -> Vec<PathBuf> {
        let mut all = self.folders();
        all.extend(self.flow_folders());
        all
    }

    pub fn relative<'a>(&self, path: &'a Path) -> &'a Path {
        path.strip_prefix(&self.root).unwrap_or(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_woodscape() {
        let l = Layout::new("/d");
        assert_eq!(
            l.path(FileKind::Rgb, 7, CameraName::MVL),
            PathBuf::from("/d/rgb_images/00007_MVL.png")
        );
        assert_eq!(
            l.path(FileKind::Previous, 7, CameraName::RV),
            PathBuf::from("/d/previous_images/00007_RV_prev.png")
        );
        assert_eq!(
            l.path(FileKind::VehicleDataPrevious, 123456, CameraName::FV),
            PathBuf::from("/d/vehicle_data/previous_images/123456_FV.json")
        );
        assert_eq!(parse_image_name("00012_MVR.png"), Some((12, CameraName::MVR)));
        assert_eq!(parse_image_name("00012_MVR_prev.png"), Some((12, CameraName::MVR)));
        assert_eq!(parse_image_name("x_FV"), None);
    }
}
