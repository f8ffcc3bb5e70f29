//! The generate config: what dataset to make. TOML with unknown keys refused. Layers, each
//! overriding the one before: the embedded `configs/default.toml` (every key, with its default),
//! a preset (`configs/tiny.toml`), the user's file, then flags. Every error names the layer that
//! set the offending key (a file, a preset, a flag) and the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use svdist_camera::{
    CameraError, CameraName, LensRegion, LensSet, LensSpace, Mounts, Orientation, RadialPoly, Spread, sample_lens_sets,
    sample_region_lens_sets,
};
#[cfg(feature = "render")]
use svdist_renderer::RenderSettings;
use svdist_scenes::layers::lookup;
use svdist_scenes::{SceneConfig, SceneKind};

use crate::codec::Encoding;
use crate::error::{DatasetError, Result};

pub const DEFAULT_TOML: &str = include_str!("../configs/default.toml");
pub const TINY_TOML: &str = include_str!("../configs/tiny.toml");

/// WoodScape's image size, at which lenses are drawn before they are scaled to `resolution`.
pub const LENS_SIZE: (u32, u32) = (1280, 966);

/// A named starting point for a config.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Preset {
    /// `configs/default.toml`: both scene generators, twelve lens sets, 1280×966.
    #[default]
    Default,
    /// `configs/tiny.toml` over the default: seconds, for tests.
    Tiny,
}

impl Preset {
    pub const ALL: [Preset; 2] = [Preset::Default, Preset::Tiny];

