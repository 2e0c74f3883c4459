//! Without a usable GL, rendering is an error that says what to install, never a process exit.
//! A separate test binary: it changes the process environment before any rendering.

use nspg_envs::{ResetOptions, make};

#[test]
fn missing_egl_or_unsupported_backend_is_a_clear_error() {
    let mut e = make("Hopper-v5", &serde_json::json!({"width": 32, "height": 32})).expect("make");
    e.reset(Some(0), &ResetOptions::default()).expect("reset");
    // SAFETY: the only test in this binary, run before any other thread reads the environment.
    unsafe { std::env::set_var("MUJOCO_GL", "glfw") };
    let msg = e.render().expect_err("glfw is not supported").to_string();
    assert!(msg.contains("MUJOCO_GL") && msg.contains("valid values: egl"), "{msg}");
    // SAFETY: as above.
    unsafe {
        std::env::remove_var("MUJOCO_GL");
        std::env::set_var("NSPG_EGL_LIBRARY", "/nonexistent/libEGL.so.1");
    }
    let msg = e.render().expect_err("no EGL library").to_string();
    assert!(msg.contains("libegl1 libegl-mesa0 libgl1-mesa-dri"), "{msg}");
    // Pixel observations fail the same way, at reset.
    let mut p = make("Hopper-v5", &serde_json::json!({"obs_type": "pixels", "width": 32, "height": 32})).expect("make");
    let msg = p.reset(Some(0), &ResetOptions::default()).expect_err("no EGL").to_string();
    assert!(msg.contains("apt-get install"), "{msg}");
    // The env still steps without rendering.
    assert!(e.step(&[0.0; 3]).is_ok());
}
