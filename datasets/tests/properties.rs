//! Property tests (issue 13, "make it systematic"): starting from a valid CPU-built dataset
//! (`synthetic`), mutate `manifest.json`, vehicle data, calibration JSON, PNGs and EXRs — bytes
//! flipped (anywhere, or in the header), truncated, spliced, JSON fields set to odd values or
//! removed, images re-encoded at other sizes or with other sizes in their headers — and check:
//!
//! - inspect (`validate`) and the reader (`Dataset::open`, then `load` of every image with
//!   instances, at full size and resized) never panic and never hang (each run on its own
//!   thread under catch_unwind, with a deadline);
//! - the reader opens a dataset exactly when inspect can read its manifest (one shared
//!   consistency check);
//! - what inspect passes, the reader reads; what the reader refuses, inspect refuses, naming the
//!   file the reader names;
//! - every edit of a vehicle data file, and every header edit, truncation or size change of an
//!   image, is reported by inspect naming that file.
//!
//! Cases are bounded (`CASES` each) so that every test takes seconds.

mod synthetic;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::Config as ProptestConfig;
use serde_json::{Value, json};
use svdist_camera::CameraName;
use svdist_datasets::codec;
use svdist_datasets::layout::parse_image_name;
use svdist_datasets::{Dataset, LoadOptions, validate};

const CASES: u32 = 40;
const DEADLINE: Duration = Duration::from_secs(30);

fn config() -> ProptestConfig {
    ProptestConfig {
        // PROPTEST_CASES runs more, for a longer hunt.
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(CASES),
        max_shrink_iters: 32,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// What inspect and the reader make of a dataset.
#[derive(Debug)]
struct Outcome {
    problems: Vec<String>,
    manifest_read: bool,
    /// The reader's `Dataset::open`.
    open: Result<(), String>,
    /// The first image the reader refuses, with its error.
    first_load_error: Option<(String, String)>,
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "<non-string panic>".into())
}

/// Runs inspect and the reader on `root` on another thread: a panic or a run past the deadline
/// is an error. The reader loads every image at full size where `image` is None, else the
/// images that read `image`'s files (it, and the frame before it, whose t + 1 it is) at full
/// size and resized.
fn run(root: &Path, image: Option<(u64, CameraName)>) -> Result<Outcome, String> {
    let root = root.to_path_buf();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = catch_unwind(AssertUnwindSafe(|| {
            let report = validate(&root);
            let mut outcome = Outcome {
                problems: report.problems,
                manifest_read: report.summary.is_some(),
                open: Ok(()),
                first_load_error: None,
            };
            match Dataset::open(&root) {
                Err(e) => outcome.open = Err(e.to_string()),
                Ok(ds) => {
                    let sizes: &[Option<(u32, u32)>] = match image {
                        None => &[None],
                        Some(_) => &[None, Some((80, 60))],
                    };
                    let reads = |e: &&svdist_datasets::Entry| {
                        image.is_none_or(|(f, c)| e.camera == c && (e.frame == f || e.frame.checked_add(1) == Some(f)))
                    };
                    for &size in sizes {
                        let options = LoadOptions {
                            instances: true,
                            size,
                            ..Default::default()
                        };
                        for e in ds.entries().iter().filter(reads) {
                            if let Err(err) = ds.load(e, &options)
                                && outcome.first_load_error.is_none()
                            {
                                outcome.first_load_error = Some((e.name.clone(), err.to_string()));
                            }
                        }
                    }
                }
            }
            outcome
        }));
        let _ = tx.send(r.map_err(|p| panic_message(&*p)));
    });
    match rx.recv_timeout(DEADLINE) {
        Ok(Ok(o)) => Ok(o),
        Ok(Err(p)) => Err(format!("panicked: {p}")),
        Err(_) => Err(format!("did not finish within {DEADLINE:?} (a hang)")),
    }
}