    pub fn as_str(self) -> &'static str {
        match self {
            Preset::Default => "default",
            Preset::Tiny => "tiny",
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Preset> {
        Preset::ALL.into_iter().find(|p| p.as_str() == s).ok_or_else(|| {
            DatasetError::config(
                "--preset",
                "preset",
                format!("unknown preset `{s}`; expected default or tiny"),
            )
        })
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerateConfig {
    pub seed: u64,
    pub sequences: usize,
    pub frames: usize,
    pub frame_rate: f64,
    pub start_time: [f64; 2],
    pub resolution: [u32; 2],
    pub scenes: Vec<SceneKind>,
    pub lenses: LensConfig,
    pub splits: SplitConfig,
    pub render: RenderConfig,
    pub mounts: Mounts,
    pub scene: SceneOverrides,
    /// Optional outputs; left out of the manifest while all are off, so that datasets without
    /// them keep their bytes.
    #[serde(default, skip_serializing_if = "OutputsConfig::is_default")]
    pub outputs: OutputsConfig,
    /// How the PNG and EXR files are compressed (lossless); left out of the manifest at its
    /// default, like `outputs`.
    #[serde(default, skip_serializing_if = "Encoding::is_default")]
    pub encoding: Encoding,
    /// Where the config was read from; not part of the dataset.
    #[serde(skip)]
    pub source: Source,
}

/// The file a config was read from: errors name it, and relative paths in it start from its
/// folder. Two configs with the same keys are equal wherever they came from.
#[derive(Clone, Debug, Default)]
pub struct Source {
    pub file: Option<String>,
    pub base_dir: Option<PathBuf>,
}

impl PartialEq for Source {
    fn eq(&self, _: &Source) -> bool {
        true
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LensConfig {
    pub count: usize,
    pub spread: SpreadSpec,
    /// Draw the lens sets from this region of `space` (train, interpolation, extrapolation)
    /// instead of around the nominal lens by `spread`: the lens-diversity experiment's datasets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<LensRegion>,
    /// The partition of lens space that `region` names; the default where absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub space: Option<LensSpace>,
}

/// The lens every set is drawn around: WoodScape's front lens, at [`LENS_SIZE`].
pub fn nominal_lens() -> RadialPoly {
    let mut nominal = RadialPoly::WOODSCAPE_FRONT;
    (nominal.width, nominal.height) = LENS_SIZE;
    nominal
}

/// A named spread or explicit numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum SpreadSpec {
    Preset(String),
    Custom(Spread),
}

/// By hand rather than `untagged`, whose error ("did not match any variant") hides what is
/// wrong inside a table.
impl<'de> Deserialize<'de> for SpreadSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(name) => Ok(SpreadSpec::Preset(name)),
            toml::Value::Table(t) => Spread::deserialize(t).map(SpreadSpec::Custom).map_err(D::Error::custom),
            other => Err(D::Error::custom(format!(
                "expected \"woodscape\", \"wide\", \"omnidet\" or a table of spreads, got {other}"
            ))),
        }
    }
}

impl SpreadSpec {
    pub fn resolve(&self) -> Option<Spread> {
        match self {
            SpreadSpec::Preset(name) => Spread::preset(name),
            SpreadSpec::Custom(s) => Some(*s),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitConfig {
    pub held_out_per_pose: usize,
    pub val_fraction: f64,
    pub test_unseen_fraction: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderConfig {
    pub color_samples: u32,
    pub oversampling: f64,
    pub max_face_size: u32,
    pub near: f64,
}

#[cfg(feature = "render")]
impl RenderConfig {
    pub fn settings(&self) -> RenderSettings {
        RenderSettings {
            oversampling: self.oversampling,
            max_face_size: self.max_face_size,
            color_samples: self.color_samples,
            near: self.near,
        }
    }
}

/// Files beyond WoodScape's, off by default.
#[derive(Clone, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputsConfig {
    /// Optical flow t → t ± 1 and scene flow t → t + 1 ([`crate::flow`]).
    #[serde(default)]
    pub flow: bool,
}

impl OutputsConfig {
    pub fn is_default(&self) -> bool {
        *self == OutputsConfig::default()
    }
}

/// Per scene kind, keys that override the built-in scene config (or `file = "..."` to start
/// from another file).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneOverrides {
    #[serde(rename = "parking-lot", default)]
    pub parking_lot: toml::Table,
    #[serde(default)]
    pub street: toml::Table,
}

/// Flags that override the config (the CLI's `--seed --sequences --frames --resolution
/// --spread`). Counts are signed so that a negative value gets a message, not a parse error.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    pub seed: Option<u64>,
    pub sequences: Option<i64>,
    pub frames: Option<i64>,
    /// `WxH`, e.g. `640x483`.
    pub resolution: Option<String>,
    /// `woodscape`, `wide` or `omnidet`.
    pub spread: Option<String>,
}

/// Frames per second: slower than one a quarter-hour or faster than a kilohertz camera is no
/// surround-view sequence, and at the limits consecutive timestamps stay whole distinct
/// microseconds.
const FRAME_RATE: std::ops::RangeInclusive<f64> = 1e-3..=1e3;
/// Latest start of a sequence, seconds: times stay exact to well under a microsecond in f64.
const MAX_START_TIME: f64 = 1e6;
/// Longest sequence, seconds.
const MAX_SEQUENCE_SECONDS: f64 = 1e6;
/// Frames in one dataset: the manifest lists each, so this bounds its size (about 200 bytes a
/// frame) and the planner's memory.
const MAX_FRAMES: u64 = 1 << 20;
/// The near plane, metres: the renderer's own range is wider; nearer than 0.1 mm or beyond 10 m
/// is a typo in a dataset config.
const NEAR: std::ops::RangeInclusive<f64> = 1e-4..=10.0;
const MAX_OVERSAMPLING: f64 = 16.0;
/// A camera further than this from the vehicle origin is not mounted on it.
const MAX_MOUNT_OFFSET: f64 = 100.0;
/// As the calibration reader allows.
const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

/// Keys whose tables replace, rather than merge with, the value below them.
const REPLACED_WHOLE: [&str; 2] = ["orientation", "spread"];

/// The layers of a config and which layer set each key ([`svdist_scenes::layers`]), with errors
/// as [`DatasetError`]s that name the layer.
struct Layers(svdist_scenes::layers::Layers);

impl std::ops::Deref for Layers {
    type Target = svdist_scenes::layers::Layers;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl std::ops::DerefMut for Layers {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.0
    }
}

impl Layers {
    fn new() -> Layers {
        Layers(svdist_scenes::layers::Layers::replacing_whole(&REPLACED_WHOLE))
    }

    fn push_text(&mut self, text: &str, origin: &str) -> Result<()> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                format!("line {line}: ")
            });
            DatasetError::Config {
                origin: origin.to_owned(),
                message: format!("{}{}", at.unwrap_or_default(), e.message().trim_end()),
            }
        })?;
        self.push(table, origin);
        Ok(())
    }

    /// The layer that set `key` (or the nearest enclosing table).
    fn origin(&self, key: &str) -> String {
        self.0.origin(key).unwrap_or("config").to_owned()
    }

    fn err(&self, key: &str, problem: impl Into<String>) -> DatasetError {
        DatasetError::config(self.origin(key), key, problem)
    }
}

