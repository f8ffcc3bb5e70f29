//! Scene configuration: every generator parameter, with defaults, read from TOML. Unknown keys
//! are errors (a typo must not silently fall back to a default), and every error names the file.
//! The embedded defaults in `scenes/configs/` list every key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::class::SemanticClass;
use crate::error::{Result, SceneError};

pub const DEFAULT_PARKING_LOT_TOML: &str = include_str!("../configs/parking_lot.toml");
pub const DEFAULT_STREET_TOML: &str = include_str!("../configs/street.toml");

/// An inclusive range `[min, max]` that the generator draws uniformly from.
pub type Range = [f64; 2];
/// sRGB colour, components in [0, 1].
pub type Rgb = [f64; 3];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum SceneKind {
    #[default]
    #[serde(rename = "parking-lot")]
    ParkingLot,
    #[serde(rename = "street")]
    Street,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneConfig {
    pub kind: SceneKind,
    /// Seconds of scripted ego motion (the ego keeps its last speed afterwards).
    pub duration: f64,
    /// Edge length of asset and facade textures, pixels.
    pub texture_size: u32,
    /// Edge length of ground textures (asphalt, paint, paving, grass), pixels.
    pub ground_texture_size: u32,
    pub lighting: LightingConfig,
    pub ego: EgoConfig,
    pub actors: ActorsConfig,
    pub parking_lot: ParkingLotConfig,
    pub street: StreetConfig,
    pub assets: AssetsConfig,
    /// The file this config came from: error messages name it and relative asset paths start
    /// from its folder.
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            kind: SceneKind::ParkingLot,
            duration: 8.0,
            texture_size: 256,
            ground_texture_size: 512,
            lighting: LightingConfig::default(),
            ego: EgoConfig::default(),
            actors: ActorsConfig::default(),
            parking_lot: ParkingLotConfig::default(),
            street: StreetConfig::default(),
            assets: AssetsConfig::default(),
            source: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightingConfig {
    pub sun_elevation_deg: Range,
    pub sun_azimuth_deg: Range,
    /// Sun irradiance scale (linear).
    pub sun_intensity: Range,
    /// Sky radiance scale (linear).
    pub sky_intensity: Range,
    /// Ambient as a fraction of the sky colour.
    pub ambient_fraction: Range,
    /// 0 = white sun at any elevation, 1 = strongly warm near the horizon.
    pub warmth: Range,
}

impl Default for LightingConfig {
    fn default() -> Self {
        LightingConfig {
            sun_elevation_deg: [15.0, 70.0],
            sun_azimuth_deg: [0.0, 360.0],
            sun_intensity: [2.2, 3.4],
            sky_intensity: [0.7, 1.1],
            ambient_fraction: [0.35, 0.6],
            warmth: [0.2, 1.0],
        }
    }
}

/// The ego car's body in the vehicle frame (origin on the ground below the rear axle). The
/// defaults keep WoodScape's nominal camera positions just outside the body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EgoConfig {
    /// Body front, metres ahead of the rear axle (FV camera at 3.748).
    pub front: f64,
    /// Body rear, metres behind the rear axle (RV camera at 1.068).
    pub rear: f64,
    pub width: f64,
    pub height: f64,
    pub wheelbase: f64,
    pub wheel_radius: f64,
    pub paint: Rgb,
}

impl Default for EgoConfig {
    fn default() -> Self {
        EgoConfig {
            front: 3.70,
            rear: 1.02,
            width: 1.80,
            height: 1.47,
            wheelbase: 2.70,
            wheel_radius: 0.32,
            paint: [0.55, 0.57, 0.6],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActorsConfig {
    pub vehicle_length: Range,
    pub vehicle_width: Range,
    pub vehicle_height: Range,
    /// Body styles drawn with equal odds: "sedan", "hatchback", "suv", "van".
    pub vehicle_styles: Vec<String>,
    pub vehicle_colors: Vec<Rgb>,
    pub person_height: Range,
    pub walking_speed: Range,
    pub clothing_colors: Vec<Rgb>,
    pub skin_colors: Vec<Rgb>,
    pub hair_colors: Vec<Rgb>,
    pub bicycle_colors: Vec<Rgb>,
    pub bicycle_speed: Range,
    pub motorcycle_speed: Range,
    /// Sign plate centre height above the ground.
    pub sign_height: Range,
    pub tree_height: Range,
}

impl Default for ActorsConfig {
    fn default() -> Self {
        ActorsConfig {
            vehicle_length: [3.7, 5.1],
            vehicle_width: [1.65, 1.95],
            vehicle_height: [1.38, 1.95],
            vehicle_styles: ["sedan", "hatchback", "suv", "van"].map(String::from).to_vec(),
            vehicle_colors: vec![
                [0.85, 0.85, 0.85],
                [0.08, 0.08, 0.09],
                [0.55, 0.56, 0.58],
                [0.62, 0.08, 0.07],
                [0.10, 0.20, 0.45],
                [0.75, 0.75, 0.72],
                [0.25, 0.28, 0.30],
                [0.15, 0.32, 0.18],
                [0.80, 0.55, 0.10],
                [0.35, 0.20, 0.12],
            ],
            person_height: [1.55, 1.95],
            walking_speed: [0.9, 1.6],
            clothing_colors: vec![
                [0.10, 0.12, 0.25],
                [0.70, 0.10, 0.10],
                [0.85, 0.85, 0.82],
                [0.15, 0.15, 0.15],
                [0.20, 0.40, 0.20],
                [0.80, 0.65, 0.30],
                [0.35, 0.45, 0.65],
                [0.55, 0.30, 0.50],
            ],
            skin_colors: vec![
                [0.93, 0.76, 0.64],
                [0.80, 0.60, 0.45],
                [0.55, 0.38, 0.26],
                [0.35, 0.23, 0.16],
            ],
            hair_colors: vec![
                [0.08, 0.06, 0.05],
                [0.30, 0.20, 0.10],
                [0.70, 0.55, 0.30],
                [0.55, 0.55, 0.55],
            ],
            bicycle_colors: vec![
                [0.70, 0.10, 0.10],
                [0.10, 0.30, 0.60],
                [0.10, 0.10, 0.10],
                [0.85, 0.85, 0.85],
                [0.20, 0.55, 0.30],
            ],
            bicycle_speed: [3.0, 5.5],
            motorcycle_speed: [6.0, 11.0],
            sign_height: [2.0, 2.5],
            tree_height: [4.5, 9.0],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParkingLotConfig {
    /// Aisles run along +x; each has a row of bays on both sides.
    pub aisles: u32,
    pub bays_per_row: u32,
    pub bay_width: f64,
    pub bay_depth: f64,
    pub aisle_width: f64,
    /// Width of the driving lane around the block of bays.
    pub perimeter_width: f64,
    /// Fraction of bays with a parked vehicle.
    pub occupancy: f64,
    pub line_width: f64,
    pub kerb_height: f64,
    pub kerb_width: f64,
    /// Width of the sidewalk strip between the kerb and the border.
    pub sidewalk_width: f64,
    /// "buildings", "hedges" or "mixed".
    pub border: String,
    pub pedestrians: u32,
    pub cyclists: u32,
    pub motorcyclists: u32,
    pub moving_vehicles: u32,
    pub light_poles: u32,
    pub signs: u32,
    pub trees: u32,
    pub building_storeys: [u32; 2],
    pub ego_speed: f64,
    pub ego_turn_speed: f64,
    pub ego_deceleration: f64,
    pub ego_turn_radius: f64,
    /// Seconds the ego stands in its bay at the end of the drive.
    pub ego_hold: f64,
}

impl Default for ParkingLotConfig {
    fn default() -> Self {
        ParkingLotConfig {
            aisles: 2,
            bays_per_row: 14,
            bay_width: 2.6,
            bay_depth: 5.0,
            aisle_width: 7.0,
            perimeter_width: 6.5,
            occupancy: 0.75,
            line_width: 0.12,
            kerb_height: 0.14,
            kerb_width: 0.18,
            sidewalk_width: 3.0,
            border: "mixed".into(),
            pedestrians: 8,
            cyclists: 1,
            motorcyclists: 1,
            moving_vehicles: 1,
            light_poles: 6,
            signs: 4,
            trees: 8,
            building_storeys: [1, 4],
            ego_speed: 3.0,
            ego_turn_speed: 1.8,
            ego_deceleration: 0.8,
            ego_turn_radius: 4.5,
            ego_hold: 1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StreetConfig {
    /// Street length along x, centred on the origin.
    pub length: f64,
    pub lanes_per_direction: u32,
    pub lane_width: f64,
    /// Parking lane along each kerb (0 for none).
    pub parking_lane_width: f64,
    /// Bike lane between the traffic lanes and the parking lane (0 for none: cyclists then ride
    /// at the edge of the outer lane).
    pub bike_lane_width: f64,
    pub sidewalk_width: f64,
    pub kerb_height: f64,
    pub kerb_width: f64,
    pub line_width: f64,
    pub dash_length: f64,
    pub dash_gap: f64,
    /// Probability that a parking slot holds a vehicle.
    pub parked_density: f64,
    pub moving_vehicles: u32,
    pub vehicle_speed: Range,
    pub pedestrians: u32,
    pub cyclists: u32,
    pub motorcyclists: u32,
    pub signs: u32,
    pub trees: u32,
    pub light_poles: u32,
    pub crosswalks: u32,
    pub building_storeys: [u32; 2],
    /// Gap between neighbouring buildings.
    pub building_gap: Range,
    pub ego_start_speed: f64,
    pub ego_speed: f64,
    pub ego_acceleration: f64,
}

impl Default for StreetConfig {
    fn default() -> Self {
        StreetConfig {
            length: 200.0,
            lanes_per_direction: 1,
            lane_width: 3.5,
            parking_lane_width: 2.3,
            bike_lane_width: 1.5,
            sidewalk_width: 3.5,
            kerb_height: 0.15,
            kerb_width: 0.2,
            line_width: 0.15,
            dash_length: 3.0,
            dash_gap: 6.0,
            parked_density: 0.6,
            moving_vehicles: 4,
            vehicle_speed: [6.0, 11.0],
            pedestrians: 10,
            cyclists: 2,
            motorcyclists: 2,
            signs: 6,
            trees: 10,
            light_poles: 6,
            crosswalks: 1,
            building_storeys: [2, 6],
            building_gap: [0.0, 4.0],
            ego_start_speed: 5.0,
            ego_speed: 8.0,
            ego_acceleration: 1.0,
        }
    }
}

/// User assets (glTF 2.0 or OBJ) that add to or replace the built-in procedural ones.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AssetsConfig {
    /// Folder holding the files; relative to the config file's folder. Empty: no user assets.
    pub folder: Option<PathBuf>,
    /// Classes whose built-in assets are not used at all when user assets of that class exist
    /// (e.g. ["vehicles"]); other classes mix built-in and user assets.
    pub replace_builtin: Vec<String>,
    pub files: Vec<AssetFile>,
    /// Name patterns (`*` and `?` wildcards, case-insensitive) that give nodes or meshes inside
    /// imported files their class, tried in order; a node's `extras` {"class": …} wins.
    pub patterns: Vec<ClassPattern>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssetFile {
    /// File (relative to `folder`); `*` and `?` in the file name pick every matching file.
    pub path: PathBuf,
    /// Semantic class of the asset (and the role it plays: vehicles are parked or driven,
    /// persons walk, bicycles and motorcycles get a rider, traffic signs stand on poles, void
    /// assets stand at the roadside).
    pub class: String,
    /// Uniform scale to metres.
    #[serde(default = "one")]
    pub scale: f64,
    /// Extra rotation about z (degrees) so that the asset faces +x.
    #[serde(default)]
    pub yaw_deg: f64,
    /// The file is z-up already (OBJ exports from some tools); glTF is y-up by its spec.
    #[serde(default)]
    pub z_up: bool,
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassPattern {
    pub pattern: String,
    pub class: String,
}

impl SceneConfig {
    pub fn default_parking_lot() -> SceneConfig {
        Self::embedded(SceneKind::ParkingLot)
    }

    pub fn default_street() -> SceneConfig {
        Self::embedded(SceneKind::Street)
    }

    pub fn default_for(kind: SceneKind) -> SceneConfig {
        Self::embedded(kind)
    }

    fn embedded(kind: SceneKind) -> SceneConfig {
        let (text, label) = match kind {
            SceneKind::ParkingLot => (DEFAULT_PARKING_LOT_TOML, "<embedded parking_lot.toml>"),
            SceneKind::Street => (DEFAULT_STREET_TOML, "<embedded street.toml>"),
        };
        // The embedded files are part of the crate and covered by the tests.
        let mut c = Self::from_toml_str(text, Path::new(label)).expect("embedded config parses");
        c.source = None;
        c
    }

    /// Parses TOML; `origin` names the text in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<SceneConfig> {
        let mut c: SceneConfig = toml::from_str(text).map_err(|e| {
            // One line: where, then what (toml's Display spans several lines with a snippet).
            let at = e.span().map(|s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("line {line}, column {col}: ")
            });
            SceneError::config(origin, format!("{}{}", at.unwrap_or_default(), e.message().trim_end()))
        })?;
        c.source = Some(origin.to_path_buf());
        c.validate()?;
        Ok(c)
    }

    pub fn from_file(path: impl AsRef<Path>) -> Result<SceneConfig> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::io(path, e))?;
        Self::from_toml_str(&text, path)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    fn origin(&self) -> PathBuf {
        self.source.clone().unwrap_or_else(|| PathBuf::from("<scene config>"))
    }

    /// Folder that relative asset paths start from.
    pub fn asset_folder(&self) -> Option<PathBuf> {
        let folder = self.assets.folder.as_ref()?;
        if folder.as_os_str().is_empty() {
            return None;
        }
        if folder.is_absolute() {
            return Some(folder.clone());
        }
        let base = self
            .source
            .as_ref()
            .filter(|p| p.is_file())
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .unwrap_or_default();
        Some(base.join(folder))
    }

    /// Resolves a class name from the config, with an error naming the config file.
    pub fn class(&self, name: &str, context: &str) -> Result<SemanticClass> {
        SemanticClass::from_name(name).ok_or_else(|| SceneError::UnknownClass {
            path: self.origin(),
            name: name.to_string(),
            context: context.to_string(),
        })
    }

    /// Checks ranges and names; called by every constructor and by `generate`.
    pub fn validate(&self) -> Result<()> {
        let err = |m: String| Err(SceneError::config(self.origin(), m));
        let pos = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                err(format!("{name} must be a positive number, got {v}"))
            }
        };
        let nonneg = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                err(format!("{name} must be ≥ 0, got {v}"))
            }
        };
        let range = |name: &str, r: Range| -> Result<()> {
            if r[0].is_finite() && r[1].is_finite() && r[0] <= r[1] {
                Ok(())
            } else {
                err(format!("{name} must be [min, max] with min ≤ max, got {r:?}"))
            }
        };
        let colors = |name: &str, c: &[Rgb]| -> Result<()> {
            if c.is_empty() {
                return err(format!("{name} must list at least one colour"));
            }
            if c.iter().flatten().any(|v| !(0.0..=1.0).contains(v)) {
                return err(format!("{name}: colour components must be in [0, 1]"));
            }
            Ok(())
        };
        let fraction = |name: &str, v: f64| -> Result<()> {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                err(format!("{name} must be in [0, 1], got {v}"))
            }
        };

        pos("duration", self.duration)?;
        if !(16..=4096).contains(&self.texture_size) || !(16..=4096).contains(&self.ground_texture_size) {
            return err("texture_size and ground_texture_size must be in 16..=4096".into());
        }
        let l = &self.lighting;
        range("lighting.sun_elevation_deg", l.sun_elevation_deg)?;
        if l.sun_elevation_deg[0] < 0.0 || l.sun_elevation_deg[1] > 90.0 {
            return err("lighting.sun_elevation_deg must lie in [0, 90]".into());
        }
        range("lighting.sun_azimuth_deg", l.sun_azimuth_deg)?;
        range("lighting.sun_intensity", l.sun_intensity)?;
        range("lighting.sky_intensity", l.sky_intensity)?;
        range("lighting.ambient_fraction", l.ambient_fraction)?;
        range("lighting.warmth", l.warmth)?;

        let e = &self.ego;
        for (n, v) in [
            ("ego.front", e.front),
            ("ego.rear", e.rear),
            ("ego.width", e.width),
            ("ego.height", e.height),
            ("ego.wheelbase", e.wheelbase),
            ("ego.wheel_radius", e.wheel_radius),
        ] {
            pos(n, v)?;
        }
        if e.wheelbase >= e.front || 2.0 * e.wheel_radius >= e.height {
            return err("ego: wheelbase must be shorter than front, wheels lower than the body".into());
        }
        colors("ego.paint", std::slice::from_ref(&e.paint))?;

        let a = &self.actors;
        for (n, r) in [
            ("actors.vehicle_length", a.vehicle_length),
            ("actors.vehicle_width", a.vehicle_width),
            ("actors.vehicle_height", a.vehicle_height),
            ("actors.person_height", a.person_height),
            ("actors.walking_speed", a.walking_speed),
            ("actors.bicycle_speed", a.bicycle_speed),
            ("actors.motorcycle_speed", a.motorcycle_speed),
            ("actors.sign_height", a.sign_height),
            ("actors.tree_height", a.tree_height),
        ] {
            range(n, r)?;
            pos(n, r[0])?;
        }
        if a.vehicle_styles.is_empty() {
            return err("actors.vehicle_styles must list at least one style".into());
        }
        for s in &a.vehicle_styles {
            if !["sedan", "hatchback", "suv", "van"].contains(&s.as_str()) {
                return err(format!(
                    "actors.vehicle_styles: unknown style `{s}` (sedan, hatchback, suv, van)"
                ));
            }
        }
        colors("actors.vehicle_colors", &a.vehicle_colors)?;
        colors("actors.clothing_colors", &a.clothing_colors)?;
        colors("actors.skin_colors", &a.skin_colors)?;
        colors("actors.hair_colors", &a.hair_colors)?;
        colors("actors.bicycle_colors", &a.bicycle_colors)?;

        let p = &self.parking_lot;
        if p.aisles == 0 || p.bays_per_row < 3 {
            return err("parking_lot: need aisles ≥ 1 and bays_per_row ≥ 3".into());
        }
        for (n, v) in [
            ("parking_lot.bay_width", p.bay_width),
            ("parking_lot.bay_depth", p.bay_depth),
            ("parking_lot.aisle_width", p.aisle_width),
            ("parking_lot.perimeter_width", p.perimeter_width),
            ("parking_lot.line_width", p.line_width),
            ("parking_lot.kerb_height", p.kerb_height),
            ("parking_lot.kerb_width", p.kerb_width),
            ("parking_lot.sidewalk_width", p.sidewalk_width),
            ("parking_lot.ego_speed", p.ego_speed),
            ("parking_lot.ego_turn_speed", p.ego_turn_speed),
            ("parking_lot.ego_deceleration", p.ego_deceleration),
            ("parking_lot.ego_turn_radius", p.ego_turn_radius),
        ] {
            pos(n, v)?;
        }
        nonneg("parking_lot.ego_hold", p.ego_hold)?;
        fraction("parking_lot.occupancy", p.occupancy)?;
        if p.ego_turn_speed > p.ego_speed {
            return err("parking_lot.ego_turn_speed must not exceed parking_lot.ego_speed".into());
        }
        if !["buildings", "hedges", "mixed"].contains(&p.border.as_str()) {
            return err(format!(
                "parking_lot.border must be \"buildings\", \"hedges\" or \"mixed\", got \"{}\"",
                p.border
            ));
        }
        if p.building_storeys[0] == 0 || p.building_storeys[0] > p.building_storeys[1] {
            return err("parking_lot.building_storeys must be [min, max] with 1 ≤ min ≤ max".into());
        }

        let s = &self.street;
        if s.lanes_per_direction == 0 {
            return err("street.lanes_per_direction must be ≥ 1".into());
        }
        for (n, v) in [
            ("street.length", s.length),
            ("street.lane_width", s.lane_width),
            ("street.sidewalk_width", s.sidewalk_width),
            ("street.kerb_height", s.kerb_height),
            ("street.kerb_width", s.kerb_width),
            ("street.line_width", s.line_width),
            ("street.dash_length", s.dash_length),
            ("street.dash_gap", s.dash_gap),
            ("street.ego_speed", s.ego_speed),
            ("street.ego_acceleration", s.ego_acceleration),
        ] {
            pos(n, v)?;
        }
        nonneg("street.parking_lane_width", s.parking_lane_width)?;
        nonneg("street.bike_lane_width", s.bike_lane_width)?;
        nonneg("street.ego_start_speed", s.ego_start_speed)?;
        fraction("street.parked_density", s.parked_density)?;
        range("street.vehicle_speed", s.vehicle_speed)?;
        range("street.building_gap", s.building_gap)?;
        nonneg("street.building_gap", s.building_gap[0])?;
        if s.building_storeys[0] == 0 || s.building_storeys[0] > s.building_storeys[1] {
            return err("street.building_storeys must be [min, max] with 1 ≤ min ≤ max".into());
        }
        if s.length < 60.0 {
            return err("street.length must be at least 60 m".into());
        }

        for c in &self.assets.replace_builtin {
            self.class(c, "assets.replace_builtin")?;
        }
        for f in &self.assets.files {
            self.class(&f.class, &format!("assets.files entry `{}`", f.path.display()))?;
            pos("assets.files.scale", f.scale)?;
        }
        for p in &self.assets.patterns {
            self.class(&p.class, &format!("assets.patterns entry `{}`", p.pattern))?;
        }
        Ok(())
    }

    /// The class mapping by name pattern, resolved.
    pub fn class_patterns(&self) -> Result<Vec<(String, SemanticClass)>> {
        self.assets
            .patterns
            .iter()
            .map(|p| Ok((p.pattern.clone(), self.class(&p.class, "assets.patterns")?)))
            .collect()
    }
}

/// `*` and `?` wildcards, ASCII case-insensitive.
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.to_lowercase().chars().collect();
    let n: Vec<char> = name.to_lowercase().chars().collect();
    let (mut pi, mut ni) = (0, 0);
    let (mut star, mut mark) = (None, 0);
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = ni;
            pi += 1;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ni = mark;
        } else {
            return false;
        }
    }
    while pi < p.len() && p[pi] == '*' {
        pi += 1;
    }
    pi == p.len()
}
