//! Property tests of what the trainer reads back: a training config (`--config`), a run's
//! `config.json` and its `latest.json`, each mutated at random (bytes flipped, cut or inserted,
//! values swapped for absurd ones). Whatever the text, reading it never panics, and the result
//! is either an error that names the file or a config that passes validation (for `latest.json`:
//! a checkpoint of the run that is intact).

#![cfg(unix)]

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use burn::prelude::Device;
use common::{six_pose_net_steps, woodscape_fixture};
use proptest::prelude::*;
use svdist_trainer::training::{TrainConfig, intact_checkpoint, run_config, train};

/// Values a user (or a damaged disk) may put in place of a valid one.
const ODD_VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "3",
    "0.5",
    "-0.0",
    "1e-300",
    "1e308",
    "1e999",
    "NaN",
    "Infinity",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "\"x\"",
    "\"san\"",
    "\"rays\"",
    "\"\"",
    "null",
    "true",
    "false",
    "[]",
    "[1, 2]",
    "[0, 0, 0, 0]",
    "{}",
    "{\"x\": 1}",
];

#[derive(Clone, Debug)]
enum Mutation {
    /// Replace the byte at this index (modulo the length).
    Byte(usize, u8),
    /// Delete up to this many bytes from here.
    Cut(usize, usize),
    /// Insert text here.
    Insert(usize, String),
    /// Replace the value of the n-th `"key": value` (modulo their count) with an odd value.
    Value(usize, &'static str),
    /// Add a key that no config has.
    UnknownKey(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Byte(i, b)),
        (any::<usize>(), 1usize..12).prop_map(|(i, n)| Mutation::Cut(i, n)),
        (
            any::<usize>(),
            prop::sample::select(vec!["{", "}", "[", "]", ",", ":", "\"", " ", "é", "\u{0}"])
        )
            .prop_map(|(i, s)| Mutation::Insert(i, s.to_owned())),
        (any::<usize>(), prop::sample::select(ODD_VALUES)).prop_map(|(i, v)| Mutation::Value(i, v)),
        (any::<usize>(), prop::sample::select(ODD_VALUES)).prop_map(|(i, _)| Mutation::UnknownKey(i)),
    ]
}

/// The byte index at or after `i` (modulo the length) that starts a UTF-8 character.
fn boundary(text: &str, i: usize) -> usize {
    if text.is_empty() {
        return 0;
    }
    let mut i = i % (text.len() + 1);
    while !text.is_char_boundary(i) {
        i += 1;
    }
    i
}

fn apply(text: &str, m: &Mutation) -> String {
    match m {
        Mutation::Byte(i, b) => {
            let mut bytes = text.as_bytes().to_vec();
            if !bytes.is_empty() {
                let i = i % bytes.len();
                bytes[i] = *b;
            }
            String::from_utf8_lossy(&bytes).into_owned()
        }
        Mutation::Cut(i, n) => {
            let start = boundary(text, *i);
            let end = boundary(text, start + n).min(text.len()).max(start);
            format!("{}{}", &text[..start], &text[end..])
        }
        Mutation::Insert(i, s) => {
            let at = boundary(text, *i).min(text.len());
            format!("{}{s}{}", &text[..at], &text[at..])
        }
        Mutation::Value(n, v) => {
            let starts: Vec<usize> = text.match_indices("\": ").map(|(i, _)| i + 3).collect();
            if starts.is_empty() {
                return text.to_owned();
            }
            let start = starts[n % starts.len()];
            let end = text[start..].find([',', '\n', '}']).map_or(text.len(), |e| start + e);
            format!("{}{v}{}", &text[..start], &text[end..])
        }
        Mutation::UnknownKey(n) => {
            let opens: Vec<usize> = text.match_indices('{').map(|(i, _)| i + 1).collect();
            if opens.is_empty() {
                return text.to_owned();
            }
            let at = opens[n % opens.len()];
            format!("{}\"no_such_key\": 1, {}", &text[..at], &text[at..])
        }
    }
}

fn mutated(text: &str, ms: &[Mutation]) -> String {
    ms.iter().fold(text.to_owned(), |t, m| apply(&t, m))
}

/// One trained run (checkpoints at steps 3 and 6) for every case that needs one.
fn run() -> &'static Path {
    static RUN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        train(woodscape_fixture(), &run, &six_pose_net_steps(), false, &Device::flex()).unwrap();
        (dir, run)
    })
    .1
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 64,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_mutated_training_config_is_refused_naming_the_file_or_is_valid(
        full in any::<bool>(),
        ms in prop::collection::vec(mutation(), 1..4),
    ) {
        let base = if full {
            serde_json::to_string_pretty(&six_pose_net_steps()).unwrap()
        } else {
            "{\n  \"steps\": 6,\n  \"batch_size\": 1,\n  \"model\": {\n    \"base_channels\": 4\n  }\n}".to_owned()
        };
        let text = mutated(&base, &ms);
        let origin = Path::new("configs/mutated-train.json");
        match TrainConfig::from_json(&text, origin) {
            Ok(c) => prop_assert!(c.validate().is_ok(), "accepted an invalid config: {text}"),
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("configs/mutated-train.json: "), "{e}");
            }
        }
    }

    #[test]
    fn a_mutated_run_config_is_refused_naming_it_or_is_valid(
        ms in prop::collection::vec(mutation(), 1..4),
    ) {
        let text = std::fs::read_to_string(run().join("config.json")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("config.json"), mutated(&text, &ms)).unwrap();
        match run_config(dir.path()) {
            Ok((_, c)) => prop_assert!(c.validate().is_ok()),
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.contains("config.json"), "{e}");
            }
        }
    }

    #[test]
    fn a_mutated_latest_json_gives_an_intact_checkpoint_or_an_error_naming_a_file(
        ms in prop::collection::vec(mutation(), 1..4),
    ) {
        let run = run();
        let original = std::fs::read_to_string(run.join("latest.json")).unwrap();
        // A copy of the run without its checkpoints' bytes copied: the folders are linked.
        let dir = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(run.join("checkpoints"), dir.path().join("checkpoints")).unwrap();
        std::fs::copy(run.join("config.json"), dir.path().join("config.json")).unwrap();
        std::fs::write(dir.path().join("latest.json"), mutated(&original, &ms)).unwrap();
        match intact_checkpoint(dir.path()) {
            Ok(c) => {
                prop_assert!([3, 6].contains(&c.step), "step {}", c.step);
                prop_assert!(c.verified);
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.contains("latest.json") || e.contains("checkpoints/step-"), "{e}");
            }
        }
    }
}
