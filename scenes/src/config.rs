//! Scene configuration: every generator parameter, read from TOML. Unknown keys are errors (a
//! typo must not silently fall back to a default), and every error names the file. The embedded
//! `scenes/configs/` files are the only source of default values: they list every key, and a
//! config file is read as a layer over the one of its `kind` ([`crate::layers`]); the code holds
//! no default of its own.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::class::SemanticClass;
use crate::error::{Result, SceneError};
use crate::layers::{Layers, fill_spanned};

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
#[serde(deny_unknown_fields)]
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

/// The ego car's body in the vehicle frame (origin on the ground below the rear axle). The
/// defaults keep WoodScape's nominal camera positions just outside the body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

/// User assets (glTF 2.0 or OBJ) that add to or replace the built-in procedural ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

    /// The embedded defaults of `kind` as a table: its own file, and the other generator's
    /// section (which a scene of `kind` does not use) from the other kind's file. Every key of
    /// the config, each written in one file only.
    fn defaults_table(kind: SceneKind) -> toml::de::DeTable<'static> {
        let (own, other, section) = match kind {
            SceneKind::ParkingLot => (DEFAULT_PARKING_LOT_TOML, DEFAULT_STREET_TOML, "street"),
            SceneKind::Street => (DEFAULT_STREET_TOML, DEFAULT_PARKING_LOT_TOML, "parking_lot"),
        };
        let parse = |text| {
            toml::de::DeTable::parse(text)
                .expect("embedded config parses")
                .into_inner()
        };
        let mut table = parse(own);
        let rest = parse(other)
            .into_iter()
            .filter(|(k, _)| k.get_ref() == section)
            .collect();
        fill_spanned(&mut table, rest);
        table
    }

    /// The typed config of a TOML text over the embedded defaults of the `kind` it names (the
    /// parking lot's where it names none); errors carry spans into `text`. Not validated.
    fn parse_over_defaults(text: &str) -> std::result::Result<SceneConfig, toml::de::Error> {
        let mut table = toml::de::DeTable::parse(text)?;
        let kind = table
            .get_ref()
            .get("kind")
            .and_then(|v| v.get_ref().as_str())
            .and_then(|k| SceneKind::deserialize(toml::Value::String(k.to_owned())).ok())
            .unwrap_or_default();
        fill_spanned(table.get_mut(), Self::defaults_table(kind));
        SceneConfig::deserialize(toml::de::Deserializer::from(table))
    }

    /// Parses TOML over the embedded defaults of its kind; `origin` names the text in errors,
    /// which give the line, column and key path.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<SceneConfig> {
        let mut c = Self::parse_over_defaults(text).map_err(|e| toml_error(text, origin, &e))?;
        c.source = Some(origin.to_path_buf());
        c.validate()?;
        Ok(c)
    }

    /// A config from a base text (a built-in default or the user's scene file) with override
    /// keys on top, as a dataset config's `[scene.<kind>]` table gives them: tables merge key by
    /// key, any other value replaces the base's. Every error names where the offending key was
    /// written: `overrides_origin` and `{overrides_prefix}.{key}` for keys that the overrides set,
    /// else `base_origin` (with the line in the base text) and the key. Never a line of a merged
    /// text that the user has not seen.
    pub fn from_layers(
        base_text: &str,
        base_origin: &Path,
        overrides: &toml::Table,
        overrides_origin: &Path,
        overrides_prefix: &str,
    ) -> Result<SceneConfig> {
        if overrides.is_empty() {
            return Self::from_toml_str(base_text, base_origin);
        }
        // The base alone must parse; its own errors are on its own lines.
        const BASE: &str = "base";
        const OVERRIDES: &str = "overrides";
        let mut layers = Layers::new();
        layers.push(
            toml::from_str(base_text).map_err(|e| toml_error(base_text, base_origin, &e))?,
            BASE,
        );
        Self::parse_over_defaults(base_text).map_err(|e| toml_error(base_text, base_origin, &e))?;
        layers.push(overrides.clone(), OVERRIDES);
        let set: Vec<&str> = layers.set_by(OVERRIDES).collect();
        let full = |key: &str| {
            if overrides_prefix.is_empty() {
                key.to_string()
            } else {
                format!("{overrides_prefix}.{key}")
            }
        };
        let by_overrides = |key: &str| {
            set.iter().any(|p| {
                *p == key
                    || key.starts_with(&format!("{p}."))
                    || key.starts_with(&format!("{p}["))
                    || p.starts_with(&format!("{key}."))
            })
        };
        let blame = |key: &str, message: &str| -> SceneError {
            if by_overrides(key) {
                let message = match message.strip_prefix(key) {
                    Some(rest) if !key.is_empty() => format!("{}{rest}", full(key)),
                    _ => format!("`{}`: {message}", full(key)),
                };
                SceneError::config(overrides_origin, message)
            } else {
                let at = key_line(base_text, key)
                    .map(|l| format!("line {l}: "))
                    .unwrap_or_default();
                SceneError::config(base_origin, format!("{at}{message}"))
            }
        };
        let text = toml::to_string(&layers.table).map_err(|e| SceneError::config(overrides_origin, e.to_string()))?;
        let mut c = Self::parse_over_defaults(&text).map_err(|e| {
            let key = e.span().and_then(|s| key_path_at(&text, s)).unwrap_or_default();
            blame(&key, e.message().trim_end())
        })?;
        c.source = Some(base_origin.to_path_buf());
        c.check().map_err(|(key, message)| blame(&key, &message))?;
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

    /// Checks ranges, names and sizes; called by every constructor and by `generate`. Quick: it
    /// bounds every count, size and the scene's total size before anything is generated, so that
    /// no config can exhaust memory or time (the bounds are in `docs/scenes.md`).
    pub fn validate(&self) -> Result<()> {
        self.check()
            .map_err(|(_, message)| SceneError::config(self.origin(), message))
    }

    /// `validate`, with the dotted key path each problem is about: `Err((key, message))`.
    fn check(&self) -> std::result::Result<(), (String, String)> {
        type Check = std::result::Result<(), (String, String)>;
        let pos = |name: &str, v: f64, max: f64| -> Check {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else if v.is_finite() && v > max {
                fail(name, format!("{name} must be at most {max}, got {v}"))
            } else {
                fail(name, format!("{name} must be a positive number, got {v}"))
            }
        };
        let nonneg = |name: &str, v: f64, max: f64| -> Check {
            if v.is_finite() && (0.0..=max).contains(&v) {
                Ok(())
            } else if v.is_finite() && v > max {
                fail(name, format!("{name} must be at most {max}, got {v}"))
            } else {
                fail(name, format!("{name} must be ≥ 0, got {v}"))
            }
        };
        let range = |name: &str, r: Range| -> Check {
            if r[0].is_finite() && r[1].is_finite() && r[0] <= r[1] {
                Ok(())
            } else {
                fail(name, format!("{name} must be [min, max] with min ≤ max, got {r:?}"))
            }
        };
        let colors = |name: &str, c: &[Rgb]| -> Check {
            if c.is_empty() {
                return fail(name, format!("{name} must list at least one colour"));
            }
            if c.len() > limits::MAX_COLOURS {
                return fail(
                    name,
                    format!("{name} lists {} colours; at most {}", c.len(), limits::MAX_COLOURS),
                );
            }
            if c.iter().flatten().any(|v| !(0.0..=1.0).contains(v)) {
                return fail(name, format!("{name}: colour components must be in [0, 1]"));
            }
            Ok(())
        };
        let fraction = |name: &str, v: f64| -> Check {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                fail(name, format!("{name} must be in [0, 1], got {v}"))
            }
        };
        let count = |name: &str, v: u32, max: u32| -> Check {
            if v <= max {
                Ok(())
            } else {
                fail(name, format!("{name} must be at most {max}, got {v}"))
            }
        };
        let pos_range = |name: &str, r: Range, max: f64| -> Check {
            range(name, r)?;
            pos(name, r[0], max)?;
            pos(name, r[1], max)
        };
        let nonneg_range = |name: &str, r: Range, max: f64| -> Check {
            range(name, r)?;
            nonneg(name, r[0], max)?;
            nonneg(name, r[1], max)
        };
        let storeys = |name: &str, s: [u32; 2]| -> Check {
            if s[0] == 0 || s[0] > s[1] {
                return fail(name, format!("{name} must be [min, max] with 1 ≤ min ≤ max"));
            }
            count(name, s[1], limits::MAX_STOREYS)
        };
        use limits::*;

        pos("duration", self.duration, MAX_DURATION)?;
        for (n, v) in [
            ("texture_size", self.texture_size),
            ("ground_texture_size", self.ground_texture_size),
        ] {
            if !(16..=4096).contains(&v) {
                return fail(n, "texture_size and ground_texture_size must be in 16..=4096".into());
            }
        }
        let l = &self.lighting;
        range("lighting.sun_elevation_deg", l.sun_elevation_deg)?;
        if l.sun_elevation_deg[0] < 0.0 || l.sun_elevation_deg[1] > 90.0 {
            return fail(
                "lighting.sun_elevation_deg",
                "lighting.sun_elevation_deg must lie in [0, 90]".into(),
            );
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
            pos(n, v, MAX_EGO_SIZE)?;
        }
        if e.wheelbase >= e.front || 2.0 * e.wheel_radius >= e.height {
            let key = if e.wheelbase >= e.front {
                "ego.wheelbase"
            } else {
                "ego.wheel_radius"
            };
            return fail(
                key,
                "ego: wheelbase must be shorter than front, wheels lower than the body".into(),
            );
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
            pos_range(n, r, MAX_ACTOR_SIZE)?;
        }
        if a.vehicle_styles.is_empty() {
            return fail(
                "actors.vehicle_styles",
                "actors.vehicle_styles must list at least one style".into(),
            );
        }
        if a.vehicle_styles.len() > MAX_COLOURS {
            return fail(
                "actors.vehicle_styles",
                format!(
                    "actors.vehicle_styles lists {} styles; at most {MAX_COLOURS}",
                    a.vehicle_styles.len()
                ),
            );
        }
        for s in &a.vehicle_styles {
            if !["sedan", "hatchback", "suv", "van"].contains(&s.as_str()) {
                return fail(
                    "actors.vehicle_styles",
                    format!("actors.vehicle_styles: unknown style `{s}` (sedan, hatchback, suv, van)"),
                );
            }
        }
        colors("actors.vehicle_colors", &a.vehicle_colors)?;
        colors("actors.clothing_colors", &a.clothing_colors)?;
        colors("actors.skin_colors", &a.skin_colors)?;
        colors("actors.hair_colors", &a.hair_colors)?;
        colors("actors.bicycle_colors", &a.bicycle_colors)?;

        let p = &self.parking_lot;
        if p.aisles == 0 || p.bays_per_row < 3 {
            let key = if p.aisles == 0 {
                "parking_lot.aisles"
            } else {
                "parking_lot.bays_per_row"
            };
            return fail(key, "parking_lot: need aisles ≥ 1 and bays_per_row ≥ 3".into());
        }
        count("parking_lot.aisles", p.aisles, MAX_AISLES)?;
        count("parking_lot.bays_per_row", p.bays_per_row, MAX_BAYS_PER_ROW)?;
        for (n, v) in [
            ("parking_lot.bay_width", p.bay_width),
            ("parking_lot.bay_depth", p.bay_depth),
            ("parking_lot.aisle_width", p.aisle_width),
            ("parking_lot.perimeter_width", p.perimeter_width),
            ("parking_lot.line_width", p.line_width),
            ("parking_lot.kerb_height", p.kerb_height),
            ("parking_lot.kerb_width", p.kerb_width),
            ("parking_lot.sidewalk_width", p.sidewalk_width),
        ] {
            pos(n, v, MAX_WIDTH)?;
        }
        for (n, v) in [
            ("parking_lot.ego_speed", p.ego_speed),
            ("parking_lot.ego_turn_speed", p.ego_turn_speed),
            ("parking_lot.ego_deceleration", p.ego_deceleration),
        ] {
            pos(n, v, MAX_SPEED)?;
        }
        pos("parking_lot.ego_turn_radius", p.ego_turn_radius, MAX_WIDTH)?;
        nonneg("parking_lot.ego_hold", p.ego_hold, MAX_DURATION)?;
        fraction("parking_lot.occupancy", p.occupancy)?;
        if p.ego_turn_speed > p.ego_speed {
            return fail(
                "parking_lot.ego_turn_speed",
                "parking_lot.ego_turn_speed must not exceed parking_lot.ego_speed".into(),
            );
        }
        if !["buildings", "hedges", "mixed"].contains(&p.border.as_str()) {
            return fail(
                "parking_lot.border",
                format!(
                    "parking_lot.border must be \"buildings\", \"hedges\" or \"mixed\", got \"{}\"",
                    p.border
                ),
            );
        }
        storeys("parking_lot.building_storeys", p.building_storeys)?;
        for (n, v) in [
            ("parking_lot.pedestrians", p.pedestrians),
            ("parking_lot.cyclists", p.cyclists),
            ("parking_lot.motorcyclists", p.motorcyclists),
            ("parking_lot.moving_vehicles", p.moving_vehicles),
            ("parking_lot.light_poles", p.light_poles),
            ("parking_lot.signs", p.signs),
            ("parking_lot.trees", p.trees),
        ] {
            count(n, v, MAX_COUNT)?;
        }

        let s = &self.street;
        if s.lanes_per_direction == 0 {
            return fail(
                "street.lanes_per_direction",
                "street.lanes_per_direction must be ≥ 1".into(),
            );
        }
        count("street.lanes_per_direction", s.lanes_per_direction, MAX_LANES)?;
        pos("street.length", s.length, MAX_STREET_LENGTH)?;
        for (n, v) in [
            ("street.lane_width", s.lane_width),
            ("street.sidewalk_width", s.sidewalk_width),
            ("street.kerb_height", s.kerb_height),
            ("street.kerb_width", s.kerb_width),
            ("street.line_width", s.line_width),
            ("street.dash_length", s.dash_length),
            ("street.dash_gap", s.dash_gap),
        ] {
            pos(n, v, MAX_WIDTH)?;
        }
        pos("street.ego_speed", s.ego_speed, MAX_SPEED)?;
        pos("street.ego_acceleration", s.ego_acceleration, MAX_SPEED)?;
        nonneg("street.parking_lane_width", s.parking_lane_width, MAX_WIDTH)?;
        nonneg("street.bike_lane_width", s.bike_lane_width, MAX_WIDTH)?;
        nonneg("street.ego_start_speed", s.ego_start_speed, MAX_SPEED)?;
        fraction("street.parked_density", s.parked_density)?;
        nonneg_range("street.vehicle_speed", s.vehicle_speed, MAX_SPEED)?;
        nonneg_range("street.building_gap", s.building_gap, MAX_WIDTH)?;
        storeys("street.building_storeys", s.building_storeys)?;
        if s.length < 60.0 {
            return fail("street.length", "street.length must be at least 60 m".into());
        }
        for (n, v) in [
            ("street.moving_vehicles", s.moving_vehicles),
            ("street.pedestrians", s.pedestrians),
            ("street.cyclists", s.cyclists),
            ("street.motorcyclists", s.motorcyclists),
            ("street.signs", s.signs),
            ("street.trees", s.trees),
            ("street.light_poles", s.light_poles),
        ] {
            count(n, v, MAX_COUNT)?;
        }
        count("street.crosswalks", s.crosswalks, MAX_CROSSWALKS)?;

        for c in &self.assets.replace_builtin {
            self.class(c, "assets.replace_builtin")
                .map_err(|e| ("assets.replace_builtin".to_string(), strip_origin(e)))?;
        }
        for (i, f) in self.assets.files.iter().enumerate() {
            let key = format!("assets.files[{i}]");
            self.class(&f.class, &format!("assets.files entry `{}`", f.path.display()))
                .map_err(|e| (format!("{key}.class"), strip_origin(e)))?;
            pos("assets.files.scale", f.scale, MAX_ASSET_SCALE).map_err(|(_, m)| (format!("{key}.scale"), m))?;
            if !f.yaw_deg.is_finite() {
                return fail(
                    &format!("{key}.yaw_deg"),
                    format!("assets.files.yaw_deg must be a finite number, got {}", f.yaw_deg),
                );
            }
        }
        for (i, p) in self.assets.patterns.iter().enumerate() {
            self.class(&p.class, &format!("assets.patterns entry `{}`", p.pattern))
                .map_err(|e| (format!("assets.patterns[{i}].class"), strip_origin(e)))?;
        }
        self.check_totals()
    }

    /// Upper estimates of what the generator of `kind` makes: instances, triangles, and the
    /// work of its placement loops; each bounded, naming the keys that drive it.
    fn check_totals(&self) -> std::result::Result<(), (String, String)> {
        use limits::*;
        // Triangles per built-in asset, rounded up from the largest measured in the default
        // scenes (vehicle ≈ 630, person ≈ 370, rider ≈ 380 + bicycle ≈ 910, pole ≈ 130,
        // sign ≈ 100 + post, tree ≈ 520).
        const VEHICLE: f64 = 1000.0;
        const PERSON: f64 = 600.0;
        const RIDER_ON_CYCLE: f64 = 2000.0;
        const POLE: f64 = 250.0;
        const SIGN: f64 = 250.0;
        const TREE: f64 = 1000.0;
        let cells = |x: f64, y: f64| ((x / 50.0).ceil().max(1.0)) * ((y / 50.0).ceil().max(1.0)) * 2.0;
        let actor_tris = |vehicles: f64, persons: f64, riders: f64, poles: f64, signs: f64, trees: f64| {
            vehicles * VEHICLE + persons * PERSON + riders * RIDER_ON_CYCLE + poles * POLE + signs * SIGN + trees * TREE
        };
        let (instances, triangles, keys, work): (f64, f64, &str, Option<(f64, &str)>) = match self.kind {
            SceneKind::ParkingLot => {
                let p = &self.parking_lot;
                let (n, bays) = (p.aisles as f64, p.bays_per_row as f64);
                let x_len = bays * p.bay_width + 2.0 * p.perimeter_width;
                let y_len = n * (2.0 * p.bay_depth + p.aisle_width) + 2.0 * p.perimeter_width;
                let side = x_len.max(y_len) + 2.0 * (p.kerb_width + p.sidewalk_width);
                let buildings = 4.0 * (side / 8.0 + 2.0);
                let parked = 2.0 * n * bays;
                let (vehicles, persons, riders) = (
                    parked + p.moving_vehicles as f64 + 1.0,
                    p.pedestrians as f64,
                    (p.cyclists + p.motorcyclists) as f64,
                );
                let (poles, signs, trees) = (p.light_poles as f64, p.signs as f64, p.trees as f64);
                let instances =
                    12.0 + 2.0 * n + buildings + vehicles + persons + 2.0 * riders + poles + 2.0 * signs + trees;
                let actor_tris = actor_tris(vehicles, persons, riders, poles, signs, trees);
                let triangles = cells(440.0, 440.0)
                    + cells(x_len, y_len)
                    + 2.0 * n * (bays + 2.0) * 2.0
                    + buildings * 12.0
                    + 8.0 * cells(side, 50.0)
                    + actor_tris;
                let furniture = (p.light_poles + p.signs + p.trees) as f64;
                let work = (p.pedestrians as f64 * 2.0 * n * bays).max(furniture * furniture * 50.0);
                (
                    instances,
                    triangles,
                    "parking_lot.aisles, parking_lot.bays_per_row and the counts in [parking_lot]",
                    Some((
                        work,
                        "parking_lot.pedestrians × parking_lot.aisles × parking_lot.bays_per_row, or (parking_lot.light_poles + parking_lot.signs + parking_lot.trees)²",
                    )),
                )
            }
            SceneKind::Street => {
                let s = &self.street;
                let n = s.lanes_per_direction as f64;
                let w = n * s.lane_width + s.bike_lane_width + s.parking_lane_width;
                let len = s.length;
                let buildings = 2.0 * ((len + 20.0) / 8.0 + 2.0);
                let parked = if s.parking_lane_width > 0.0 {
                    2.0 * (len / 6.0 + 1.0)
                } else {
                    0.0
                };
                let cross = s.crosswalks as f64;
                let (vehicles, persons, riders) = (
                    parked + s.moving_vehicles as f64 + 1.0,
                    s.pedestrians as f64,
                    (s.cyclists + s.motorcyclists) as f64,
                );
                let (poles, signs, trees) = (s.light_poles as f64, s.signs as f64 + 2.0 * cross, s.trees as f64);
                let instances =
                    10.0 + cross + buildings + vehicles + persons + 2.0 * riders + poles + 2.0 * signs + trees;
                let actor_tris = actor_tris(vehicles, persons, riders, poles, signs, trees);
                let dashed_lines = if n <= 1.0 { 1.0 } else { 2.0 * (n - 1.0) };
                let dashes = dashed_lines * (len / (s.dash_length + s.dash_gap) + 1.0);
                let solid = (2.0 + 4.0) * (cells(len, 1.0) + cross);
                let ticks = if s.parking_lane_width > 0.0 {
                    2.0 * (len / 6.0 + 1.0)
                } else {
                    0.0
                };
                let zebra = cross * (2.0 * w + 1.0);
                let ground = cells(len + 240.0, len + 240.0)
                    + cells(len, 2.0 * w)
                    + 2.0 * cells(len, s.sidewalk_width)
                    + 2.0 * cells(len, s.kerb_width);
                let triangles = ground + 2.0 * (dashes + ticks + zebra) + solid * 2.0 + buildings * 12.0 + actor_tris;
                let movers = (s.moving_vehicles + s.motorcyclists + s.cyclists) as f64;
                let steps = (self.duration + 2.0) / 0.25 + 1.0;
                let furniture = (s.signs + s.light_poles + s.trees) as f64 + 2.0 * cross;
                let work = (movers * 200.0 * steps * (cross + 2.0)).max(furniture * furniture * 60.0);
                (
                    instances,
                    triangles,
                    "street.length, street.dash_length, street.dash_gap and the counts in [street]",
                    Some((
                        work,
                        "(street.moving_vehicles + street.motorcyclists + street.cyclists) × duration, or (street.signs + street.light_poles + street.trees)²",
                    )),
                )
            }
        };
        let key = match self.kind {
            SceneKind::ParkingLot => "parking_lot",
            SceneKind::Street => "street",
        };
        if instances > MAX_INSTANCES as f64 {
            return fail(
                key,
                format!(
                    "the scene would have about {instances:.0} instances, more than {MAX_INSTANCES}; reduce {keys}"
                ),
            );
        }
        if triangles > MAX_TRIANGLES as f64 {
            return fail(
                key,
                format!(
                    "the scene would have about {triangles:.0} triangles, more than {MAX_TRIANGLES}; reduce {keys}"
                ),
            );
        }
        if let Some((work, what)) = work
            && work > MAX_PLACEMENT_WORK
        {
            return fail(
                key,
                format!(
                    "placing the scene's objects would take about {work:.1e} steps (at most {MAX_PLACEMENT_WORK:.0e}); reduce {what}"
                ),
            );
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

/// One line: where (line, column, key path), then what (toml's Display spans several lines with a
/// snippet).
fn toml_error(text: &str, origin: &Path, e: &toml::de::Error) -> SceneError {
    let at = e.span().map(|s| {
        let before = &text[..s.start.min(text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.chars().count() - before.rfind('\n').map_or(0, |i| before[..=i].chars().count()) + 1;
        let key = key_path_at(text, s).map(|k| format!("`{k}`: ")).unwrap_or_default();
        format!("line {line}, column {col}: {key}")
    });
    SceneError::config(origin, format!("{}{}", at.unwrap_or_default(), e.message().trim_end()))
}

/// The dotted key path (`street.length`, `assets.files[0].class`) of the innermost key or value
/// of a TOML text whose span holds `at`.
pub(crate) fn key_path_at(text: &str, at: std::ops::Range<usize>) -> Option<String> {
    fn inside(outer: &std::ops::Range<usize>, at: &std::ops::Range<usize>) -> bool {
        outer.start <= at.start && at.end <= outer.end.max(outer.start + 1)
    }
    fn walk(v: &toml::Spanned<toml::de::DeValue>, path: String, at: &std::ops::Range<usize>) -> Option<String> {
        match v.get_ref() {
            toml::de::DeValue::Table(t) => {
                for (k, x) in t.iter() {
                    let p = if path.is_empty() {
                        k.get_ref().to_string()
                    } else {
                        format!("{path}.{}", k.get_ref())
                    };
                    if inside(&k.span(), at) {
                        return Some(p);
                    }
                    if let Some(found) = walk(x, p, at) {
                        return Some(found);
                    }
                }
            }
            toml::de::DeValue::Array(items) => {
                for (i, x) in items.iter().enumerate() {
                    if let Some(found) = walk(x, format!("{path}[{i}]"), at) {
                        return Some(found);
                    }
                }
            }
            _ => {}
        }
        (!path.is_empty() && inside(&v.span(), at)).then_some(path)
    }
    let (table, _) = toml::de::DeTable::parse_recoverable(text);
    let span = table.span();
    let root = toml::Spanned::new(span, toml::de::DeValue::Table(table.into_inner()));
    walk(&root, String::new(), &at)
}

/// The line (1-based) of a dotted key in a TOML text, if it is written there.
fn key_line(text: &str, key: &str) -> Option<usize> {
    let (table, _) = toml::de::DeTable::parse_recoverable(text);
    let mut t = table.get_ref();
    let mut span = None;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (name, indexed) = match part.split_once('[') {
            Some((name, _)) => (name, true),
            None => (*part, false),
        };
        let (k, v) = t.get_key_value(name)?;
        span = Some(k.span());
        if indexed {
            break;
        }
        match v.get_ref() {
            toml::de::DeValue::Table(inner) if i + 1 < parts.len() => t = inner,
            _ => break,
        }
    }
    span.map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
}

/// The bounds that [`SceneConfig::validate`] applies, generous for real scenes (the defaults
/// are far inside them) and tight enough that no config can exhaust memory or take minutes to
/// refuse. `docs/scenes.md` lists them.
pub mod limits {
    /// `duration`, `parking_lot.ego_hold` (s).
    pub const MAX_DURATION: f64 = 3600.0;
    /// Every `ego.*` size (m).
    pub const MAX_EGO_SIZE: f64 = 50.0;
    /// Both ends of every `actors.*` range (m or m/s).
    pub const MAX_ACTOR_SIZE: f64 = 100.0;
    /// Every width, depth, height, length of a marking and gap in `[parking_lot]` and `[street]`
    /// except `street.length` (m).
    pub const MAX_WIDTH: f64 = 1000.0;
    /// `street.length` (m).
    pub const MAX_STREET_LENGTH: f64 = 10_000.0;
    /// Every ego speed (m/s) and acceleration or deceleration (m/s²), `street.vehicle_speed`.
    pub const MAX_SPEED: f64 = 100.0;
    pub const MAX_AISLES: u32 = 100;
    pub const MAX_BAYS_PER_ROW: u32 = 1000;
    pub const MAX_LANES: u32 = 16;
    pub const MAX_STOREYS: u32 = 200;
    /// Each of pedestrians, cyclists, motorcyclists, moving_vehicles, light_poles, signs, trees.
    pub const MAX_COUNT: u32 = 10_000;
    pub const MAX_CROSSWALKS: u32 = 100;
    /// Entries of every colour list and of `actors.vehicle_styles`.
    pub const MAX_COLOURS: usize = 10_000;
    /// `assets.files[].scale`.
    pub const MAX_ASSET_SCALE: f64 = 1.0e4;
    /// Instance ids are u16 and 0 means "none".
    pub const MAX_INSTANCES: u32 = 65_535;
    /// Estimated triangles of the whole scene.
    pub const MAX_TRIANGLES: u64 = 10_000_000;
    /// Estimated steps of the generators' placement searches.
    pub const MAX_PLACEMENT_WORK: f64 = 1.0e8;
}

/// A problem of [`SceneConfig::check`]: the dotted key it is about, and what is wrong.
fn fail<T>(key: &str, message: String) -> std::result::Result<T, (String, String)> {
    Err((key.to_string(), message))
}

/// An error's message without the file name in front (the caller names the file itself).
fn strip_origin(e: SceneError) -> String {
    match e {
        SceneError::UnknownClass { name, context, .. } => {
            let known: Vec<&str> = SemanticClass::ALL.iter().map(|c| c.name()).collect();
            format!(
                "unknown semantic class `{name}` ({context}); known classes: {}",
                known.join(", ")
            )
        }
        other => other.to_string(),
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
