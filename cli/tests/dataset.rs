//! `nspg dataset`: generated files in D4RL's layout (exact states, flags, alignment),
//! `qlearning_dataset`'s edge cases on a fixture, HDF5 and npz giving the same transitions,
//! and clear errors for bad files.

use std::path::Path;

use ndarray::{ArrayD, IxDyn};
use nspg_agents::data::load;
use nspg_behaviour::generate::{GenerateConfig, generate};
use nspg_cli::cmd::dataset::{convert_qlearning, describe};
use nspg_datasets::{Array, read_arrays, write_hdf5, write_npz};
use nspg_envs::{State, make};

fn args(env: &str, steps: usize, out: &Path) -> GenerateConfig {
    GenerateConfig {
        env: env.into(),
        kwargs: serde_json::Value::Null,
        steps: Some(steps),
        seed: 3,
        policy: None,
        noise: None,
        out: out.to_path_buf(),
        play: Default::default(),
    }
}

fn f32s(a: &Array) -> Vec<f32> {
    match a {
        Array::F32(x) => x.iter().copied().collect(),
        other => panic!("expected float32, got shape {:?}", other.shape()),
    }
}

fn bools(a: &Array) -> Vec<bool> {
    match a {
        Array::Bool(x) => x.iter().copied().collect(),
        other => panic!("expected bool, got shape {:?}", other.shape()),
    }
}

fn f64s(a: &Array) -> Vec<f64> {
    match a {
        Array::F64(x) => x.iter().copied().collect(),
        other => panic!("expected float64, got shape {:?}", other.shape()),
    }
}

#[test]
fn generated_file_has_d4rl_layout_and_exact_states() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("hopper.hdf5");
    let n = 1500;
    let s = generate(&args("hopper-random-v2", n, &path), &mut |_| {}).expect("generate");
    assert_eq!(s.transitions, n);
    let f = read_arrays(&path).expect("read");
    let (obs, act) = (f32s(&f["observations"]), f32s(&f["actions"]));
    let (term, tout) = (bools(&f["terminals"]), bools(&f["timeouts"]));
    let (qpos, qvel) = (f64s(&f["infos/qpos"]), f64s(&f["infos/qvel"]));
    assert_eq!((obs.len(), act.len(), term.len(), tout.len()), (n * 11, n * 3, n, n));
    assert_eq!(f["rewards"].shape(), &[n]);
    assert!(act.iter().all(|a| (-1.0..=1.0).contains(a)), "random actions lie in the action box");
    // Every row's stored state reproduces its observation; the row after a terminal is a reset.
    let mut env = make("hopper-random-v2", &serde_json::Value::Null).expect("make");
    for i in 0..n {
        let st = State { qpos: qpos[i * 6..(i + 1) * 6].to_vec(), qvel: qvel[i * 6..(i + 1) * 6].to_vec() };
        env.set_state(&st).expect("set_state");
        let o: Vec<f32> = env.observation().to_f64().iter().map(|&x| x as f32).collect();
        assert_eq!(o, obs[i * 11..(i + 1) * 11], "row {i}");
        if i > 0 && term[i - 1] {
            assert!((st.qpos[1] - 1.25).abs() < 0.01, "row {i} follows a terminal but is not a reset state");
        }
    }
    // Random Hopper falls within ~20-60 steps: many terminals, no time limit; the last row ends the data.
    let episodes = term.iter().filter(|&&t| t).count();
    assert!(episodes > 10 && s.episodes >= episodes, "{episodes} terminals, {} episodes", s.episodes);
    assert!(term[n - 1] || tout[n - 1], "the last row ends an episode");
    assert_eq!(tout.iter().filter(|&&t| t).count(), usize::from(!term[n - 1]));
    let info = describe(&path, None).expect("describe");
    assert!(info.contains("infos/qpos") && info.contains("@env_id = hopper-random-v2"), "{info}");
    assert!(info.contains("D4RL-normalised mean return (hopper-random-v2)"), "{info}");
    let info = describe(&path, Some("hopper-medium-v2")).expect("another hopper id");
    assert!(info.contains("D4RL-normalised mean return (hopper-medium-v2)"), "{info}");
    assert!(!info.contains("warning"), "{info}");
    let info = describe(&path, Some("walker2d-medium-v2")).expect("walker's scale");
    assert!(info.contains("warning: its observations have shape [11] per row, but --env walker2d-medium-v2 has [17]"), "{info}");
    assert!(info.contains("its actions have shape [3] per row, but --env walker2d-medium-v2 has [6]"), "{info}");
}

