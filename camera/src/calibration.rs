//! WoodScape calibration JSON, read and written field for field. Other models use the same
//! envelope (`extrinsic`, `intrinsic`, `name`) with their own `model` value and parameters.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

use crate::camera::{Camera, Intrinsics};
use crate::error::CalibrationError;
use crate::fs::write_atomic;
use crate::model::CameraModel;
use crate::models::RadialPoly;
use crate::pose::Pose;

/// Camera → vehicle, exactly as stored: quaternion (x, y, z, w) and translation in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extrinsic {
    pub quaternion: [f64; 4],
    pub translation: [f64; 3],
}

impl Extrinsic {
    pub fn pose(&self) -> Pose {
        Pose::from_xyzw(self.quaternion, self.translation)
    }

    pub fn from_pose(pose: &Pose) -> Self {
        Extrinsic {
            quaternion: pose.quaternion_xyzw(),
            translation: pose.translation.to_array(),
        }
    }
}

/// One camera's calibration file.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    pub name: String,
    pub extrinsic: Extrinsic,
    pub camera: Camera,
}

/// A quaternion whose norm is this far from 1 is taken for a mistake, not rounding.
const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

impl Calibration {
    pub fn load(path: impl AsRef<Path>) -> Result<Calibration, CalibrationError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| CalibrationError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::from_json(&text, path)
    }

    /// Parses calibration JSON; `origin` names the source in errors.
    pub fn from_json(text: &str, origin: &Path) -> Result<Calibration, CalibrationError> {
        let root: Value = serde_json::from_str(text).map_err(|e| syntax_error(text, origin, &e))?;
        let r = Reader {
            path: origin.to_owned(),
        };
        let root = r.object(&root, "")?;
        let name = match root.get("name") {
            Some(Value::String(s)) => s.clone(),
            Some(_) => return Err(r.field("name", "must be a string")),
            None => return Err(r.field("name", "missing")),
        };
        let ext = r.object(r.get(root, "", "extrinsic")?, "extrinsic")?;
        let quaternion: [f64; 4] = r.array(ext, "extrinsic", "quaternion")?;
        let translation: [f64; 3] = r.array(ext, "extrinsic", "translation")?;
        let norm = quaternion.iter().map(|q| q * q).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
            return Err(r.field(
                "extrinsic.quaternion",
                format!("norm {norm} is not 1: expected a unit quaternion in (x, y, z, w) order"),
            ));
        }
        let intrinsic = r.object(r.get(root, "", "intrinsic")?, "intrinsic")?;
        let intrinsics = r.intrinsics(intrinsic)?;
        let camera = Camera::new(intrinsics).map_err(|e| r.field(format!("intrinsic.{}", e.field), e.problem))?;
        Ok(Calibration {
            name,
            extrinsic: Extrinsic {
                quaternion,
                translation,
            },
            camera,
        })
    }

    /// WoodScape's layout: keys sorted, two-space indentation (as its published
    /// `scripts/calibration/front.json`), a final newline.
    pub fn to_json(&self) -> String {
        let mut intrinsic = Map::new();
        let m = self.camera.model();
        let (w, h) = m.size();
        let mut fields: Vec<(&str, Value)> = m.parameters().into_iter().map(|(k, v)| (k, Value::from(v))).collect();
        fields.push(("width", Value::from(w as f64)));
        fields.push(("height", Value::from(h as f64)));
        fields.push(("model", Value::from(m.model_name())));
        if matches!(self.camera.intrinsics(), Intrinsics::RadialPoly(_)) {
            fields.push(("poly_order", Value::from(4)));
        }
        fields.sort_by(|a, b| a.0.cmp(b.0));
        for (k, v) in fields {
            intrinsic.insert(k.to_owned(), v);
        }
        let mut extrinsic = Map::new();
        extrinsic.insert("quaternion".into(), Value::from(self.extrinsic.quaternion.to_vec()));
        extrinsic.insert("translation".into(), Value::from(self.extrinsic.translation.to_vec()));
        let mut root = Map::new();
        root.insert("extrinsic".into(), Value::Object(extrinsic));
        root.insert("intrinsic".into(), Value::Object(intrinsic));
        root.insert("name".into(), Value::from(self.name.clone()));
        let mut out = Vec::new();
        let formatter = serde_json::ser::PrettyFormatter::with_indent(b"  ");
        let mut ser = serde_json::Serializer::with_formatter(&mut out, formatter);
        serde::Serialize::serialize(&Value::Object(root), &mut ser).expect("a JSON value always serialises");
        out.push(b'\n');
        String::from_utf8(out).expect("serde_json writes UTF-8")
    }

    /// Writes the file atomically: a reader never sees half a calibration.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), CalibrationError> {
        let path = path.as_ref();
        write_atomic(path, self.to_json().as_bytes()).map_err(|source| CalibrationError::Write {
            path: path.to_owned(),
            source,
        })
    }
}

struct Reader {
    path: PathBuf,
}

fn join(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key.to_owned()
    } else {
        format!("{parent}.{key}")
    }
}

