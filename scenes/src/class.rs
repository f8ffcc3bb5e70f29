//! WoodScape's semantic classes. The ids are what `gtLabels` PNGs store, so they must never be
//! renumbered.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[repr(u8)]
pub enum SemanticClass {
    /// Everything that is none of the others: buildings, vegetation, sidewalks, poles, sky, the
    /// ego car's own body.
    #[default]
    Void = 0,
    Road = 1,
    Lanemarks = 2,
    Curb = 3,
    Person = 4,
    /// A person riding a bicycle or motorcycle; the vehicle under them is its own class.
    Rider = 5,
    Vehicles = 6,
    Bicycle = 7,
    Motorcycle = 8,
    TrafficSign = 9,
}

impl SemanticClass {
    pub const ALL: [SemanticClass; 10] = [
        SemanticClass::Void,
        SemanticClass::Road,
        SemanticClass::Lanemarks,
        SemanticClass::Curb,
        SemanticClass::Person,
        SemanticClass::Rider,
        SemanticClass::Vehicles,
        SemanticClass::Bicycle,
        SemanticClass::Motorcycle,
        SemanticClass::TrafficSign,
    ];

    pub fn id(self) -> u8 {
        self as u8
    }

    pub fn from_id(id: u8) -> Option<SemanticClass> {
        Self::ALL.get(id as usize).copied()
    }

    /// WoodScape's spelling, as in its class list and label files.
    pub fn name(self) -> &'static str {
        match self {
            SemanticClass::Void => "void",
            SemanticClass::Road => "road",
            SemanticClass::Lanemarks => "lanemarks",
            SemanticClass::Curb => "curb",
            SemanticClass::Person => "person",
            SemanticClass::Rider => "rider",
            SemanticClass::Vehicles => "vehicles",
            SemanticClass::Bicycle => "bicycle",
            SemanticClass::Motorcycle => "motorcycle",
            SemanticClass::TrafficSign => "traffic_sign",
        }
    }

    /// Case-insensitive; `-` and ` ` are accepted for `_` because hand-written configs mix them.
    pub fn from_name(name: &str) -> Option<SemanticClass> {
        let norm: String = name
            .trim()
            .chars()
            .map(|c| match c {
                '-' | ' ' => '_',
                c => c.to_ascii_lowercase(),
            })
            .collect();
        Self::ALL.into_iter().find(|c| c.name() == norm)
    }

    /// WoodScape's colour map for `rgbLabels` (void black, road magenta, lanemarks red, curb green,
    /// person blue, rider white, vehicles yellow, bicycle cyan, motorcycle light blue, traffic sign
    /// teal), as in the WoodScape segmentation palette.
    pub fn rgb(self) -> [u8; 3] {
        match self {
            SemanticClass::Void => [0, 0, 0],
            SemanticClass::Road => [255, 0, 255],
            SemanticClass::Lanemarks => [255, 0, 0],
            SemanticClass::Curb => [0, 255, 0],
            SemanticClass::Person => [0, 0, 255],
            SemanticClass::Rider => [255, 255, 255],
            SemanticClass::Vehicles => [255, 255, 0],
            SemanticClass::Bicycle => [0, 255, 255],
            SemanticClass::Motorcycle => [128, 128, 255],
            SemanticClass::TrafficSign => [0, 128, 128],
        }
    }

    /// Classes that WoodScape treats as potentially moving (used for dynamic-object masking).
    pub fn is_dynamic(self) -> bool {
        matches!(
            self,
            SemanticClass::Person
                | SemanticClass::Rider
                | SemanticClass::Vehicles
                | SemanticClass::Bicycle
                | SemanticClass::Motorcycle
        )
    }
}

impl fmt::Display for SemanticClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