/// The typed config from the merged layers; an error names the key and the layer that set it.
fn typed<T: serde::de::DeserializeOwned>(l: &Layers) -> Result<T> {
    serde_path_to_error::deserialize(toml::Value::Table(l.table.clone())).map_err(|e| {
        let key = e.path().to_string();
        let message = e.into_inner().message().trim_end().to_owned();
        if key == "." || key.is_empty() {
            return DatasetError::Config {
                origin: l.origin(""),
                message,
            };
        }
        l.err(&key, message)
    })
}

impl Default for GenerateConfig {
    fn default() -> Self {
        GenerateConfig::load(Preset::Default, None, &Overrides::default())
            .expect("the embedded default config is valid")
    }
}

impl GenerateConfig {
    pub fn preset(preset: Preset) -> GenerateConfig {
        GenerateConfig::load(preset, None, &Overrides::default()).expect("the embedded presets are valid")
    }

    /// The config from a preset, an optional file over it, and flags over both; validated.
    pub fn load(preset: Preset, file: Option<&Path>, overrides: &Overrides) -> Result<GenerateConfig> {
        let text = match file {
            Some(path) => Some(std::fs::read_to_string(path).map_err(|e| DatasetError::read(path, e))?),
            None => None,
        };
        let origin = file.map(|p| p.display().to_string());
        let base_dir = file.and_then(|p| p.parent()).map(Path::to_path_buf);
        Self::layered(preset, text.as_deref().zip(origin.as_deref()), base_dir, overrides)
    }

    /// Like [`GenerateConfig::load`] with the file's text given; `origin` names it in errors.
    pub fn from_toml_str(preset: Preset, text: &str, origin: &str) -> Result<GenerateConfig> {
        Self::layered(preset, Some((text, origin)), None, &Overrides::default())
    }

    fn layered(
        preset: Preset,
        file: Option<(&str, &str)>,
        base_dir: Option<PathBuf>,
        overrides: &Overrides,
    ) -> Result<GenerateConfig> {
        let mut layers = Layers::new();
        layers.push_text(DEFAULT_TOML, "<embedded default.toml>")?;
        if preset == Preset::Tiny {
            layers.push_text(TINY_TOML, "preset tiny")?;
        }
        if let Some((text, origin)) = file {
            layers.push_text(text, origin)?;
        }
        apply_overrides(&mut layers, overrides)?;
        check_integers(&layers)?;
        let mut config: GenerateConfig = typed(&layers)?;
        config.source = Source {
            file: file.map(|(_, origin)| origin.to_owned()),
            base_dir,
        };
        config.check(&layers)?;
        Ok(config)
    }