impl Reader {
    fn field(&self, field: impl Into<String>, problem: impl Into<String>) -> CalibrationError {
        CalibrationError::Field {
            path: self.path.clone(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    fn object<'a>(&self, v: &'a Value, at: &str) -> Result<&'a Map<String, Value>, CalibrationError> {
        v.as_object()
            .ok_or_else(|| self.field(if at.is_empty() { "(root)" } else { at }, "must be a JSON object"))
    }

    fn get<'a>(&self, obj: &'a Map<String, Value>, at: &str, key: &str) -> Result<&'a Value, CalibrationError> {
        obj.get(key).ok_or_else(|| self.field(join(at, key), "missing"))
    }

    fn number(&self, v: &Value, field: &str) -> Result<f64, CalibrationError> {
        match v.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(self.field(field, format!("must be a finite number, got {v}"))),
        }
    }

    fn num(&self, obj: &Map<String, Value>, at: &str, key: &str) -> Result<f64, CalibrationError> {
        self.number(self.get(obj, at, key)?, &join(at, key))
    }

    fn array<const N: usize>(
        &self,
        obj: &Map<String, Value>,
        at: &str,
        key: &str,
    ) -> Result<[f64; N], CalibrationError> {
        let field = join(at, key);
        let items = self
            .get(obj, at, key)?
            .as_array()
            .filter(|a| a.len() == N)
            .ok_or_else(|| self.field(&field, format!("must be an array of {N} numbers")))?;
        let mut out = [0.0; N];
        for (i, item) in items.iter().enumerate() {
            out[i] = self.number(item, &format!("{field}[{i}]"))?;
        }
        Ok(out)
    }

    fn pixels(&self, obj: &Map<String, Value>, key: &str) -> Result<u32, CalibrationError> {
        let x = self.num(obj, "intrinsic", key)?;
        if x <= 0.0 || x.fract() != 0.0 || x > u32::MAX as f64 {
            return Err(self.field(
                join("intrinsic", key),
                format!("must be a positive whole number of pixels, got {x}"),
            ));
        }
        Ok(x as u32)
    }

    fn intrinsics(&self, i: &Map<String, Value>) -> Result<Intrinsics, CalibrationError> {
        let model = match i.get("model") {
            Some(Value::String(s)) => s.as_str(),
            Some(_) => return Err(self.field("intrinsic.model", "must be a string")),
            None => return Err(self.field("intrinsic.model", "missing")),
        };
        let (width, height) = (self.pixels(i, "width")?, self.pixels(i, "height")?);
        // WoodScape's optional `poly_order`: the polynomial's coefficients beyond it are absent
        // and zero.
        let order = if model == RadialPoly::name() {
            match i.get("poly_order") {
                None => 4,
                Some(v) => match v.as_u64() {
                    Some(n @ 1..=4) => n as usize,
                    _ => return Err(self.field("intrinsic.poly_order", format!("must be 1, 2, 3 or 4, got {v}"))),
                },
            }
        } else {
            4
        };
        let beyond_order = |key: &str| {
            model == RadialPoly::name()
                && key
                    .strip_prefix('k')
                    .and_then(|n| n.parse::<usize>().ok())
                    .is_some_and(|n| n > order)
        };
        let read = |key: &'static str| {
            if beyond_order(key) {
                Ok(0.0)
            } else {
                self.num(i, "intrinsic", key)
            }
        };
        Intrinsics::from_named_parameters(model, width, height, read).unwrap_or_else(|| {
            Err(self.field(
                "intrinsic.model",
                format!(
                    "unknown model `{model}`; expected one of {}",
                    Intrinsics::model_names().join(", ")
                ),
            ))
        })
    }
}

/// serde_json refuses `NaN` and `Infinity` (which Python's json module writes) as a syntax
/// error; name the field they stand in, which is what a user needs to find.
fn syntax_error(text: &str, path: &Path, e: &serde_json::Error) -> CalibrationError {
    let (line, column) = (e.line(), e.column());
    let offset: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum::<usize>()
        + column.saturating_sub(1);
    let rest = text.get(offset.min(text.len())..).unwrap_or("");
    let rest = rest.trim_start_matches('-');
    if rest.starts_with("NaN") || rest.starts_with("Infinity") {
        let before = &text[..offset.min(text.len())];
        return CalibrationError::Field {
            path: path.to_owned(),
            field: json_path_at(before).unwrap_or_else(|| "?".to_owned()),
            problem: "must be a finite number, got NaN or Infinity".into(),
        };
    }
    CalibrationError::Syntax {
        path: path.to_owned(),
        message: e.to_string(),
    }
}

/// The JSON path (`intrinsic.k2`, `extrinsic.quaternion[0]`) of the value that starts where
/// `before` ends, from a scan of the (valid up to there) JSON text before it. `None` at the root.
fn json_path_at(before: &str) -> Option<String> {
    enum Frame {
        Object { key: Option<String> },
        Array { index: usize },
    }
    let mut stack: Vec<Frame> = Vec::new();
    let mut chars = before.char_indices().peekable();
    let mut last_string: Option<String> = None;
    while let Some((_, c)) = chars.next() {
        match c {
            '"' => {
                let mut s = String::new();
                while let Some((_, c)) = chars.next() {
                    match c {
                        '\\' => {
                            if let Some((_, e)) = chars.next() {
                                s.push(e);
                            }
                        }
                        '"' => break,
                        c => s.push(c),
                    }
                }
                last_string = Some(s);
            }
            ':' => {
                if let Some(Frame::Object { key }) = stack.last_mut() {
                    *key = last_string.take();
                }
            }
            ',' => match stack.last_mut() {
                Some(Frame::Array { index }) => *index += 1,
                Some(Frame::Object { key }) => *key = None,
                None => {}
            },
            '{' => stack.push(Frame::Object { key: None }),
            '[' => stack.push(Frame::Array { index: 0 }),
            '}' | ']' => {
                stack.pop();
            }
            _ => {}
        }
    }
    let mut out = String::new();
    for f in &stack {
        match f {
            Frame::Object { key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key.as_deref()?);
            }
            Frame::Array { index } => out.push_str(&format!("[{index}]")),
        }
    }
    (!out.is_empty()).then_some(out)
}