/// The properties every mutated dataset must have.
fn check_agreement(root: &Path, o: &Outcome) -> Result<(), TestCaseError> {
    let under_root = |m: &str| m.starts_with(&root.display().to_string());
    for p in &o.problems {
        prop_assert!(under_root(p), "an inspect problem names no file of the dataset: {p}");
    }
    // The reader opens what inspect can read the manifest of, and nothing else.
    prop_assert_eq!(
        o.open.is_ok(),
        o.manifest_read,
        "reader and inspect disagree on the manifest: {:?} / {:?}",
        o.open,
        o.problems
    );
    if let Err(e) = &o.open {
        prop_assert!(under_root(e), "the reader's error names no file: {}", e);
        prop_assert!(!o.problems.is_empty(), "the reader refuses ({e}), inspect passes");
    }
    // What inspect passes, the reader reads.
    if o.problems.is_empty() {
        prop_assert!(
            o.open.is_ok() && o.first_load_error.is_none(),
            "inspect passes, the reader refuses: {:?} {:?}",
            o.open,
            o.first_load_error
        );
    }
    // What the reader refuses, inspect refuses, naming the same file (or, for an error about
    // the image rather than a file, the image).
    if let Some((name, e)) = &o.first_load_error {
        let subject = if under_root(e) {
            e.split(": ").next().unwrap_or_default()
        } else {
            prop_assert!(e.starts_with(name.as_str()), "the reader's error names no file: {}", e);
            name.as_str()
        };
        prop_assert!(
            o.problems.iter().any(|p| p.contains(subject)),
            "the reader refuses {name} ({e}); inspect does not name {subject}: {:?}",
            o.problems
        );
    }
    Ok(())
}

fn named(o: &Outcome, file: &Path) -> bool {
    o.problems.iter().any(|p| p.starts_with(&file.display().to_string()))
}

/// A working copy of the synthetic dataset per test, mutated and restored case by case.
struct Work {
    dir: tempfile::TempDir,
}

impl Work {
    fn new(name: &str) -> Work {
        Work {
            dir: synthetic::copy(name),
        }
    }

    fn root(&self) -> &Path {
        self.dir.path()
    }

    /// Writes `bytes` to `rel`, runs inspect and the reader, restores the file, and checks the
    /// properties every mutated dataset must have.
    fn with(&self, rel: &Path, bytes: &[u8]) -> Result<Outcome, TestCaseError> {
        let path = self.root().join(rel);
        std::fs::write(&path, bytes).unwrap();
        let image = rel.file_stem().and_then(|s| s.to_str()).and_then(parse_image_name);
        let outcome = run(self.root(), image);
        std::fs::write(&path, &synthetic::files()[rel]).unwrap();
        let outcome = outcome.map_err(|e| TestCaseError::fail(format!("{}: {e}", rel.display())))?;
        check_agreement(self.root(), &outcome)?;
        Ok(outcome)
    }
}

/// The test's own working copy, made at its first case and kept for the rest.
macro_rules! work {
    ($name:literal) => {{
        static WORK: std::sync::OnceLock<Work> = std::sync::OnceLock::new();
        WORK.get_or_init(|| Work::new($name))
    }};
}

// ---- Mutations ----

#[derive(Clone, Debug)]
enum ByteEdit {
    Flip { at: Index, xor: u8 },
    FlipHeader { at: usize, xor: u8 },
    Truncate { keep: Index },
    Insert { at: Index, bytes: Vec<u8> },
    Delete { at: Index, len: usize },
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        (any::<Index>(), 1..=255u8).prop_map(|(at, xor)| ByteEdit::Flip { at, xor }),
        (0..64usize, 1..=255u8).prop_map(|(at, xor)| ByteEdit::FlipHeader { at, xor }),
        any::<Index>().prop_map(|keep| ByteEdit::Truncate { keep }),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, bytes)| ByteEdit::Insert { at, bytes }),
        (any::<Index>(), 1..16usize).prop_map(|(at, len)| ByteEdit::Delete { at, len }),
    ]
}

impl ByteEdit {
    fn apply(&self, b: &[u8]) -> Vec<u8> {
        let mut b = b.to_vec();
        match self {
            ByteEdit::Flip { at, xor } => {
                let i = at.index(b.len());
                b[i] ^= xor;
            }
            ByteEdit::FlipHeader { at, xor } => {
                let i = at % b.len();
                b[i] ^= xor;
            }
            ByteEdit::Truncate { keep } => b.truncate(keep.index(b.len())),
            ByteEdit::Insert { at, bytes } => {
                let i = at.index(b.len() + 1);
                b.splice(i..i, bytes.iter().copied());
            }
            ByteEdit::Delete { at, len } => {
                let i = at.index(b.len());
                b.drain(i..(i + len).min(b.len()));
            }
        }
        b
    }

