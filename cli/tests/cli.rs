//! The `nspg` binary from outside: bad input gives a clear message and a non-zero exit.

use std::process::Command;

fn nspg(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(args).output().expect("run nspg");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn write_actions(path: &std::path::Path, rows: usize, cols: usize, fill: f64) {
    use ndarray_npy::WriteNpyExt;
    let a = ndarray::Array2::<f64>::from_elem((rows, cols), fill);
    a.write_npy(std::fs::File::create(path).expect("create")).expect("write");
}

#[test]
fn list_shows_the_registry() {
    let (code, out, _) = nspg(&["list"]);
    assert_eq!(code, 0);
    for id in ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5", "hopper-medium-replay-v2"] {
        assert!(out.contains(id), "{id} missing from:\n{out}");
    }
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child =
        Command::new(env!("CARGO_BIN_EXE_nspg")).arg("list").stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn");
    // Close the read end at once, as `| head -0` would.
    drop(child.stdout.take());
    let mut err = String::new();
    child.stderr.take().expect("stderr").read_to_string(&mut err).expect("read");
    let status = child.wait().expect("wait");
    assert!(!err.contains("panicked"), "{err}");
    assert!(status.success() || status.code().is_none(), "{status:?}");
}

#[test]
fn rollout_errors_are_clear() {
    let dir = tempfile::tempdir().expect("tempdir");
    let acts = dir.path().join("a.npy");
    let out = dir.path().join("t.npz");
    let (a, o) = (acts.to_str().expect("utf8"), out.to_str().expect("utf8"));

    write_actions(&acts, 5, 2, 0.0);
    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v5", "--actions", a, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("expected (steps, 3)"), "{err}");
    assert!(!out.exists(), "nothing is written on error");

    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v9", "--actions", a, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("unknown environment id 'Hopper-v9'") && err.contains("Hopper-v5"), "{err}");

    write_actions(&acts, 5, 3, f64::NAN);
    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v5", "--actions", a, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("step 0") && err.contains("entry 0 is not finite"), "{err}");

    std::fs::write(&acts, b"garbage").expect("write");
    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v5", "--actions", a, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("a.npy"), "{err}");

    write_actions(&acts, 5, 3, 0.0);
    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v5", "--kwargs", "{bad", "--actions", a, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("--kwargs") && err.contains("not valid JSON"), "{err}");

    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v5", "--actions", a, "--init-state", a, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("a.npy"), "{err}");

    let (code, _, err) = nspg(&["rollout", "--env", "Hopper-v5", "--actions", a, "--out", o]);
    assert_eq!(code, 0, "{err}");
    assert!(out.exists());
}

#[test]
fn render_writes_a_gif_and_png_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let gif = dir.path().join("sub/ep.gif");
    let pngs = dir.path().join("frames");
    let (g, p) = (gif.to_str().expect("utf8"), pngs.to_str().expect("utf8"));
    let kw = r#"{"width": 48, "height": 32, "render_quality": "fast"}"#;
    let (code, _, err) = nspg(&["render", "--env", "HalfCheetah-v5", "--kwargs", kw, "--steps", "4", "--out", g, "--png-dir", p]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&gif).expect("gif");
    assert!(bytes.starts_with(b"GIF89a"), "not a GIF");
    assert_eq!(u16::from_le_bytes([bytes[6], bytes[7]]), 48, "GIF width");
    let n = std::fs::read_dir(&pngs).expect("pngs").count();
    assert_eq!(n, 5, "reset frame + 4 steps");
    assert!(std::fs::read(pngs.join("frame_00004.png")).expect("png").starts_with(b"\x89PNG"));
}