    /// Re-validates a config built in code (the checks `load` makes).
    pub fn validate(&self) -> Result<()> {
        let mut layers = Layers::new();
        let table = toml::Table::try_from(self).map_err(|e| DatasetError::Invalid(format!("config: {e}")))?;
        layers.push(table, "config");
        check_integers(&layers)?;
        self.check(&layers)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    pub fn width(&self) -> u32 {
        self.resolution[0]
    }

    pub fn height(&self) -> u32 {
        self.resolution[1]
    }

    pub fn spread(&self) -> Result<Spread> {
        self.lenses.spread.resolve().ok_or_else(|| {
            DatasetError::config(
                "config",
                "lenses.spread",
                "unknown spread; expected \"woodscape\", \"wide\", \"omnidet\" or a table",
            )
        })
    }

    /// The partition of lens space the lens keys name.
    pub fn lens_space(&self) -> LensSpace {
        self.lenses.space.unwrap_or_default()
    }

    /// The lens sets at [`LENS_SIZE`]: from `lenses.region` of `lenses.space` where set, else
    /// around the nominal lens by `spread`.
    pub fn draw_lens_sets(&self, spread: &Spread) -> std::result::Result<Vec<LensSet>, CameraError> {
        match self.lenses.region {
            Some(region) => sample_region_lens_sets(
                self.lenses.count,
                &self.lens_space(),
                region,
                self.seed,
                &nominal_lens(),
            ),
            None => sample_lens_sets(self.lenses.count, spread, self.seed, &nominal_lens()),
        }
    }

    /// Sequence counts per split: (train, val, test_unseen).
    pub fn split_counts(&self) -> (usize, usize, usize) {
        let n = self.sequences;
        let val = (n as f64 * self.splits.val_fraction).round() as usize;
        let test = (n as f64 * self.splits.test_unseen_fraction).round() as usize;
        (n.saturating_sub(val + test), val, test)
    }

    /// The scene config that sequences of `kind` use: the built-in one, or `file`, with the
    /// override keys on top.
    pub fn scene_config(&self, kind: SceneKind) -> Result<SceneConfig> {
        let (table, name) = match kind {
            SceneKind::ParkingLot => (&self.scene.parking_lot, "parking-lot"),
            SceneKind::Street => (&self.scene.street, "street"),
        };
        let mut overrides = table.clone();
        let (base_text, base_origin, file_dir) = match overrides.remove("file") {
            Some(toml::Value::String(f)) => {
                let path = match &self.source.base_dir {
                    Some(dir) if Path::new(&f).is_relative() => dir.join(&f),
                    _ => PathBuf::from(&f),
                };
                let text = std::fs::read_to_string(&path).map_err(|e| DatasetError::read(&path, e))?;
                let dir = path.parent().map(Path::to_path_buf);
                (text, path, dir)
            }
            Some(other) => {
                return Err(DatasetError::config(
                    self.origin(),
                    format!("scene.{name}.file"),
                    format!("must be a path string, got {other}"),
                ));
            }
            None => (
                match kind {
                    SceneKind::ParkingLot => svdist_scenes::config::DEFAULT_PARKING_LOT_TOML,
                    SceneKind::Street => svdist_scenes::config::DEFAULT_STREET_TOML,
                }
                .to_owned(),
                PathBuf::from(format!("<built-in {name} scene config>")),
                None,
            ),
        };
        let folder_overridden = lookup(&overrides, "assets.folder").is_some();
        let mut c = SceneConfig::from_layers(
            &base_text,
            &base_origin,
            &overrides,
            Path::new(&self.origin()),
            &format!("scene.{name}"),
        )?;
        // A relative asset folder starts from the file that names it: the dataset config for
        // `[scene.<kind>.assets] folder`, the scene config file for its own.
        let base = if folder_overridden {
            self.source.base_dir.clone()
        } else {
            file_dir
        };
        if let (Some(folder), Some(base)) = (&c.assets.folder, base)
            && folder.is_relative()
            && !folder.as_os_str().is_empty()
        {
            c.assets.folder = Some(base.join(folder));
        }
        self.check_scene_kind(c, kind, name)
    }

    /// The file this config was read from, for errors about keys that only it can set.
    fn origin(&self) -> String {
        self.source.file.clone().unwrap_or_else(|| "config".into())
    }

    fn check_scene_kind(&self, mut c: SceneConfig, kind: SceneKind, name: &str) -> Result<SceneConfig> {
        if c.kind != kind {
            return Err(DatasetError::config(
                "config",
                format!("scene.{name}"),
                format!(
                    "describes a scene of another kind ({:?}); it must be a {name} config",
                    c.kind
                ),
            ));
        }
        c.source = None;
        Ok(c)
    }

    fn check(&self, l: &Layers) -> Result<()> {
        if !(self.frame_rate.is_finite() && FRAME_RATE.contains(&self.frame_rate)) {
            return Err(l.err(
                "frame_rate",
                format!(
                    "must be {} to {} frames per second, got {}",
                    FRAME_RATE.start(),
                    FRAME_RATE.end(),
                    self.frame_rate
                ),
            ));
        }
        let [t0, t1] = self.start_time;
        if !(t0.is_finite() && t1.is_finite() && t0 >= 0.0 && t1 >= t0 && t1 <= MAX_START_TIME) {
            return Err(l.err(
                "start_time",
                format!("must be [min, max] seconds with 0 ≤ min ≤ max ≤ {MAX_START_TIME:e}, got [{t0}, {t1}]"),
            ));
        }
        let duration = self.frames as f64 / self.frame_rate;
        if duration > MAX_SEQUENCE_SECONDS {
            return Err(l.err(
                "frames",
                format!(
                    "{} frames at {} frames per second last {duration:e} s, more than the {MAX_SEQUENCE_SECONDS:e} s \
                     a sequence may span",
                    self.frames, self.frame_rate
                ),
            ));
        }
        let total = self.sequences as u64 * self.frames as u64;
        if total > MAX_FRAMES {
            return Err(l.err(
                "sequences",
                format!(
                    "{} sequences of {} frames are {total} frames, more than the {MAX_FRAMES} a dataset may hold \
                     (its manifest lists every frame)",
                    self.sequences, self.frames
                ),
            ));
        }
        self.check_mounts(l)?;
        if self.scenes.is_empty() {
            return Err(l.err(
                "scenes",
                "must name at least one scene kind (\"parking-lot\", \"street\")",
            ));
        }
        let s = &self.splits;
        for (key, v) in [
            ("splits.val_fraction", s.val_fraction),
            ("splits.test_unseen_fraction", s.test_unseen_fraction),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(l.err(key, format!("must be a fraction in [0, 1), got {v}")));
            }
        }
        let per_pose = self.lenses.count / 4;
        if per_pose < s.held_out_per_pose + 1 {
            return Err(l.err(
                "lenses.count",
                format!(
                    "{} lens sets give {per_pose} per pose, too few to hold out {} per pose and keep one for training",
                    self.lenses.count, s.held_out_per_pose
                ),
            ));
        }
        let (train, _, test) = self.split_counts();
        if test > 0 && s.held_out_per_pose == 0 {
            return Err(l.err(
                "splits.held_out_per_pose",
                "is 0, so test_unseen has no lenses; set it ≥ 1 or test_unseen_fraction = 0",
            ));
        }
        if train == 0 {
            return Err(l.err(
                "sequences",
                format!(
                    "{} sequences leave none for train after val ({}) and test_unseen ({})",
                    self.sequences, s.val_fraction, s.test_unseen_fraction
                ),
            ));
        }
        let r = &self.render;
        if !(r.oversampling.is_finite() && r.oversampling > 0.0 && r.oversampling <= MAX_OVERSAMPLING) {
            return Err(l.err(
                "render.oversampling",
                format!(
                    "must be a positive number up to {MAX_OVERSAMPLING}, got {}",
                    r.oversampling
                ),
            ));
        }
        if !(r.near.is_finite() && NEAR.contains(&r.near)) {
            return Err(l.err(
                "render.near",
                format!("must be {} to {} metres, got {}", NEAR.start(), NEAR.end(), r.near),
            ));
        }
        let spread = self.lenses.spread.resolve().ok_or_else(|| {
            l.err(
                "lenses.spread",
                format!(
                    "unknown spread {:?}; expected \"woodscape\", \"wide\", \"omnidet\" or a table",
                    self.lenses.spread
                ),
            )
        })?;
        let key = if self.lenses.region.is_some() {
            "lenses.space"
        } else {
            "lenses.spread"
        };
        let lenses = self
            .draw_lens_sets(&spread)
            .map_err(|e| l.err(key, format!("{}: {}", e.field, e.problem)))?;
        let (w, h) = (self.width(), self.height());
        for set in &lenses {
            set.lens.resized(w, h).map_err(|e| {
                l.err(
                    "resolution",
                    format!("lens set {} does not scale to {w}×{h}: {e}", set.id),
                )
            })?;
        }
        for kind in self.unique_scene_kinds() {
            self.scene_config(kind)?;
        }
        Ok(())
    }

