//! Dataset configs with absurd values: never a panic, and every config that is accepted plans a
//! dataset whose manifest its own reader accepts. (Before, a zero quaternion or a NaN translation
//! was accepted and wrote `null`s that `inspect` and `train` could not read.)

use proptest::prelude::*;
use svdist_datasets::{GenerateConfig, Manifest, Plan, Preset};

fn float() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_owned()),
        Just("inf".to_owned()),
        Just("-inf".to_owned()),
        Just("0.0".to_owned()),
        Just("-1.0".to_owned()),
        Just("1e-300".to_owned()),
        Just("1e300".to_owned()),
        Just("1e30".to_owned()),
        (-50.0f64..50.0).prop_map(|x| format!("{x:?}")),
    ]
}

fn count() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("-1".to_owned()),
        Just("0".to_owned()),
        Just("99999999999".to_owned()),
        Just("16777216".to_owned()),
        (1u32..8).prop_map(|n| n.to_string()),
        Just("\"three\"".to_owned()),
    ]
}

/// One edit of the tiny preset: a key and a TOML value for it.
fn edit() -> impl Strategy<Value = String> {
    let mount = prop_oneof![Just("FV"), Just("MVL"), Just("MVR"), Just("RV")];
    prop_oneof![
        float().prop_map(|v| format!("frame_rate = {v}")),
        (float(), float()).prop_map(|(a, b)| format!("start_time = [{a}, {b}]")),
        count().prop_map(|v| format!("sequences = {v}")),
        count().prop_map(|v| format!("frames = {v}")),
        (count(), count()).prop_map(|(w, h)| format!("resolution = [{w}, {h}]")),
        float().prop_map(|v| format!("[render]\nnear = {v}")),
        float().prop_map(|v| format!("[render]\noversampling = {v}")),
        count().prop_map(|v| format!("[render]\ncolor_samples = {v}")),
        count().prop_map(|v| format!("[lenses]\ncount = {v}")),
        (float(), float()).prop_map(|(a, b)| format!(
            "[lenses]\nspread = {{ focal_scale = {a}, coefficient_scale = {b}, principal_offset_px = 1.0, aspect_ratio = 0.0 }}"
        )),
        float().prop_map(|v| format!("[splits]\nval_fraction = {v}")),
        (mount.clone(), float(), float()).prop_map(|(m, a, b)| format!("[mounts.{m}]\ntranslation = [{a}, 0.0, {b}]")),
        (mount.clone(), float(), float(), float(), float()).prop_map(|(m, x, y, z, w)| format!(
            "[mounts.{m}]\norientation = {{ quaternion = [{x}, {y}, {z}, {w}] }}"
        )),
        (mount, float(), float()).prop_map(|(m, yaw, pitch)| format!(
            "[mounts.{m}]\norientation = {{ yaw_deg = {yaw}, pitch_down_deg = {pitch} }}"
        )),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn accepted_configs_write_manifests_their_reader_accepts(edits in prop::collection::vec(edit(), 1..3)) {
        // Tables after top-level keys would swallow them: top-level edits first.
        let mut edits = edits;
        edits.sort_by_key(|e| e.starts_with('['));
        let text = edits.join("\n") + "\n";
        let outcome = std::panic::catch_unwind(|| {
            let Ok(config) = GenerateConfig::from_toml_str(Preset::Tiny, &text, "mutated.toml") else {
                return Ok(());
            };
            config.validate().map_err(|e| format!("accepted, then its own validation refuses it: {e}"))?;
            let plan = Plan::new(&config).map_err(|e| format!("accepted, then cannot be planned: {e}"))?;
            let bytes = plan.manifest().to_bytes();
            Manifest::parse(&bytes, std::path::Path::new("manifest.json"))
                .map(|_| ())
                .map_err(|e| format!("accepted, and its manifest is unreadable: {e}"))
        });
        match outcome {
            Err(_) => prop_assert!(false, "panicked on:\n{}", text),
            Ok(Err(problem)) => prop_assert!(false, "{}:\n{}", problem, text),
            Ok(Ok(())) => {}
        }
    }
}
