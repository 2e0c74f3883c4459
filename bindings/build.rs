//! Rpaths to libmujoco: the build's `.deps` folder (tests, `maturin develop`) and, for the
//! extension module only, `$ORIGIN/../mujoco`, where an installed wheel finds
//! `site-packages/mujoco/libmujoco.so.3.17.0` from its `mujoco==3.17.0` dependency.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=NSPG_WHEEL");
    // A wheel for other machines (ci/wheel.sh) finds libmujoco only in the mujoco wheel.
    if let (Ok(dir), Err(_)) = (std::env::var("MUJOCO_DYNAMIC_LINK_DIR"), std::env::var("NSPG_WHEEL")) {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    // Literal `$ORIGIN` (rustc runs the linker without a shell); test binaries keep the absolute rpath.
    println!("cargo::rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN/../mujoco");
}
