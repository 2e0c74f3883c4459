//! The OGBench manipulation scenes compile with the sizes of envs.md §5.2's table, the arm's PD
//! gains edited as `post_compilation` does, and a missing asset folder is an error that says to
//! run `ci/setup.sh` (the array-by-array comparison with ogbench is
//! `tests/parity/test_manip_models.py`).

use mujoco_rs::prelude::*;
use nspg_envs::manipulation::scene::{ARM_KP, Objects, SceneOptions, compile, compile_with};

#[test]
fn scenes_have_the_reference_sizes_and_gains() {
    // (objects, nbody, njnt, nq, nv, nu, ngeom, nmesh, nmocap, neq, ntendon)
    let table = [
        (Objects::Cubes(1), 26, 15, 21, 20, 7, 64, 28, 1, 3, 1),
        (Objects::Cubes(2), 28, 16, 28, 26, 7, 66, 28, 2, 3, 1),
        (Objects::Buttons(3, 3), 42, 23, 23, 23, 7, 170, 33, 0, 3, 1),
        (Objects::Buttons(4, 4), 56, 30, 30, 30, 7, 254, 33, 0, 3, 1),
        // Each cube adds its body and target (a mocap), a free joint and two geoms; each button
        // two bodies, a slide joint and twelve geoms.
        (Objects::Cubes(3), 30, 17, 35, 32, 7, 68, 28, 3, 3, 1),
        (Objects::Cubes(4), 32, 18, 42, 38, 7, 70, 28, 4, 3, 1),
        (Objects::Cubes(8), 40, 22, 70, 62, 7, 78, 28, 8, 3, 1),
        (Objects::Buttons(4, 5), 64, 34, 34, 34, 7, 302, 33, 0, 3, 1),
        (Objects::Buttons(4, 6), 72, 38, 38, 38, 7, 350, 33, 0, 3, 1),
        // scene: a cube, two buttons, the drawer (two bodies, a virtual target body, a slide)
        // and the window (four bodies, a slide); 15 Meta-World meshes on top of the arm's 28
        // and the buttons' 5.
        (Objects::Scene, 38, 19, 25, 24, 7, 137, 48, 1, 3, 1),
    ];
    for (objects, nbody, njnt, nq, nv, nu, ngeom, nmesh, nmocap, neq, ntendon) in table {
        let m = compile(objects, SceneOptions::for_obs(false)).unwrap_or_else(|e| panic!("{objects:?}: {e}"));
        let f = m.ffi();
        assert_eq!(
            (f.nbody, f.njnt, f.nq, f.nv, f.nu, f.ngeom, f.nmesh, f.nmocap, f.neq, f.ntendon),
            (nbody, njnt, nq, nv, nu, ngeom, nmesh, nmocap, neq, ntendon),
            "{}",
            objects.family()
        );
        assert_eq!(f.opt.timestep, 0.002);
        let shoulder = m.name_to_id(MjtObjBase::mjOBJ_ACTUATOR, "ur5e/shoulder_pan").expect("arm actuator");
        assert_eq!(m.actuator_gainprm()[shoulder][0], ARM_KP[0]);
        assert_eq!(m.actuator_biasprm()[shoulder][1], -ARM_KP[0]);
        assert_eq!(m.actuator_biasprm()[shoulder][2], -400.0, "kd stays the XML's");
        for name in ["ur5e/robotiq/pinch", "ur5e/attachment_site"] {
            assert!(m.name_to_id(MjtObjBase::mjOBJ_SITE, name).is_some(), "{name}");
        }
        assert!(m.name_to_id(MjtObjBase::mjOBJ_CAMERA, "front_pixels").is_some());
    }
    let id = |s: &str| Objects::from_env_id(s);
    assert_eq!(id("visual-puzzle-4x4-singletask-task1-v0"), Some(Objects::Buttons(4, 4)));
    assert_eq!(id("cube-double-play-v0"), Some(Objects::Cubes(2)));
    assert_eq!(id("cube-triple-singletask-task5-v0"), Some(Objects::Cubes(3)));
    assert_eq!(id("visual-puzzle-4x6-v0"), Some(Objects::Buttons(4, 6)));
    assert_eq!(id("cube-quintuple-v0"), None);
    assert_eq!(id("puzzle-5x5-v0"), None);
    assert_eq!(id("visual-scene-singletask-task4-v0"), Some(Objects::Scene));
    assert_eq!(id("scenery-v0"), None);
}

#[test]
fn a_missing_asset_folder_says_to_run_setup() {
    let dir = std::path::Path::new("/nonexistent/ogbench-assets");
    let msg = compile_with(Objects::Cubes(1), SceneOptions::for_obs(false), dir).map(|_| ()).expect_err("no assets").to_string();
    assert!(msg.contains("ci/setup.sh") && msg.contains("/nonexistent/ogbench-assets/universal_robots_ur5e/ur5e.xml"), "{msg}");
}

#[test]
fn the_fast_preset_draws_simplified_meshes_and_leaves_the_physics_model_alone() {
    let model = compile(Objects::from_env_id("visual-cube-double-v0").expect("id"), SceneOptions::for_obs(true)).expect("scene");
    let faces_before: Vec<i32> = model.mesh_facenum().to_vec();
    let mut copy = model.clone();
    let (before, after) = nspg_envs::render::decimate_meshes(&mut copy);
    assert_eq!(before, faces_before.iter().map(|&f| f as usize).sum::<usize>());
    // The UR5e and 2F-85 meshes (about 185k faces) shrink more than tenfold.
    assert!(before > 100_000 && after * 10 < before, "{before} -> {after}");
    // Every kept face names vertices, normals and texcoords of its own mesh.
    for (i, &was) in faces_before.iter().enumerate() {
        let (fadr, fnum) = (copy.mesh_faceadr()[i] as usize, copy.mesh_facenum()[i] as usize);
        assert!(fnum as i32 <= was && fnum >= 1, "mesh {i}: {fnum} faces");
        let (vnum, nnum) = (copy.mesh_vertnum()[i], copy.mesh_normalnum()[i]);
        for f in fadr..fadr + fnum {
            assert!(copy.mesh_face()[f].iter().all(|&v| (0..vnum).contains(&v)), "mesh {i} face {f}");
            assert!(copy.mesh_facenormal()[f].iter().all(|&n| (0..nnum).contains(&n)), "mesh {i} face {f} normals");
        }
    }
    // The physics model is untouched.
    assert_eq!(model.mesh_facenum(), &faces_before[..]);
}