#[test]
fn time_limit_rows_are_timeouts_and_qlearning_drops_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cheetah.npz");
    // HalfCheetah never terminates: 2 full episodes of 1000 steps, then 200 cut by the data end.
    generate(&args("halfcheetah-random-v2", 2200, &path), &mut |_| {}).expect("generate");
    let f = read_arrays(&path).expect("read");
    let tout = bools(&f["timeouts"]);
    let at: Vec<usize> = (0..tout.len()).filter(|&i| tout[i]).collect();
    assert_eq!(at, vec![999, 1999, 2199]);
    assert!(bools(&f["terminals"]).iter().all(|t| !t));
    let d = load(&path).expect("load");
    // qlearning_dataset: rows 999 and 1999 are timeouts (dropped), and the last row has no successor.
    assert_eq!(d.len(), 2200 - 3);
    assert_eq!(d.trajectory_returns().len(), 3);
    let q = dir.path().join("q.npz");
    assert_eq!(convert_qlearning(&path, &q).expect("convert"), 2197);
    let back = read_arrays(&q).expect("read");
    let next = f32s(&back["next_observations"]);
    let obs = f32s(&f["observations"]);
    // Transition 999 of the export is row 1000 → 1001 of the file (row 999 was dropped).
    assert_eq!(next[999 * 17..1000 * 17], obs[1001 * 17..1002 * 17]);
}

/// A 7-row fixture with D4RL's quirks: (N, 1) rewards, a terminal at row 2, a timeout at row 4.
fn fixture() -> Vec<(&'static str, Array)> {
    let obs: Vec<f32> = (0..7).flat_map(|i| [i as f32, 10.0 + i as f32]).collect();
    let act: Vec<f32> = (0..7).map(|i| 0.25 * i as f32 - 0.75).collect();
    vec![
        ("observations", Array::F32(ArrayD::from_shape_vec(IxDyn(&[7, 2]), obs).expect("shape"))),
        ("actions", Array::F32(ArrayD::from_shape_vec(IxDyn(&[7, 1]), act).expect("shape"))),
        ("rewards", Array::F32(ArrayD::from_shape_vec(IxDyn(&[7, 1]), (0..7).map(|i| i as f32).collect()).expect("shape"))),
        (
            "terminals",
            Array::Bool(ArrayD::from_shape_vec(IxDyn(&[7]), vec![false, false, true, false, false, false, false]).expect("shape")),
        ),
        (
            "timeouts",
            Array::Bool(ArrayD::from_shape_vec(IxDyn(&[7]), vec![false, false, false, false, true, false, false]).expect("shape")),
        ),
    ]
}

#[test]
fn qlearning_edge_cases_on_a_fixture_in_both_formats() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (h5, npz) = (dir.path().join("f.hdf5"), dir.path().join("f.npz"));
    write_hdf5(&h5, &fixture(), &[], true).expect("hdf5");
    write_npz(&npz, &fixture(), false).expect("npz");
    let a = load(&h5).expect("hdf5 load");
    let b = load(&npz).expect("npz load");
    assert_eq!(a, b, "same arrays, same transitions, whatever the container");
    // Kept: 0→1, 1→2, 2→3 (terminal), 3→4, 5→6. Dropped: row 4 (timeout) and row 6 (last).
    let kept = [0usize, 1, 2, 3, 5];
    assert_eq!(a.len(), kept.len());
    for (t, &i) in kept.iter().enumerate() {
        assert_eq!(a.observations[t * 2..t * 2 + 2], [i as f32, 10.0 + i as f32], "obs of transition {t}");
        assert_eq!(a.next_observations[t * 2..t * 2 + 2], [(i + 1) as f32, 11.0 + i as f32], "next obs of transition {t}");
        assert_eq!(a.rewards[t], i as f32);
        assert_eq!(a.terminals[t], i == 2);
    }
    // Action 0 is -0.75; row 6 would be 0.75: clipping to ±(1 − 1e-5) leaves both.
    assert_eq!(a.actions[0], -0.75);
    // Episode ends: the terminal (2), the row before the timeout (3) and the last kept row.
    assert_eq!(a.episode_ends, vec![false, false, true, true, true]);
}

#[test]
fn bad_files_are_errors_that_name_the_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("no_rewards.hdf5");
    let arrays: Vec<_> = fixture().into_iter().filter(|(k, _)| *k != "rewards").collect();
    write_hdf5(&path, &arrays, &[], false).expect("write");
    let err = load(&path).expect_err("missing rewards").to_string();
    assert!(err.contains("no_rewards.hdf5") && err.contains("missing rewards") && err.contains("observations"), "{err}");
    let short = dir.path().join("short.hdf5");
    let mut arrays = fixture();
    arrays[3] = ("terminals", Array::Bool(ArrayD::from_elem(IxDyn(&[5]), false)));
    write_hdf5(&short, &arrays, &[], false).expect("write");
    let err = load(&short).expect_err("lengths").to_string();
    assert!(err.contains("lengths differ"), "{err}");
    let junk = dir.path().join("junk.hdf5");
    std::fs::write(&junk, b"\x89HDF\r\n\x1a\n but nothing after the signature").expect("write");
    let err = load(&junk).expect_err("junk").to_string();
    assert!(err.contains("junk.hdf5") && err.contains("HDF5"), "{err}");
    let e = generate(&args("NoSuchEnv-v0", 10, &dir.path().join("x.hdf5")), &mut |_| {}).expect_err("unknown env").to_string();
    assert!(e.contains("NoSuchEnv-v0"), "{e}");
    let e = generate(&GenerateConfig { noise: Some(f64::NAN), ..args("Hopper-v5", 10, &dir.path().join("x.hdf5")) }, &mut |_| {})
        .expect_err("nan");
    assert!(e.to_string().contains("--noise"), "{e}");
    assert!(!dir.path().join("x.hdf5").exists(), "nothing written for a refused request");
}