    /// An edit that every decoder must notice (where the bytes changed).
    fn is_structural(&self) -> bool {
        matches!(self, ByteEdit::FlipHeader { .. } | ByteEdit::Truncate { .. })
    }
}

/// Whether two JSON texts hold the same document: the same keys, strings and structure, numbers
/// equal to 1e-12 relative (serde_json's own parse, not the reader under test).
fn same_document(a: &[u8], b: &[u8]) -> bool {
    fn close(a: &Value, b: &Value) -> bool {
        match (a, b) {
            (Value::Number(x), Value::Number(y)) => match (x.as_f64(), y.as_f64()) {
                (Some(x), Some(y)) => {
                    (x - y).abs() <= 1e-12 * x.abs().max(1.0) && x.is_sign_negative() == y.is_sign_negative()
                }
                _ => x == y,
            },
            (Value::Array(x), Value::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(x, y)| close(x, y)),
            (Value::Object(x), Value::Object(y)) => {
                x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w)))
            }
            _ => a == b,
        }
    }
    match (serde_json::from_slice::<Value>(a), serde_json::from_slice::<Value>(b)) {
        (Ok(a), Ok(b)) => close(&a, &b),
        _ => a == b,
    }
}

#[test]
fn same_document_tells_a_changed_value_from_a_lost_last_digit() {
    let a = br#"{"q": [0.5000000000000001, 2], "name": "FV"}"#;
    assert!(same_document(a, br#"{"q": [0.500000000000000 , 2], "name": "FV"}"#));
    assert!(!same_document(a, br#"{"q": [0.5000000010000001, 2], "name": "FV"}"#));
    assert!(!same_document(a, br#"{"q": [0.5000000000000001, 2], "name": "RV"}"#));
    assert!(!same_document(a, br#"{"q": [0.5000000000000001, 2], "nam": "FV"}"#));
    assert!(!same_document(a, br#"{"q": [0.5000000000000001, 2], "name": "FV""#));
}

fn odd_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!(0)),
        Just(json!(1)),
        Just(json!(-1)),
        Just(json!(u64::MAX)),
        Just(json!(i64::MIN)),
        Just(json!(1e300)),
        Just(json!(-1e300)),
        Just(json!(0.5)),
        any::<u32>().prop_map(|v| json!(v)),
        any::<i64>().prop_map(|v| json!(v)),
        any::<f64>()
            .prop_filter("finite", |v| v.is_finite())
            .prop_map(|v| json!(v)),
        Just(json!(null)),
        Just(json!(true)),
        Just(json!("fast")),
        Just(json!("FV")),
        Just(json!([])),
        Just(json!([1, 2, 3])),
        Just(json!({})),
    ]
}

/// Sets (or, with None, removes) the value at a JSON pointer; adds a missing object key.
fn set(v: &mut Value, pointer: &str, value: Option<Value>) {
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    let Some(parent) = v.pointer_mut(parent) else { return };
    match (parent, value) {
        (Value::Object(m), Some(x)) => {
            m.insert(key.to_owned(), x);
        }
        (Value::Object(m), None) => {
            m.remove(key);
        }
        (Value::Array(a), x) => {
            if let Ok(i) = key.parse::<usize>()
                && i < a.len()
            {
                match x {
                    Some(x) => a[i] = x,
                    None => {
                        a.remove(i);
                    }
                }
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum Edit {
    Bytes(ByteEdit),
    Json(&'static str, Option<Value>),
}

fn edit(pointers: &'static [&'static str]) -> impl Strategy<Value = Edit> {
    prop_oneof![
        byte_edit().prop_map(Edit::Bytes),
        (
            prop::sample::select(pointers),
            prop::option::weighted(0.85, odd_value())
        )
            .prop_map(|(p, v)| Edit::Json(p, v)),
    ]
}

impl Edit {
    fn apply(&self, bytes: &[u8]) -> Vec<u8> {
        match self {
            Edit::Bytes(b) => b.apply(bytes),
            Edit::Json(pointer, value) => {
                let mut v = svdist_datasets::json::parse_exact(bytes).unwrap();
                set(&mut v, pointer, value.clone());
                codec::to_json_pretty(&v)
            }
        }
    }
}

const MANIFEST_FIELDS: &[&str] = &[
    "/format",
    "/seed",
    "/resolution/0",
    "/resolution/1",
    "/frame_rate",
    "/cameras",
    "/cameras/1",
    "/lens_sets",
    "/lens_sets/0/id",
    "/lens_sets/5/pose",
    "/lens_sets/2/intrinsic/k1",
    "/lens_sets/2/intrinsic/width",
    "/sequences",
    "/sequences/0",
    "/sequences/0/frames",
    "/sequences/1/frames",
    "/sequences/0/first_frame",
    "/sequences/2/first_frame",
    "/sequences/1/index",
    "/sequences/0/start_time",
    "/sequences/1/scene_seed",
    "/sequences/2/split",
    "/sequences/0/scene",
    "/sequences/1/lenses/FV",
    "/sequences/1/lenses",
    "/frames",
    "/frames/0",
    "/frames/5",
    "/frames/0/frame",
    "/frames/3/sequence",
    "/frames/2/index",
    "/frames/4/time",
    "/frames/1/timestamp_us",
    "/frames/5/previous_time",
    "/frames/5/listed",
    "/splits/train/sequences/0",
    "/splits/val/sequences",
    "/splits/test_unseen/images",
    "/config/frames",
    "/config/sequences",
    "/config/frame_rate",
    "/scene_configs/street",
];

const VEHICLE_FIELDS: &[&str] = &[
    "/timestamp",
    "/ego_speed",
    "/ego_pose",
    "/ego_pose/translation/0",
    "/ego_pose/translation",
    "/ego_pose/quaternion/3",
    "/sequence",
    "/frame",
    "/ego_body_instance",
    "/extra",
];

const CALIBRATION_FIELDS: &[&str] = &[
    "/name",
    "/intrinsic/k1",
    "/intrinsic/k4",
    "/intrinsic/width",
    "/intrinsic/height",
    "/intrinsic/cx_offset",
    "/intrinsic/aspect_ratio",
    "/intrinsic/model",
    "/intrinsic/poly_order",
    "/extrinsic/quaternion/0",
    "/extrinsic/translation",
    "/extrinsic",
];

fn files_under(folder: &str) -> Vec<PathBuf> {
    synthetic::files()
        .keys()
        .filter(|p| p.starts_with(folder))
        .cloned()
        .collect()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_manifests(e in edit(MANIFEST_FIELDS)) {
        let work = work!("prop-manifest");
        let rel = Path::new("manifest.json");
        let bytes = e.apply(&synthetic::files()[rel]);
        let o = work.with(rel, &bytes)?;
        if !o.manifest_read {
            let m = work.root().join(rel).display().to_string();
            prop_assert!(o.problems.len() == 1 && o.problems[0].starts_with(&m), "{:?}", o.problems);
        }
    }

    #[test]
    fn mutated_vehicle_data(
        file in prop::sample::select(files_under("vehicle_data")),
        e in edit(VEHICLE_FIELDS),
    ) {
        let work = work!("prop-vehicle");
        let original = &synthetic::files()[&file];
        let bytes = e.apply(original);
        let o = work.with(&file, &bytes)?;
        // Every edit is caught: the file must be the generator's, byte for byte.
        prop_assert_eq!(named(&o, &work.root().join(&file)), &bytes != original, "{:?}", o.problems);
    }

    #[test]
    fn mutated_calibrations(
        file in prop::sample::select(files_under("calibration_data")),
        e in edit(CALIBRATION_FIELDS),
    ) {
        let work = work!("prop-calibration");
        let original = &synthetic::files()[&file];
        let bytes = e.apply(original);
        let o = work.with(&file, &bytes)?;
        // A flip that only turns a float's last digit into whitespace or another digit leaves a
        // calibration within the extrinsic tolerance the check allows (1e-12): no edit to report.
        if matches!(e, Edit::Bytes(ref b) if b.is_structural()) && !same_document(original, &bytes) {
            prop_assert!(named(&o, &work.root().join(&file)), "{:?}", o.problems);
        }
    }

    #[test]
    fn mutated_images(
        file in prop::sample::select(
            synthetic::files().keys().filter(|p| {
                p.extension().is_some_and(|x| x == "png" || x == "exr")
            }).cloned().collect::<Vec<_>>()
        ),
        e in image_edit(),
    ) {
        let work = work!("prop-images");
        let original = &synthetic::files()[&file];
        let bytes = e.apply(&file, original);
        let o = work.with(&file, &bytes)?;
        let exr = file.extension().is_some_and(|x| x == "exr");
        if bytes.as_slice() != original.as_slice() && e.must_be_caught(exr) {
            prop_assert!(named(&o, &work.root().join(&file)), "{:?}", o.problems);
        }
    }
}

#[derive(Clone, Debug)]
enum ImageEdit {
    Bytes(ByteEdit),
    /// The same kind of file at another size.
    Resized {
        width: u32,
        height: u32,
    },
    /// The header declares another size (PNG: IHDR with its CRC fixed; EXR: dataWindow).
    HeaderSize {
        width: u32,
        height: u32,
    },
}

fn image_edit() -> impl Strategy<Value = ImageEdit> {
    let size = prop_oneof![1..400u32, Just(0u32), Just(u32::MAX), Just(0x7fff_ffff), Just(1 << 20)];
    prop_oneof![
        byte_edit().prop_map(ImageEdit::Bytes),
        (1..300u32, 1..300u32).prop_map(|(width, height)| ImageEdit::Resized { width, height }),
        (size.clone(), size).prop_map(|(width, height)| ImageEdit::HeaderSize { width, height }),
    ]
}

/// zlib's CRC-32 (PNG chunks), bitwise.
fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

impl ImageEdit {
    /// Whether inspect must report the edited file. A PNG's header is covered by its CRC; an
    /// EXR's header holds attributes that a flip may leave harmless (a renamed optional one).
    fn must_be_caught(&self, exr: bool) -> bool {
        match self {
            ImageEdit::Bytes(ByteEdit::FlipHeader { .. }) => !exr,
            ImageEdit::Bytes(b) => b.is_structural(),
            ImageEdit::Resized { .. } | ImageEdit::HeaderSize { .. } => true,
        }
    }

    fn apply(&self, file: &Path, b: &[u8]) -> Vec<u8> {
        let exr = file.extension().is_some_and(|x| x == "exr");
        match *self {
            ImageEdit::Bytes(ref e) => e.apply(b),
            ImageEdit::Resized { width, height } => {
                let n = (width * height) as usize;
                if exr {
                    return codec::encode_distance_exr(width, height, &vec![2.0; n], &vec![true; n]);
                }
                let (_, _, colour) = codec::png_header(b, file).unwrap();
                match colour {
                    image::ColorType::L8 => codec::encode_gray8_png(width, height, &vec![1; n]),
                    image::ColorType::L16 => codec::encode_gray16_png(width, height, &vec![0; n]),
                    _ => codec::encode_rgb_png(width, height, &(0..n * 3).map(|i| i as u8).collect::<Vec<_>>()),
                }
            }
            ImageEdit::HeaderSize { width, height } => {
                let mut b = b.to_vec();
                if exr {
                    // dataWindow: box2i (xMin, yMin, xMax, yMax), i32 little-endian.
                    let key = b"dataWindow\0box2i\0";
                    if let Some(i) = b.windows(key.len()).position(|w| w == key) {
                        let at = i + key.len() + 4;
                        let (x_max, y_max) = (width.wrapping_sub(1) as i32, height.wrapping_sub(1) as i32);
                        b[at + 8..at + 12].copy_from_slice(&x_max.to_le_bytes());
                        b[at + 12..at + 16].copy_from_slice(&y_max.to_le_bytes());
                    }
                } else {
                    // Signature (8), IHDR length and type (8), width, height, …, CRC over type + data.
                    b[16..20].copy_from_slice(&width.to_be_bytes());
                    b[20..24].copy_from_slice(&height.to_be_bytes());
                    let crc = crc32(&b[12..29]);
                    b[29..33].copy_from_slice(&crc.to_be_bytes());
                }
                b
            }
        }
    }
}