    /// The checks a calibration file's extrinsic gets, so that what the manifest and the
    /// calibrations record is always what a reader accepts.
    fn check_mounts(&self, l: &Layers) -> Result<()> {
        for name in CameraName::ALL {
            let mount = self.mounts.get(name);
            let key = |field: &str| format!("mounts.{name}.{field}");
            if mount
                .translation
                .iter()
                .any(|t| !t.is_finite() || t.abs() > MAX_MOUNT_OFFSET)
            {
                return Err(l.err(
                    &key("translation"),
                    format!(
                        "must be [x, y, z] metres on the vehicle, each within ±{MAX_MOUNT_OFFSET}, got {:?}",
                        mount.translation
                    ),
                ));
            }
            match mount.orientation {
                Orientation::Quaternion { quaternion: q } => {
                    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                    if !(norm.is_finite() && (norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE) {
                        return Err(l.err(
                            &key("orientation.quaternion"),
                            format!(
                                "must be a unit quaternion (x, y, z, w), norm within 1 % of 1, got {q:?} (norm {norm})"
                            ),
                        ));
                    }
                }
                Orientation::Angles {
                    yaw_deg,
                    pitch_down_deg,
                    roll_deg,
                } => {
                    for (field, v) in [
                        ("yaw_deg", yaw_deg),
                        ("pitch_down_deg", pitch_down_deg),
                        ("roll_deg", roll_deg),
                    ] {
                        if !(v.is_finite() && v.abs() <= 360.0) {
                            return Err(l.err(
                                &key(&format!("orientation.{field}")),
                                format!("must be degrees within ±360, got {v}"),
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The scene kinds in use, each once, in first-use order.
    pub fn unique_scene_kinds(&self) -> Vec<SceneKind> {
        let mut out = Vec::new();
        for k in &self.scenes {
            if !out.contains(k) {
                out.push(*k);
            }
        }
        out
    }
}

fn apply_overrides(layers: &mut Layers, o: &Overrides) -> Result<()> {
    if let Some(seed) = o.seed {
        let v = i64::try_from(seed).map_err(|_| DatasetError::config("--seed", "seed", "must be below 2^63"))?;
        layers.set("seed", toml::Value::Integer(v), "--seed");
    }
    if let Some(n) = o.sequences {
        layers.set("sequences", toml::Value::Integer(n), "--sequences");
    }
    if let Some(n) = o.frames {
        layers.set("frames", toml::Value::Integer(n), "--frames");
    }
    if let Some(r) = &o.resolution {
        let bad = || {
            DatasetError::config(
                "--resolution",
                "resolution",
                format!("expected WIDTHxHEIGHT in pixels, e.g. 640x483, got `{r}`"),
            )
        };
        let (w, h) = r.split_once(['x', 'X', '×']).ok_or_else(bad)?;
        let w: i64 = w.trim().parse().map_err(|_| bad())?;
        let h: i64 = h.trim().parse().map_err(|_| bad())?;
        layers.set(
            "resolution",
            toml::Value::Array(vec![toml::Value::Integer(w), toml::Value::Integer(h)]),
            "--resolution",
        );
    }
    if let Some(s) = &o.spread {
        if Spread::preset(s).is_none() {
            return Err(DatasetError::config(
                "--spread",
                "lenses.spread",
                format!("unknown spread `{s}`; expected woodscape, wide or omnidet"),
            ));
        }
        layers.set("lenses.spread", toml::Value::String(s.clone()), "--spread");
    }
    Ok(())
}

/// Whole numbers are checked before the typed parse, so that `frames = -3` or `resolution =
/// [0, 242]` get a message that names the key and the rule rather than a type error.
fn check_integers(l: &Layers) -> Result<()> {
    let rules: [(&str, i64, i64, &str); 7] = [
        ("seed", 0, i64::MAX, "a seed ≥ 0"),
        ("sequences", 1, 1 << 24, "at least 1 sequence"),
        (
            "frames",
            2,
            1 << 24,
            "at least 2 frames per sequence (every training frame needs t−1 and t+1)",
        ),
        ("lenses.count", 4, 4096, "at least 4 lens sets (one per pose)"),
        ("splits.held_out_per_pose", 0, 1024, "a count ≥ 0"),
        ("render.color_samples", 1, 16, "1 to 16 colour samples"),
        ("render.max_face_size", 16, 1 << 16, "a face size of at least 16 texels"),
    ];
    for (key, min, max, rule) in rules {
        if let Some(v) = lookup(&l.table, key) {
            check_int(l, key, v, min, max, rule)?;
        }
    }
    if let Some(v) = lookup(&l.table, "resolution") {
        let items = v
            .as_array()
            .filter(|a| a.len() == 2)
            .ok_or_else(|| l.err("resolution", format!("must be [width, height] in pixels, got {v}")))?;
        for (item, what) in items.iter().zip(["width", "height"]) {
            check_int(
                l,
                "resolution",
                item,
                8,
                16384,
                &format!("a {what} of 8 to 16384 pixels"),
            )?;
        }
    }
    Ok(())
}

fn check_int(l: &Layers, key: &str, v: &toml::Value, min: i64, max: i64, rule: &str) -> Result<()> {
    match v.as_integer() {
        Some(n) if (min..=max).contains(&n) => Ok(()),
        Some(n) if n < min => Err(l.err(key, format!("must be {rule}, got {n}"))),
        Some(n) => Err(l.err(key, format!("must be at most {max} ({rule}), got {n}"))),
        None => Err(l.err(key, format!("must be a whole number ({rule}), got {v}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_configs_parse_and_match_the_code_defaults() {
        let d = GenerateConfig::default();
        assert_eq!(d.resolution, [1280, 966]);
        assert_eq!(d.lenses.count, 12);
        assert_eq!(d.scenes, vec![SceneKind::ParkingLot, SceneKind::Street]);
        assert_eq!(
            d.mounts,
            Mounts::default(),
            "default.toml's mounts are WoodScape's nominal ones"
        );
        let t = GenerateConfig::preset(Preset::Tiny);
        assert_eq!((t.sequences, t.frames, t.resolution), (3, 3, [320, 242]));
        assert_eq!(t.lenses.count, 12);
        assert_eq!(t.split_counts(), (1, 1, 1));
        assert_eq!(t.scene_config(SceneKind::Street).unwrap().texture_size, 64);
        assert_eq!(
            d.scene_config(SceneKind::Street).unwrap(),
            SceneConfig::default_street()
        );
    }

    #[test]
    fn errors_name_the_layer_and_the_key() {
        let e = GenerateConfig::from_toml_str(Preset::Tiny, "frames = 0\n", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("my.toml: `frames`: must be at least 2"), "{e}");
        let e = GenerateConfig::from_toml_str(Preset::Default, "resolution = [-320, 242]\n", "r.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.toml: `resolution`") && e.contains("-320"), "{e}");
        let e = GenerateConfig::from_toml_str(Preset::Default, "framez = 3\n", "k.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("k.toml") && e.contains("framez"), "{e}");
        let e = GenerateConfig::from_toml_str(Preset::Default, "[render]\ncolour_samples = 3\n", "k.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("colour_samples"), "{e}");
        let o = Overrides {
            resolution: Some("640x-5".into()),
            ..Default::default()
        };
        let e = GenerateConfig::load(Preset::Default, None, &o).unwrap_err().to_string();
        assert!(e.starts_with("--resolution: `resolution`"), "{e}");
        let e = GenerateConfig::from_toml_str(
            Preset::Default,
            "[lenses]\nspread = { focal_scale = 0.2, coefficient_scale = 0.3, principal_offset_px = 100000.0, aspect_ratio = 0.0 }\n",
            "s.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("s.toml: `lenses.spread`") && e.contains("monotonic"),
            "{e}"
        );
        let e = GenerateConfig::from_toml_str(Preset::Default, "[scene.street]\npedestrianz = 3\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pedestrianz"), "{e}");
    }

    #[test]
    fn layers_override_in_order() {
        let o = Overrides {
            frames: Some(5),
            resolution: Some("64x48".into()),
            spread: Some("wide".into()),
            ..Default::default()
        };
        let c = GenerateConfig::layered(
            Preset::Tiny,
            Some((
                "frames = 4\nseed = 9\n[mounts.FV]\norientation = { yaw_deg = 0.0, pitch_down_deg = 20.0 }\n",
                "f.toml",
            )),
            None,
            &o,
        )
        .unwrap();
        assert_eq!((c.frames, c.seed, c.resolution, c.sequences), (5, 9, [64, 48], 3));
        assert_eq!(c.lenses.spread, SpreadSpec::Preset("wide".into()));
        assert_eq!(
            c.mounts.fv.translation,
            [3.7484, 0.0, 0.66017],
            "a mount's other keys stay"
        );
        // A config serialised into the manifest reads back as the same config.
        let back: GenerateConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    fn refusal(text: &str) -> String {
        GenerateConfig::from_toml_str(Preset::Tiny, text, "bad.toml")
            .err()
            .unwrap_or_else(|| panic!("accepted: {text}"))
            .to_string()
    }

    #[test]
    fn absurd_values_are_refused_naming_the_key() {
        for (text, key) in [
            (
                "[mounts.FV]\norientation = { quaternion = [0.0, 0.0, 0.0, 0.0] }",
                "mounts.FV.orientation.quaternion",
            ),
            (
                "[mounts.RV]\norientation = { quaternion = [nan, 0.0, 0.0, 1.0] }",
                "mounts.RV.orientation.quaternion",
            ),
            ("[mounts.MVL]\ntranslation = [nan, 0.0, 1.0]", "mounts.MVL.translation"),
            ("[mounts.MVR]\ntranslation = [1e9, 0.0, 1.0]", "mounts.MVR.translation"),
            (
                "[mounts.MVR]\norientation = { yaw_deg = inf, pitch_down_deg = 10.0 }",
                "mounts.MVR.orientation.yaw_deg",
            ),
            ("start_time = [1e300, 1e300]", "start_time"),
            ("frame_rate = 1e-300", "frame_rate"),
            ("frame_rate = 1e300", "frame_rate"),
            ("frame_rate = nan", "frame_rate"),
            ("[render]\nnear = 1e30", "render.near"),
            ("[render]\noversampling = 1e9", "render.oversampling"),
            ("sequences = 16777216", "sequences"),
        ] {
            let e = refusal(text);
            assert!(e.starts_with("bad.toml: "), "{text}: {e}");
            assert!(e.contains(&format!("`{key}`")), "{text}: names {key}: {e}");
        }
    }

    #[test]
    fn an_integer_above_its_range_says_so() {
        let e = refusal("frames = 99999999999");
        assert!(e.contains("`frames`: must be at most 16777216"), "{e}");
    }

    #[test]
    fn a_bad_spread_table_says_what_is_wrong_inside_it() {
        let e = refusal("[lenses.spread]\nfocal = \"wide\"");
        assert!(!e.contains("did not match any variant"), "{e}");
        assert!(e.contains("lenses.spread"), "{e}");
        let e = refusal("[lenses]\nspread = 3");
        assert!(e.contains("lenses.spread") && e.contains("woodscape"), "{e}");
    }

    #[test]
    fn the_encoding_is_read_named_and_left_out_of_the_manifest_at_its_default() {
        let e = refusal("[encoding]\npng = \"fastest\"");
        assert!(e.contains("`encoding.png`") && e.contains("`fast`"), "{e}");
        let c = GenerateConfig::preset(Preset::Tiny);
        assert_eq!(c.encoding, Encoding::default());
        let json = serde_json::to_string(&c).unwrap();
        assert!(!json.contains("encoding"), "{json}");
        let zip = GenerateConfig {
            encoding: Encoding {
                exr: crate::codec::ExrCompression::Zip16,
                ..Encoding::default()
            },
            ..c
        };
        assert!(serde_json::to_string(&zip).unwrap().contains("\"exr\":\"zip16\""));
    }

    #[test]
    fn a_bad_scene_override_names_the_dataset_config_key() {
        let e = refusal("[scene.parking-lot]\nduration = \"long\"");
        assert!(
            e.starts_with("bad.toml: ") && e.contains("`scene.parking-lot.duration`"),
            "{e}"
        );
        assert!(!e.contains("line "), "no line of a synthetic merged text: {e}");
    }

    #[test]
    fn relative_scene_paths_start_from_the_config_file() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("configs");
        std::fs::create_dir_all(sub.join("scenes")).unwrap();
        let scene = SceneConfig::default_for(SceneKind::Street).to_toml();
        std::fs::write(sub.join("scenes/street.toml"), scene).unwrap();
        std::fs::write(
            sub.join("data.toml"),
            "scenes = [\"street\"]\n[scene.street]\nfile = \"scenes/street.toml\"\n[scene.street.assets]\nfolder = \"assets\"\n",
        )
        .unwrap();
        // From a working directory where neither path exists.
        let c = GenerateConfig::load(Preset::Tiny, Some(&sub.join("data.toml")), &Overrides::default()).unwrap();
        let street = c.scene_config(SceneKind::Street).unwrap();
        assert_eq!(street.assets.folder, Some(sub.join("assets")));
    }

    #[test]
    fn the_omnidet_spread_meets_omnidets_requirements() {
        // OmniDet hard-codes 1280×966, needs twelve distinct lenses, and projects as the model
        // does only at an aspect ratio of exactly 1.
        let o = Overrides {
            spread: Some("omnidet".into()),
            ..Default::default()
        };
        let c = GenerateConfig::load(Preset::Default, None, &o).unwrap();
        assert_eq!(c.resolution, [1280, 966]);
        let sets = c.draw_lens_sets(&c.spread().unwrap()).unwrap();
        assert!(sets.len() >= 12);
        for (i, a) in sets.iter().enumerate() {
            let svdist_camera::Intrinsics::RadialPoly(p) = a.lens.intrinsics() else {
                panic!("lens set {i} is not WoodScape's model");
            };
            assert_eq!(p.aspect_ratio, 1.0, "lens set {i}");
            assert!(sets[..i].iter().all(|b| b.lens != a.lens), "lens set {i} repeats one");
        }
    }
}