#[test]
fn render_errors_are_clear() {
    let dir = tempfile::tempdir().expect("tempdir");
    let gif = dir.path().join("ep.gif");
    let g = gif.to_str().expect("utf8");
    let (code, _, err) = nspg(&["render", "--env", "Hopper-v5", "--policy", "x.ckpt", "--out", g]);
    assert_ne!(code, 0);
    assert!(err.contains("x.ckpt") && err.contains("not a checkpoint"), "{err}");
    let (code, _, err) = nspg(&["render", "--env", "Hopper-v5", "--kwargs", r#"{"camera_name": "top"}"#, "--out", g]);
    assert_ne!(code, 0);
    assert!(err.contains("no camera named 'top'") && err.contains("track"), "{err}");
    assert!(!gif.exists(), "nothing is written on error");
}

#[test]
fn a_pixel_agent_trains_from_the_command_line() {
    // The visual path's CI smoke test: `nspg dataset generate` with pixel kwargs, then
    // `nspg train --env-kwargs` with the encoder, a frame stack and crops, tiny networks.
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("px.hdf5");
    let kw = r#"{"obs_type": "pixels", "width": 64, "height": 64, "render_quality": "fast"}"#;
    let d = data.to_str().expect("utf8");
    let (code, _, err) = nspg(&["dataset", "generate", "--env", "Hopper-v5", "--kwargs", kw, "--steps", "120", "--out", d]);
    assert_eq!(code, 0, "{err}");
    let run = dir.path().join("run");
    let r = run.to_str().expect("utf8");
    let sets = [
        "agent.encoder=\"impala_small\"",
        "train.frame_stack=3",
        "train.p_aug=0.5",
        "agent.hidden_dims=[16,16]",
        "agent.num_critics=2",
        "agent.num_target_samples=2",
        "agent.eval_candidates=2",
        "train.batch_size=4",
        "train.eval_episodes=1",
        "train.cuda_if_available=false",
    ];
    let mut args = vec!["train", "--algo", "dac", "--task", "Hopper-v5", "--dataset", d, "--steps", "3", "--env-kwargs", kw, "--out", r];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let (code, out, err) = nspg(&args);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("summary JSON");
    assert_eq!(summary["steps"], 3);
    assert!(summary["final_score"].as_f64().is_some_and(f64::is_finite), "{summary}");
    // --env-kwargs must be a JSON object.
    let (code, _, err) =
        nspg(&["train", "--algo", "bc", "--task", "Hopper-v5", "--dataset", d, "--env-kwargs", "[1]", "--out", r, "--force"]);
    assert_ne!(code, 0);
    assert!(err.contains("--env-kwargs must be a JSON object"), "{err}");
}

#[test]
fn ogbench_play_data_and_dataset_info_from_the_command_line() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("puzzle-3x3-play-v0.npz");
    let o = out.to_str().expect("utf8");
    let args = ["dataset", "generate", "--env", "puzzle-3x3-play-v0", "--episodes", "2", "--episode-steps", "21", "--out", o];
    let (code, stdout, err) = nspg(&args);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&stdout).expect("summary");
    assert_eq!((s["train_rows"].as_u64(), s["env_id"].as_str()), (Some(42), Some("puzzle-3x3-v0")));
    let (code, stdout, err) = nspg(&["dataset", "info", o, "--json"]);
    assert_eq!(code, 0, "{err}");
    let info: serde_json::Value = serde_json::from_str(&stdout).expect("info JSON");
    assert_eq!(info["format"], "ogbench");
    assert_eq!((info["episodes"].as_u64(), info["transitions"].as_u64()), (Some(2), Some(40)));
    assert!(info["reward_sum"].is_null());
    // Flags of the other kind of dataset are errors, not silently ignored.
    let (code, _, err) = nspg(&["dataset", "generate", "--env", "puzzle-3x3-play-v0", "--kwargs", "{\"width\": 8}", "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("--kwargs does not apply"), "{err}");
    let (code, _, err) = nspg(&["dataset", "info", o, "--format", "minari"]);
    assert_ne!(code, 0);
    assert!(err.contains("d4rl or ogbench"), "{err}");
}
