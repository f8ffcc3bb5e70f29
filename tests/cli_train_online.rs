//! `svdist train --online` as a user runs it: it trains on images rendered in memory and writes
//! nothing but its run folder; contradictory flags are refused before anything is written.

use std::path::Path;

mod common;
use common::{scratch, svdist_in};

fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn online_training_writes_only_its_run_folder() {
    let dir = scratch("online");
    let args = [
        "train",
        "--online",
        "--world-preset",
        "tiny",
        "--camera-input",
        "rays",
        "--steps",
        "2",
        "--batch-size",
        "2",
        "--size",
        "64x64",
        "--base-channels",
        "4",
        "--out",
        "run",
    ];
    let out = svdist_in(dir.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(listing(dir.path()), ["run"]);
    let run = dir.path().join("run");
    assert_eq!(
        listing(&run),
        ["checkpoints", "config.json", "latest.json", "metrics.jsonl"]
    );
    let config = std::fs::read_to_string(run.join("config.json")).unwrap();
    assert!(config.contains("\"source\": \"online: seed 0, 64×64"), "{config}");
    assert!(config.contains("\"camera_input\": \"rays\""), "{config}");

    // Resuming with another stream (another pool) is refused and changes nothing.
    let before = std::fs::read(run.join("config.json")).unwrap();
    let mut other = args.to_vec();
    other.extend(["--pool", "3", "--resume"]);
    let steps = other.iter().position(|a| *a == "2").unwrap();
    other[steps] = "4";
    let refused = svdist_in(dir.path(), &other);
    assert!(!refused.status.success());
    let e = String::from_utf8_lossy(&refused.stderr);
    assert!(
        e.contains("config.json") && e.contains("pool 8") && e.contains("pool 3"),
        "{e}"
    );
    assert_eq!(std::fs::read(run.join("config.json")).unwrap(), before);
}

#[test]
fn online_and_a_dataset_are_one_or_the_other() {
    let dir = scratch("online-flags");
    for args in [
        vec!["train", "--online", "--data", "d", "--out", "run"],
        vec!["train", "--out", "run"],
        vec!["train", "--data", "d", "--pool", "3", "--out", "run"],
    ] {
        let out = svdist_in(dir.path(), &args);
        assert!(!out.status.success(), "{args:?} was accepted");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("--online") || e.contains("--data"), "{args:?}: {e}");
    }
    assert!(listing(dir.path()).is_empty(), "nothing was written");
}
