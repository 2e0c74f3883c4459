//! Bad but plausible input gets an error naming the problem, never a panic or a process exit.

use nspg_envs::{EnvError, ResetOptions, make};
use serde_json::json;

fn model_file(dir: &tempfile::TempDir, name: &str, xml: &str) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, xml).expect("write model");
    p.display().to_string()
}

#[test]
fn a_user_model_without_the_joints_or_actuators_a_task_reads_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one_joint = model_file(
        &dir,
        "slider.xml",
        r#"<mujoco><worldbody><body><joint name="x" type="slide"/><geom size=".1"/></body></worldbody>
           <actuator><motor joint="x"/></actuator></mujoco>"#,
    );
    for id in ["Hopper-v5", "Walker2d-v5", "hopper-medium-v2"] {
        let msg = make(id, &json!({"xml_file": one_joint})).expect_err("too few joints").to_string();
        assert!(msg.contains("slider.xml") && msg.contains("rootx, rootz, rooty"), "{id}: {msg}");
    }
    let no_actuator =
        model_file(&dir, "passive.xml", r#"<mujoco><worldbody><body><joint type="free"/><geom size=".1"/></body></worldbody></mujoco>"#);
    for id in ["Ant-v5", "HalfCheetah-v5", "Hopper-v5"] {
        let err = make(id, &json!({"xml_file": no_actuator})).expect_err("no actuators");
        assert!(matches!(err, EnvError::ModelMismatch { .. }), "{id}: {err}");
        assert!(err.to_string().contains("no actuators"), "{id}: {err}");
    }
}

#[test]
fn a_nul_byte_in_a_name_is_an_error_naming_the_key() {
    for (id, key) in [("Hopper-v5", "camera_name"), ("Ant-v5", "main_body"), ("Hopper-v5", "xml_file"), ("Ant-v5", "render_mode")] {
        let msg = make(id, &json!({key: "tor\u{0}so"})).expect_err("NUL byte").to_string();
        assert!(msg.contains(key) && msg.contains("NUL"), "{id} {key}: {msg}");
    }
}

#[test]
fn a_max_geom_that_would_make_mujoco_exit_is_an_error() {
    let msg = make("Hopper-v5", &json!({"max_geom": 2147483647u64, "render_mode": "rgb_array"})).expect_err("huge max_geom").to_string();
    assert!(msg.contains("max_geom") && msg.contains("1000000"), "{msg}");
    // The largest accepted value still renders.
    let mut e = make("Hopper-v5", &json!({"max_geom": 1000000, "width": 16, "height": 16})).expect("make");
    e.reset(Some(0), &ResetOptions::default()).expect("reset");
    e.render().expect("render with max_geom 1e6");
}

#[test]
fn a_mujoco_error_at_run_time_is_an_error_value_not_a_process_exit() {
    // A model whose <size memory> is too small compiles, then overflows MuJoCo's stack in the
    // reset's mj_forward: mju_error, which used to end the process (exit code 1, no message).
    let dir = tempfile::tempdir().expect("tempdir");
    let hopper = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/hopper.xml")).expect("hopper.xml");
    let small = hopper.replacen("<mujoco model=\"hopper\">", "<mujoco model=\"hopper\"><size memory=\"6K\"/>", 1);
    assert_ne!(small, hopper, "the model tag was found");
    let path = model_file(&dir, "hopper-6k.xml", &small);
    let mut env = make("Hopper-v5", &json!({"xml_file": path})).expect("the model compiles");
    for _ in 0..2 {
        match env.reset(Some(0), &ResetOptions::default()) {
            Err(EnvError::Mujoco(m)) => assert!(m.contains("mj_stackAlloc") && m.contains("memory"), "{m}"),
            other => panic!("expected a MuJoCo error, got {other:?}"),
        }
        // No half-started episode.
        assert!(matches!(env.step(&[0.0; 3]), Err(EnvError::StepBeforeReset)));
    }
    // Other envs in the process are untouched.
    let mut ok = make("Hopper-v5", &json!(null)).expect("make");
    ok.reset(Some(0), &ResetOptions::default()).expect("reset");
    ok.step(&[0.0; 3]).expect("step");
}
