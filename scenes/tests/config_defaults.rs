//! The embedded `scenes/configs/*.toml` are the only source of scene defaults: the default config
//! of each kind is exactly what they say, they list every key, and a file that leaves a key out
//! gets the value of its own kind's file.

use std::collections::BTreeSet;
use std::path::Path;

use svdist_scenes::SceneConfig;
use svdist_scenes::SceneKind;
use svdist_scenes::config::{DEFAULT_PARKING_LOT_TOML, DEFAULT_STREET_TOML};

const KINDS: [SceneKind; 2] = [SceneKind::ParkingLot, SceneKind::Street];

/// The embedded files as tables: the kind's own, and the other generator's section from the
/// other kind's file.
fn embedded(kind: SceneKind) -> toml::Table {
    let (own, other, section) = match kind {
        SceneKind::ParkingLot => (DEFAULT_PARKING_LOT_TOML, DEFAULT_STREET_TOML, "street"),
        SceneKind::Street => (DEFAULT_STREET_TOML, DEFAULT_PARKING_LOT_TOML, "parking_lot"),
    };
    let mut table: toml::Table = toml::from_str(own).unwrap();
    let other: toml::Table = toml::from_str(other).unwrap();
    assert!(
        !table.contains_key(section),
        "{kind:?}: {section} is written in one file only"
    );
    table.insert(section.into(), other[section].clone());
    table
}

/// Every dotted key path of a table (arrays are leaves).
fn keys(table: &toml::Table, prefix: &str, out: &mut BTreeSet<String>) {
    for (k, v) in table {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => keys(t, &path, out),
            _ => {
                out.insert(path);
            }
        }
    }
}

fn key_set(table: &toml::Table) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    keys(table, "", &mut out);
    out
}

#[test]
fn the_default_config_is_the_embedded_toml() {
    for kind in KINDS {
        let default = SceneConfig::default_for(kind);
        assert_eq!(default.kind, kind);
        assert_eq!(default.source, None);
        let serialised = toml::Table::try_from(&default).unwrap();
        let written = embedded(kind);
        assert_eq!(
            key_set(&serialised),
            key_set(&written),
            "{kind:?}: every key of the config is in the embedded TOML, and no other"
        );
        assert_eq!(
            serialised, written,
            "{kind:?}: the default is the embedded TOML's values"
        );
    }
    assert_eq!(
        SceneConfig::default_parking_lot(),
        SceneConfig::default_for(SceneKind::ParkingLot)
    );
    assert_eq!(
        SceneConfig::default_street(),
        SceneConfig::default_for(SceneKind::Street)
    );
}

#[test]
fn a_key_left_out_takes_the_value_of_its_kinds_file() {
    for (text, kind) in [
        ("", SceneKind::ParkingLot),
        ("kind = \"parking-lot\"\n", SceneKind::ParkingLot),
        ("kind = \"street\"\n", SceneKind::Street),
    ] {
        let mut c = SceneConfig::from_toml_str(text, Path::new("u.toml")).unwrap();
        c.source = None;
        assert_eq!(c, SceneConfig::default_for(kind), "{text:?}");
    }
    // Within a table too: the other keys of `[lighting]` stay.
    let c = SceneConfig::from_toml_str(
        "kind = \"street\"\n[lighting]\nwarmth = [0.1, 0.2]\n",
        Path::new("u.toml"),
    )
    .unwrap();
    let mut expected = SceneConfig::default_for(SceneKind::Street);
    expected.lighting.warmth = [0.1, 0.2];
    expected.source = c.source.clone();
    assert_eq!(c, expected);
}