#[test]
fn pixel_observations_are_stored_as_uint8_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("px.hdf5");
    let kwargs = serde_json::json!({"obs_type": "pixels", "width": 24, "height": 16, "render_quality": "fast"});
    generate(&GenerateConfig { kwargs: kwargs.clone(), ..args("Hopper-v5", 30, &path) }, &mut |_| {}).expect("generate");
    let f = read_arrays(&path).expect("read");
    let Array::U8(obs) = &f["observations"] else { panic!("pixel observations must be uint8") };
    assert_eq!(obs.shape(), &[30, 16, 24, 3]);
    // Row 0 is the reset frame: the stored state renders to the same bytes.
    let mut env = make("Hopper-v5", &kwargs).expect("make");
    env.reset(Some(0), &nspg_envs::ResetOptions::default()).expect("reset");
    let (qpos, qvel) = (f64s(&f["infos/qpos"]), f64s(&f["infos/qvel"]));
    env.set_state(&State { qpos: qpos[..6].to_vec(), qvel: qvel[..6].to_vec() }).expect("set_state");
    let frame = env.render().expect("render");
    assert_eq!(frame.rgb, obs.iter().take(16 * 24 * 3).copied().collect::<Vec<u8>>());
    assert!(describe(&path, None).expect("describe").contains("[30, 16, 24, 3]"));
}

#[test]
fn an_unwritable_output_is_refused_before_any_work() {
    let dir = tempfile::tempdir().expect("tmp");
    // A directory as --out, and a folder under a regular file (cannot be created).
    let file = dir.path().join("plain");
    std::fs::write(&file, b"x").expect("write");
    for (out, want) in [(dir.path().to_path_buf(), "is a directory"), (file.join("sub/data.hdf5"), "cannot create the folder")] {
        let t0 = std::time::Instant::now();
        let args = nspg_behaviour::generate::GenerateConfig {
            env: "Hopper-v5".into(),
            kwargs: serde_json::Value::Null,
            policy: None,
            noise: None,
            play: Default::default(),
            steps: Some(1_000_000),
            seed: 0,
            out: out.clone(),
        };
        let err = format!("{:#}", nspg_behaviour::generate::generate(&args, &mut |_| {}).expect_err("refused"));
        assert!(err.contains(want) && err.contains(&out.display().to_string()), "{err}");
        assert!(t0.elapsed().as_secs_f64() < 5.0, "the refusal came after collecting");
    }
}

#[test]
fn mix_and_qlearning_refuse_to_write_over_their_input_and_a_damaged_hdf5_says_so() {
    use nspg_cli::cmd::dataset::mix_files;
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("hopper.hdf5");
    generate(&args("Hopper-v5", 40, &path), &mut |_| {}).expect("generate");
    let before = std::fs::read(&path).expect("read");
    // The same file by another spelling of its path is still the input.
    let other_spelling = dir.path().join(".").join("hopper.hdf5");
    let e = mix_files(&[path.clone(), path.clone()], &[], &other_spelling, None).expect_err("out is an input").to_string();
    assert!(e.contains("is the input") && e.contains("hopper.hdf5"), "{e}");
    let e = convert_qlearning(&path, &path).expect_err("out is the input").to_string();
    assert!(e.contains("is the input"), "{e}");
    assert_eq!(std::fs::read(&path).expect("read"), before, "the input is untouched");
    // Another output is written as before.
    let mixed = dir.path().join("mixed.hdf5");
    let s = mix_files(&[path.clone(), path.clone()], &[], &mixed, None).expect("mix");
    assert_eq!(s["rows"], 80, "{s}");
    // A file named .hdf5 without HDF5's signature is reported by the HDF5 reader, not as NumPy.
    let junk = dir.path().join("junk.hdf5");
    std::fs::write(&junk, b"not a dataset").expect("write");
    let e = mix_files(&[path, junk], &[], &dir.path().join("m.hdf5"), None).expect_err("junk").to_string();
    assert!(e.contains("junk.hdf5: not a readable HDF5 file") && e.contains("no HDF5 signature") && !e.contains("NumPy"), "{e}");
    assert!(!dir.path().join("m.hdf5").exists(), "nothing written for a refused mix");
}
