//! The four WoodScape mounting poses and a rig of four (pose, lens) pairs.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::calibration::{Calibration, Extrinsic};
use crate::camera::Camera;
use crate::pose::Pose;

/// WoodScape's camera names, in its order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum CameraName {
    FV,
    MVL,
    MVR,
    RV,
}

impl CameraName {
    pub const ALL: [CameraName; 4] = [CameraName::FV, CameraName::MVL, CameraName::MVR, CameraName::RV];

    pub fn as_str(self) -> &'static str {
        match self {
            CameraName::FV => "FV",
            CameraName::MVL => "MVL",
            CameraName::MVR => "MVR",
            CameraName::RV => "RV",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for CameraName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for CameraName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        CameraName::ALL
            .into_iter()
            .find(|c| c.as_str().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown camera `{s}`; expected FV, MVL, MVR or RV"))
    }
}

/// How a camera is turned on the car: WoodScape's quaternion, or angles that are easier to
/// write by hand.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum Orientation {
    /// Camera → vehicle rotation, (x, y, z, w).
    Quaternion { quaternion: [f64; 4] },
    /// Optical axis at `yaw_deg` from vehicle +x towards +y (left), tilted `pitch_down_deg`
    /// below the horizon, then rolled `roll_deg` about the optical axis (clockwise as seen from
    /// behind the camera, i.e. the right-hand rule about the viewing direction).
    Angles {
        yaw_deg: f64,
        pitch_down_deg: f64,
        #[serde(default)]
        roll_deg: f64,
    },
}

impl Orientation {
    pub fn rotation(&self) -> DQuat {
        match *self {
            Orientation::Quaternion { quaternion: q } => DQuat::from_xyzw(q[0], q[1], q[2], q[3]).normalize(),
            Orientation::Angles {
                yaw_deg,
                pitch_down_deg,
                roll_deg,
            } => {
                let (yaw, pitch, roll) = (yaw_deg.to_radians(), pitch_down_deg.to_radians(), roll_deg.to_radians());
                let forward = DVec3::new(pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), -pitch.sin());
                let right = DQuat::from_axis_angle(forward, roll) * DVec3::new(yaw.sin(), -yaw.cos(), 0.0);
                Pose::looking(DVec3::ZERO, forward, right).rotation
            }
        }
    }
}

/// Where one camera sits on the car and where it looks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// Vehicle frame, metres.
    pub translation: [f64; 3],
    pub orientation: Orientation,
}

impl Mount {
    /// WoodScape's nominal mounting positions (docs/DESIGN.md). FV's orientation is WoodScape's
    /// published front.json (forward, about 23° down); the others are nominal angles: the mirror
    /// cameras look sideways and steeply down, the rear camera back and down.
    pub fn nominal(name: CameraName) -> Mount {
        let angles = |yaw_deg, pitch_down_deg| Orientation::Angles {
            yaw_deg,
            pitch_down_deg,
            roll_deg: 0.0,
        };
        match name {
            CameraName::FV => Mount {
                translation: [3.7484, 0.0, 0.66017],
                orientation: Orientation::Quaternion {
                    quaternion: [0.5942, -0.5879, 0.3873, -0.3890],
                },
            },
            CameraName::MVL => Mount {
                translation: [1.9446, 0.9573, 0.95874],
                orientation: angles(90.0, 50.0),
            },
            CameraName::MVR => Mount {
                translation: [1.9446, -0.9573, 0.97305],
                orientation: angles(-90.0, 50.0),
            },
            CameraName::RV => Mount {
                translation: [-1.0678, 0.0545, 0.93039],
                orientation: angles(180.0, 30.0),
            },
        }
    }

    /// Camera → vehicle.
    pub fn pose(&self) -> Pose {
        Pose::new(self.orientation.rotation(), DVec3::from(self.translation))
    }
}

/// The four mounts of a rig, each configurable.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mounts {
    #[serde(rename = "FV")]
    pub fv: Mount,
    #[serde(rename = "MVL")]
    pub mvl: Mount,
    #[serde(rename = "MVR")]
    pub mvr: Mount,
    #[serde(rename = "RV")]
    pub rv: Mount,
}

impl Default for Mounts {
    fn default() -> Self {
        Mounts {
            fv: Mount::nominal(CameraName::FV),
            mvl: Mount::nominal(CameraName::MVL),
            mvr: Mount::nominal(CameraName::MVR),
            rv: Mount::nominal(CameraName::RV),
        }
    }
}

impl Mounts {
    pub fn get(&self, name: CameraName) -> &Mount {
        match name {
            CameraName::FV => &self.fv,
            CameraName::MVL => &self.mvl,
            CameraName::MVR => &self.mvr,
            CameraName::RV => &self.rv,
        }
    }
}

/// One camera of a rig.
#[derive(Clone, Debug, PartialEq)]
pub struct RigCamera {
    pub camera: CameraName,
    /// Camera → vehicle.
    pub extrinsic: Pose,
    pub lens: Camera,
}

impl RigCamera {
    pub fn calibration(&self) -> Calibration {
        Calibration {
            name: self.camera.as_str().to_owned(),
            extrinsic: Extrinsic::from_pose(&self.extrinsic),
            camera: self.lens,
        }
    }
}

/// Four (pose, lens) pairs, in [`CameraName::ALL`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub cameras: Vec<RigCamera>,
}

impl Rig {
    /// `lenses` in [`CameraName::ALL`] order.
    pub fn new(mounts: &Mounts, lenses: [Camera; 4]) -> Rig {
        let cameras = CameraName::ALL
            .into_iter()
            .zip(lenses)
            .map(|(camera, lens)| RigCamera {
                camera,
                extrinsic: mounts.get(camera).pose(),
                lens,
            })
            .collect();
        Rig { cameras }
    }

    pub fn camera(&self, name: CameraName) -> Option<&RigCamera> {
        self.cameras.iter().find(|c| c.camera == name)
    }
}
