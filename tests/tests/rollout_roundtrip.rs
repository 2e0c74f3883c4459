//! envs::run_episode → datasets: a recorded trajectory reads back exactly as the env ran.

use nspg_cli::cmd::rollout::write_trajectory;
use nspg_datasets::{Array, read_npz};
use nspg_envs::{make, run_episode};
use nspg_tests::{direct_observations, random_actions};

#[test]
fn trajectory_file_matches_a_direct_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    for id in ["HalfCheetah-v5", "Ant-v5", "walker2d-expert-v2"] {
        let mut env = make(id, &serde_json::Value::Null).expect("make");
        let rows = random_actions(env.as_ref(), 120, 4);
        let t = run_episode(env.as_mut(), 9, &nspg_envs::ResetOptions::default(), None, &rows).expect("episode");
        let path = dir.path().join(format!("{id}.npz"));
        write_trajectory(&path, &t).expect("write");
        let back = read_npz(&path).expect("read");
        let Some(Array::F64(obs)) = back.get("obs") else { panic!("obs missing or not f64") };
        let direct = direct_observations(id, 9, &rows);
        assert_eq!(obs.shape(), &[direct.len(), direct[0].len()]);
        for (i, row) in direct.iter().enumerate() {
            assert_eq!(obs.slice(ndarray::s![i, ..]).to_vec(), *row, "{id} row {i}");
        }
        let Some(Array::Bool(term)) = back.get("terminated") else { panic!("terminated") };
        assert_eq!(term.len(), direct.len() - 1);
        for key in ["reward", "truncated", "qpos", "qvel"] {
            assert!(back.contains_key(key), "{id}: {key}");
        }
    }
}

#[test]
fn quickstart_writes_datasets_and_a_report() {
    let dir = tempfile::tempdir().expect("tempdir");
    let q = nspg_cli::cmd::quickstart::QuickstartConfig { transitions: 300, train_steps: 30, eval_episodes: 1, seed: 1 };
    let md = nspg_cli::cmd::quickstart::quickstart(dir.path(), &q).expect("quickstart");
    assert!(
        md.contains("hopper-random-v2") && md.contains("hopper-medium-v2") && md.contains("steps/s") && md.contains("final score"),
        "{md}"
    );
    // No env speed figures from a run this short: the report points to the benchmark instead.
    assert!(!md.contains("raw mj_step bound") && md.contains("nspg bench envs"), "{md}");
    // The medium data comes from the committed SAC snapshot, which the quickstart also writes out.
    assert!(dir.path().join("behaviour/hopper-sac-medium/actor.ot").is_file());
    let medium = nspg_datasets::read_arrays(&dir.path().join("hopper-medium-v2_sac.hdf5")).expect("medium dataset");
    assert_eq!(medium["observations"].shape(), &[300, 11]);
    assert!(dir.path().join("report.md").is_file() && dir.path().join("report.json").is_file());
    let data = nspg_datasets::read_arrays(&dir.path().join("hopper-random-v2_random.hdf5")).expect("dataset");
    assert_eq!(data["observations"].shape(), &[300, 11]);
    assert_eq!(data["actions"].shape(), &[300, 3]);
    assert_eq!(data["terminals"].shape(), &[300]);
}
