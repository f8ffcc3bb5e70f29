//! `svdist train --resume`, `predict` and `train --config` as a user runs them: a resumed run
//! keeps its own config (a finished run is not extended to the default 2000 steps, and `--steps`
//! cannot shorten it), damaged checkpoints give way to the previous one with a message naming
//! the file, and a bad `--config` is refused naming the file and the key before anything is
//! written. The runs train on the WoodScape-shaped fixture, so nothing is rendered.

use std::path::Path;

mod common;
use common::{scratch, stderr, svdist_in};

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/tests/fixtures/woodscape");

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The command that trains `run`: six steps, a checkpoint every three.
fn args<'a>(run: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "train",
        "--data",
        FIXTURE,
        "--mode",
        "self-supervised",
        "--pose",
        "net",
        "--batch-size",
        "1",
        "--size",
        "64x64",
        "--base-channels",
        "4",
        "--config",
        "every3.json",
        "--out",
        run,
    ];
    a.extend_from_slice(extra);
    a
}

fn trained(dir: &Path, run: &str) {
    std::fs::write(dir.join("every3.json"), r#"{"checkpoint_every": 3, "log_every": 1}"#).unwrap();
    let out = svdist_in(dir, &args(run, &["--steps", "6"]));
    assert!(out.status.success(), "{}", stderr(&out));
}

fn latest_step(run: &Path) -> u64 {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("latest.json")).unwrap()).unwrap();
    v["step"].as_u64().unwrap()
}

fn damage(path: &Path) {
    let mut bytes = std::fs::read(path).unwrap();
    let start = bytes.len() / 2;
    for b in &mut bytes[start..start + 64] {
        *b ^= 0x5a;
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn resume_keeps_the_runs_own_config() {
    let dir = scratch("resume-config");
    trained(dir.path(), "run");
    let run = dir.path().join("run");
    let config = std::fs::read(run.join("config.json")).unwrap();

    // --resume alone, even with none of the original flags, finishes nothing more: the run has
    // its six steps. config.json is left as it was, and no NaN is reported.
    for extra in [&[][..], &["--steps", "6"][..]] {
        let mut a = vec!["train", "--data", FIXTURE, "--out", "run", "--resume"];
        a.extend_from_slice(extra);
        let out = svdist_in(dir.path(), &a);
        assert!(out.status.success(), "{}", stderr(&out));
        let said = stdout(&out);
        assert!(said.contains("6 steps") && said.contains("nothing to train"), "{said}");
        assert!(!said.contains("NaN"), "{said}");
        assert_eq!(latest_step(&run), 6);
        assert_eq!(std::fs::read(run.join("config.json")).unwrap(), config);
    }

    // Fewer steps than the run has is refused, saying how many it has.
    let out = svdist_in(dir.path(), &args("run", &["--steps", "3", "--resume"]));
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(e.contains("already has 6 steps") && e.contains("--steps 3"), "{e}");
    assert!(!stdout(&out).contains("NaN"));

    // A flag that contradicts the stored config is refused, naming the key and both values.
    let out = svdist_in(
        dir.path(),
        &[
            "train",
            "--data",
            FIXTURE,
            "--out",
            "run",
            "--resume",
            "--batch-size",
            "4",
        ],
    );
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("config.json") && e.contains("batch_size") && e.contains("1 → 4"),
        "{e}"
    );
    assert_eq!(std::fs::read(run.join("config.json")).unwrap(), config);
    assert_eq!(latest_step(&run), 6);

    // --steps is the flag that says otherwise: it extends the run.
    let out = svdist_in(dir.path(), &args("run", &["--steps", "8", "--resume"]));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("trained 8 steps"), "{}", stdout(&out));
    assert_eq!(latest_step(&run), 8);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(v["train"]["steps"], 8);
}

