//! Adds an rpath to libmujoco for this package's tests and examples (mujoco-rs emits none), and
//! marks a build for other machines (`NSPG_WHEEL` set, as ci/wheel.sh does) with `cfg(nspg_wheel)`:
//! such a build bakes in no path of this source tree (the OGBench assets come with the package).
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=NSPG_WHEEL");
    println!("cargo::rustc-check-cfg=cfg(nspg_wheel)");
    if std::env::var_os("NSPG_WHEEL").is_some() {
        println!("cargo::rustc-cfg=nspg_wheel");
    }
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
