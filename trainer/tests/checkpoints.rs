//! Checkpoints on disk: each file's SHA-256 is recorded and checked on every load, a damaged
//! checkpoint gives way to the previous intact one (or fails naming the damaged file), old
//! checkpoints without checksums still load, a killed save's leftovers are removed, and two
//! identical runs write identical bytes with the same file modes.
//!
//! The runs train on the WoodScape-shaped fixture (self-supervised, the pose network): nothing is
//! rendered, so each run takes well under a second.

mod common;

use std::path::{Path, PathBuf};

use burn::prelude::Device;
use common::{serial, six_pose_net_steps, woodscape_fixture};
use svdist_trainer::eval::load_model;
use svdist_trainer::training::{TrainConfig, intact_checkpoint, latest_checkpoint, train};

fn trained() -> tempfile::TempDir {
    let run = tempfile::tempdir().unwrap();
    train(
        woodscape_fixture(),
        run.path(),
        &six_pose_net_steps(),
        false,
        &Device::flex(),
    )
    .unwrap();
    run
}

fn step_dir(run: &Path, step: usize) -> PathBuf {
    run.join(format!("checkpoints/step-{step:08}"))
}

/// Flips 64 bytes in the middle of a file.
fn damage(path: &Path) {
    let mut bytes = std::fs::read(path).unwrap();
    let start = bytes.len() / 2;
    for b in &mut bytes[start..start + 64] {
        *b ^= 0xa5;
    }
    std::fs::write(path, bytes).unwrap();
}

/// Every file under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_owned());
            }
        }
    }
    out.sort();
    out
}

fn copy_run(from: &Path) -> tempfile::TempDir {
    let to = tempfile::tempdir().unwrap();
    for f in files(from) {
        std::fs::create_dir_all(to.path().join(&f).parent().unwrap()).unwrap();
        std::fs::copy(from.join(&f), to.path().join(&f)).unwrap();
    }
    to
}

#[test]
fn a_damaged_checkpoint_falls_back_to_the_previous_one_or_fails_naming_the_file() {
    let _serial = serial();
    let device = Device::flex();
    let original = trained();
    for file in ["model.bpk", "optimizer.bpk", "model.safetensors"] {
        let run = copy_run(original.path());
        damage(&step_dir(run.path(), 6).join(file));
        // eval and predict load through load_model: it takes step 3's weights.
        let checkpoint = intact_checkpoint(run.path()).unwrap();
        assert_eq!(checkpoint.step, 3, "{file}");
        assert!(checkpoint.verified);
        load_model(run.path(), &device).unwrap();
        // --resume continues from step 3 and writes an intact step 6 again.
        let summary = train(woodscape_fixture(), run.path(), &six_pose_net_steps(), true, &device).unwrap();
        assert_eq!((summary.steps, summary.trained), (6, 3), "{file}");
        assert_eq!(intact_checkpoint(run.path()).unwrap().step, 6, "{file}");

        // With step 3 damaged too, nothing intact is left: every load fails naming the file.
        damage(&step_dir(run.path(), 6).join(file));
        damage(&step_dir(run.path(), 3).join(file));
        let Err(err) = load_model(run.path(), &device) else {
            panic!("{file}: a checkpoint loaded with both copies damaged");
        };
        let err = err.to_string();
        assert!(
            err.contains(&format!("step-00000006/{file}")) && err.contains("damaged"),
            "{err}"
        );
        let Err(err) = train(woodscape_fixture(), run.path(), &six_pose_net_steps(), true, &device) else {
            panic!("{file}: a run resumed with both checkpoints damaged");
        };
        let err = err.to_string();
        assert!(
            err.contains(&format!("step-00000006/{file}")) && err.contains("damaged"),
            "{err}"
        );
    }

    // A missing checksums.json in a run that records them is damage too.
    let run = copy_run(original.path());
    std::fs::remove_file(step_dir(run.path(), 6).join("checksums.json")).unwrap();
    assert_eq!(intact_checkpoint(run.path()).unwrap().step, 3);
}

#[test]
fn checkpoints_without_checksums_still_load() {
    let _serial = serial();
    let run = trained();
    // A run written before checksums: no checksums.json, and a latest.json without the flag.
    for step in [3, 6] {
        std::fs::remove_file(step_dir(run.path(), step).join("checksums.json")).unwrap();
    }
    std::fs::write(
        run.path().join("latest.json"),
        r#"{"step": 6, "checkpoint": "checkpoints/step-00000006"}"#,
    )
    .unwrap();
    let checkpoint = intact_checkpoint(run.path()).unwrap();
    assert_eq!(checkpoint.step, 6);
    assert!(!checkpoint.verified);
    load_model(run.path(), &Device::flex()).unwrap();
    let more = TrainConfig {
        steps: 7,
        ..six_pose_net_steps()
    };
    train(woodscape_fixture(), run.path(), &more, true, &Device::flex()).unwrap();
    let checkpoint = intact_checkpoint(run.path()).unwrap();
    assert_eq!(checkpoint.step, 7);
    assert!(checkpoint.verified, "new checkpoints get checksums");
}

#[test]
fn two_identical_runs_write_identical_checkpoints_with_the_same_modes() {
    let _serial = serial();
    let (a, b) = (trained(), trained());
    let listing = files(a.path());
    assert_eq!(listing, files(b.path()));
    assert!(listing.iter().any(|f| f.ends_with("model.safetensors")));
    for f in &listing {
        // The metrics log holds timings (images/s), which no two runs share.
        if f.ends_with("metrics.jsonl") {
            continue;
        }
        assert!(
            std::fs::read(a.path().join(f)).unwrap() == std::fs::read(b.path().join(f)).unwrap(),
            "{} differs between two identical runs",
            f.display()
        );
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let expected = mode(&a.path().join("config.json"));
        for f in &listing {
            assert_eq!(
                mode(&a.path().join(f)),
                expected,
                "{} has another mode than config.json",
                f.display()
            );
        }
    }
}

#[test]
fn a_killed_saves_leftovers_are_removed_on_resume_and_nothing_else() {
    let _serial = serial();
    let run = trained();
    // The state after a kill during step 6's save: step 6 never became current.
    std::fs::remove_dir_all(step_dir(run.path(), 6)).unwrap();
    std::fs::write(
        run.path().join("latest.json"),
        r#"{"step": 3, "checkpoint": "checkpoints/step-00000003", "checksums": true}"#,
    )
    .unwrap();
    // A pid that cannot be running (above Linux's pid_max).
    let dead = 4_194_999;
    let stale = [
        step_dir(run.path(), 3).join(format!("model.safetensors.{dead}-2.tmp")),
        step_dir(run.path(), 3).join(format!(".optimizer.bpk.{dead}.tmp")),
        run.path().join(format!(".latest.json.{dead}.tmp")),
    ];
    let foreign = [
        step_dir(run.path(), 3).join("notes.tmp"),
        step_dir(run.path(), 3).join("model.safetensors.bak"),
        run.path().join("my.model.safetensors.12-3.tmp"),
    ];
    for f in stale.iter().chain(&foreign) {
        std::fs::write(f, b"").unwrap();
    }
    train(
        woodscape_fixture(),
        run.path(),
        &six_pose_net_steps(),
        true,
        &Device::flex(),
    )
    .unwrap();
    assert_eq!(latest_checkpoint(run.path()).unwrap().0, 6);
    for f in &stale {
        assert!(!f.exists(), "{} survived the resume", f.display());
    }
    for f in &foreign {
        assert!(f.exists(), "{} is not ours, yet was removed", f.display());
    }
}