#[test]
fn damaged_checkpoints_fall_back_with_a_message_naming_the_file() {
    let dir = scratch("resume-damaged");
    trained(dir.path(), "run");
    let run = dir.path().join("run");
    let step = |n: u32| run.join(format!("checkpoints/step-{n:08}"));
    let predict = |dir: &Path| {
        svdist_in(
            dir,
            &[
                "predict",
                "--run",
                "run",
                "--image",
                &format!("{FIXTURE}/rgb_images/00000_FV.png"),
                "--calib",
                &format!("{FIXTURE}/calibration_data/calibration/00000_FV.json"),
                "--out",
                "pred",
            ],
        )
    };

    // predict on a damaged model.safetensors: step 3's weights, and stderr says why.
    damage(&step(6).join("model.safetensors"));
    let out = predict(dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("step-00000006/model.safetensors") && e.contains("damaged") && e.contains("step 3"),
        "{e}"
    );

    // --resume on a damaged model.bpk continues from step 3 and writes an intact step 6.
    damage(&step(6).join("model.bpk"));
    let out = svdist_in(dir.path(), &args("run", &["--resume"]));
    assert!(out.status.success(), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("step-00000006/model.bpk") && e.contains("falling back"),
        "{e}"
    );
    assert!(stdout(&out).contains("trained 6 steps"), "{}", stdout(&out));
    let out = predict(dir.path());
    assert!(
        out.status.success() && !stderr(&out).contains("damaged"),
        "{}",
        stderr(&out)
    );

    // Nothing intact left: a clear error naming the file, and a failing exit.
    damage(&step(6).join("optimizer.bpk"));
    damage(&step(3).join("optimizer.bpk"));
    let out = svdist_in(dir.path(), &args("run", &["--resume"]));
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("step-00000006/optimizer.bpk") && e.contains("no earlier intact checkpoint"),
        "{e}"
    );
    let out = predict(dir.path());
    assert!(!out.status.success());
    assert!(stderr(&out).contains("optimizer.bpk"), "{}", stderr(&out));
}

#[test]
fn a_bad_training_config_is_refused_naming_the_file_and_the_key() {
    let dir = scratch("train-config");
    let cases: &[(&str, &[&str])] = &[
        (
            r#"{"model": {"base_channels": "x"}}"#,
            &["`model.base_channels`", "invalid type"],
        ),
        (
            r#"{"model": {"base_chanels": 3}}"#,
            &["`model.base_chanels`", "unknown field"],
        ),
        (r#"{"steps": 0}"#, &["`steps` = 0"]),
        (r#"{"batch_size": 0}"#, &["`batch_size` = 0"]),
        (r#"{"batch_size": 1000000}"#, &["`batch_size` = 1000000"]),
        (r#"{"learning_rate": 1e300}"#, &["`learning_rate`"]),
        (r#"{"learning_rate": -1}"#, &["`learning_rate`"]),
        (r#"{"width": 0}"#, &["`width` = 0"]),
        (r#"{"height": 1048576}"#, &["`height` = 1048576"]),
        (r#"{"drop_at": 2}"#, &["`drop_at`"]),
        (r#"{"steps": 6,"#, &["EOF"]),
    ];
    for (i, (text, wanted)) in cases.iter().enumerate() {
        let file = format!("bad{i}.json");
        std::fs::write(dir.path().join(&file), text).unwrap();
        let out = svdist_in(
            dir.path(),
            &["train", "--data", FIXTURE, "--config", &file, "--out", "run"],
        );
        assert!(!out.status.success(), "{text} was accepted");
        let e = stderr(&out);
        assert!(e.contains(&file), "{text}: {e}");
        for w in *wanted {
            assert!(e.contains(w), "{text}: `{w}` missing from {e}");
        }
        assert!(!dir.path().join("run").exists(), "{text}: something was written");
    }
    // The same checks apply to the flags.
    for (flag, value, wanted) in [
        ("--steps", "0", "`steps` = 0"),
        ("--robust-scale", "0", "`self_supervised.robust_scale` = 0"),
        ("--pyramid", "5", "`self_supervised.pyramid` = 5"),
    ] {
        let out = svdist_in(
            dir.path(),
            &[
                "train",
                "--data",
                FIXTURE,
                "--mode",
                "self-supervised",
                flag,
                value,
                "--out",
                "run",
            ],
        );
        assert!(
            !out.status.success() && stderr(&out).contains(wanted),
            "{flag} {value}: {}",
            stderr(&out)
        );
        assert!(!dir.path().join("run").exists());
    }
}
