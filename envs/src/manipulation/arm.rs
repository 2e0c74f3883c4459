//! The UR5e + Robotiq half of every manipulation env: ogbench's `set_control` (relative effector
//! targets through the differential-IK controller), `initialize_arm`, the proprioceptive
//! observation and info entries, shared by the cube and puzzle tasks.

use crate::env::{Info, InfoValue};
use crate::error::{EnvError, Result};
use crate::manipulation::ik::DiffIk;
use crate::manipulation::lie::{self, Quat, Se3};
use crate::physics::Physics;
use crate::rng::Rng;
use mujoco_rs::prelude::*;

/// The arm's home joint positions.
pub const HOME: [f64; 6] = [
    -std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
    0.0,
];
/// `action_range`: the unnormalised action is `a · ACTION_RANGE`.
pub const ACTION_RANGE: [f64; 5] = [0.05, 0.05, 0.05, 0.3, 1.0];
/// Effector position bounds of the controller's target.
pub const WORKSPACE: [[f64; 3]; 2] = [[0.25, -0.35, 0.02], [0.6, 0.35, 0.35]];
/// "Effector down": 180° about x.
pub const EFFECTOR_DOWN: Quat = [0.0, 1.0, 0.0, 0.0];
/// Observation centre and scales.
pub const XYZ_CENTER: [f64; 3] = [0.425, 0.0, 0.0];
/// Position scale of the observation.
pub const XYZ_SCALER: f64 = 10.0;
const GRIPPER_SCALER: f64 = 3.0;
const ARM_JOINTS: [&str; 6] = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"];

/// ogbench's colours (`ManipSpaceEnv._colors`), as the float32 the model stores.
pub mod colors {
    /// A colour.
    pub type Rgba = [f32; 4];
    /// Cube colours, in cube order.
    pub const CUBES: [Rgba; 8] = [
        [0.96, 0.26, 0.33, 1.0],
        [0.35, 0.55, 0.91, 1.0],
        [1.0, 0.69, 0.21, 1.0],
        [0.06, 0.74, 0.21, 1.0],
        [0.61, 0.28, 0.82, 1.0],
        [0.76, 0.96, 0.04, 1.0],
        [0.82, 0.28, 0.61, 1.0],
        [0.5, 0.5, 0.5, 1.0],
    ];
    /// Cube colours once a cube is at its target.
    pub const CUBES_SUCCESS: [Rgba; 8] = [
        [0.99, 0.85, 0.86, 1.0],
        [0.86, 0.9, 0.98, 1.0],
        [1.0, 0.94, 0.84, 1.0],
        [0.77, 0.95, 0.81, 1.0],
        [0.91, 0.84, 0.96, 1.0],
        [0.95, 0.99, 0.8, 1.0],
        [0.96, 0.84, 0.91, 1.0],
        [0.9, 0.9, 0.9, 1.0],
    ];
    /// A button that is off.
    pub const BUTTON_OFF: Rgba = [0.96, 0.26, 0.33, 1.0];
    /// A button that is on.
    pub const BUTTON_ON: Rgba = [0.35, 0.55, 0.91, 1.0];
}

/// Looks up a named element, an error naming it when the model lacks it.
pub fn id(m: &MjModel, kind: MjtObjBase, kind_name: &'static str, name: &str) -> Result<usize> {
    m.name_to_id(kind, name).ok_or_else(|| EnvError::MissingElement { kind: kind_name, name: name.to_string() })
}

/// The arm, the gripper and their controller.
#[derive(Debug)]
pub struct Arm {
    ik: DiffIk,
    t_pa: Se3,
    arm_qpos: [usize; 6],
    arm_dof: [usize; 6],
    arm_act: [usize; 6],
    gripper_act: usize,
    driver_qpos: usize,
    driver_dof: usize,
    pinch: usize,
    right_pad: usize,
    /// `_arm_sampling_bounds` of `initialize_arm`.
    sampling: [[f64; 3]; 2],
}

impl Arm {
    /// The arm of the compiled scene in `physics`, which must be at qpos0 after `mj_resetData`
    /// and `mj_forward` (where ogbench computes the pinch-to-attachment transform).
    pub fn new(physics: &Physics, ik: DiffIk, sampling: [[f64; 3]; 2]) -> Result<Self> {
        let m = physics.model();
        let mut arm_qpos = [0; 6];
        let mut arm_dof = [0; 6];
        let mut arm_act = [0; 6];
        for (i, n) in ARM_JOINTS.iter().enumerate() {
            let j = id(m, MjtObjBase::mjOBJ_JOINT, "joint", &format!("ur5e/{n}_joint"))?;
            arm_qpos[i] = m.jnt_qposadr()[j] as usize;
            arm_dof[i] = m.jnt_dofadr()[j] as usize;
            arm_act[i] = id(m, MjtObjBase::mjOBJ_ACTUATOR, "actuator", &format!("ur5e/{n}"))?;
        }
        let driver = id(m, MjtObjBase::mjOBJ_JOINT, "joint", "ur5e/robotiq/right_driver_joint")?;
        let pinch = id(m, MjtObjBase::mjOBJ_SITE, "site", "ur5e/robotiq/pinch")?;
        let attach = id(m, MjtObjBase::mjOBJ_SITE, "site", "ur5e/attachment_site")?;
        let d = physics.data();
        let pose = |s: usize| Se3 { rot: lie::from_matrix(&d.site_xmat()[s]), pos: d.site_xpos()[s] };
        let t_pa = pose(pinch).inverse().compose(&pose(attach));
        Ok(Self {
            ik,
            t_pa,
            arm_qpos,
            arm_dof,
            arm_act,
            gripper_act: id(m, MjtObjBase::mjOBJ_ACTUATOR, "actuator", "ur5e/robotiq/fingers_actuator")?,
            driver_qpos: m.jnt_qposadr()[driver] as usize,
            driver_dof: m.jnt_dofadr()[driver] as usize,
            pinch,
            right_pad: id(m, MjtObjBase::mjOBJ_BODY, "body", "ur5e/robotiq/right_pad")?,
            sampling,
        })
    }

    /// The effector yaw (of the pinch site's orientation).
    pub fn effector_yaw(&self, p: &Physics) -> f64 {
        lie::yaw(&lie::from_matrix(&p.data().site_xmat()[self.pinch]))
    }

    /// The gripper opening in [0, 1].
    pub fn gripper_opening(&self, p: &Physics) -> f64 {
        (p.data().qpos()[self.driver_qpos] / 0.8).clamp(0.0, 1.0)
    }

    /// The gripper-contact entry: ‖cfrc_ext of the right pad‖ / 50, clipped to [0, 1].
    pub fn gripper_contact(&self, p: &Physics) -> f64 {
        let f = p.data().cfrc_ext()[self.right_pad];
        (f.iter().map(|x| x * x).sum::<f64>().sqrt() / 50.0).clamp(0.0, 1.0)
    }

    /// `set_control`: the arm's position targets and the gripper command for `action`.
    pub fn control(&mut self, p: &Physics, action: &[f64], ctrl: &mut [f64]) {
        let a: Vec<f64> = (0..5).map(|i| 0.5 * (action[i] + 1.0) * (ACTION_RANGE[i] - -ACTION_RANGE[i]) + -ACTION_RANGE[i]).collect();
        let eff = p.data().site_xpos()[self.pinch];
        let yaw = self.effector_yaw(p);
        let opening = self.gripper_opening(p);
        let mut target = [eff[0] + a[0], eff[1] + a[1], eff[2] + a[2]];
        let ori = lie::mul(&lie::mul(&lie::from_z(a[3]), &lie::from_z(yaw)), &lie::inverse(&EFFECTOR_DOWN));
        let grip = opening + a[4];
        for (i, t) in target.iter_mut().enumerate() {
            *t = t.max(WORKSPACE[0][i]).min(WORKSPACE[1][i]);
        }
        let y = lie::yaw(&ori).clamp(-std::f64::consts::PI, std::f64::consts::PI);
        let ori = lie::mul(&lie::from_z(y), &EFFECTOR_DOWN);
        let grip = grip.clamp(0.0, 1.0);
        let t_wa = Se3 { rot: ori, pos: target }.compose(&self.t_pa);
        let q0: Vec<f64> = self.arm_qpos.iter().map(|&i| p.data().qpos()[i]).collect();
        let q = self.ik.solve(&t_wa.pos, &t_wa.rot, &q0);
        for (k, &act) in self.arm_act.iter().enumerate() {
            ctrl[act] = q[k];
        }
        ctrl[self.gripper_act] = 255.0 * grip;
    }

    /// The arm at its home pose (then `mj_kinematics`), as every episode starts.
    pub fn go_home(&self, p: &mut Physics) {
        for (k, &i) in self.arm_qpos.iter().enumerate() {
            p.data_mut().qpos_mut()[i] = HOME[k];
        }
        p.data_mut().kinematics();
    }

    /// `initialize_arm`: a random effector pose in the sampling bounds, reached by IK from home.
    pub fn initialize(&mut self, p: &mut Physics, rng: &mut Rng) {
        let [lo, hi] = self.sampling;
        let pos = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), rng.uniform(lo[2], hi[2])];
        let yaw = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
        let ori = lie::mul(&lie::from_z(yaw), &EFFECTOR_DOWN);
        let t_wa = Se3 { rot: ori, pos }.compose(&self.t_pa);
        let q = self.ik.solve(&t_wa.pos, &t_wa.rot, &HOME);
        for (k, &i) in self.arm_qpos.iter().enumerate() {
            p.data_mut().qpos_mut()[i] = q[k];
        }
        p.forward();
    }

    /// The proprioceptive observation (19 entries).
    pub fn observe(&self, p: &Physics, out: &mut Vec<f64>) {
        let d = p.data();
        out.extend(self.arm_qpos.iter().map(|&i| d.qpos()[i]));
        out.extend(self.arm_dof.iter().map(|&i| d.qvel()[i]));
        let e = d.site_xpos()[self.pinch];
        out.extend((0..3).map(|i| (e[i] - XYZ_CENTER[i]) * XYZ_SCALER));
        let yaw = self.effector_yaw(p);
        out.push(yaw.cos());
        out.push(yaw.sin());
        out.push(self.gripper_opening(p) * GRIPPER_SCALER);
        out.push(self.gripper_contact(p));
    }

    /// The `proprio/*` entries of `compute_ob_info`.
    pub fn info(&self, p: &Physics, info: &mut Info) {
        let d = p.data();
        let v = InfoValue::Vector;
        info.insert("proprio/joint_pos", v(self.arm_qpos.iter().map(|&i| d.qpos()[i]).collect()));
        info.insert("proprio/joint_vel", v(self.arm_dof.iter().map(|&i| d.qvel()[i]).collect()));
        info.insert("proprio/effector_pos", v(d.site_xpos()[self.pinch].to_vec()));
        info.insert("proprio/effector_yaw", v(vec![self.effector_yaw(p)]));
        info.insert("proprio/gripper_opening", v(vec![self.gripper_opening(p)]));
        info.insert("proprio/gripper_vel", v(vec![d.qvel()[self.driver_dof]]));
        info.insert("proprio/gripper_contact", v(vec![self.gripper_contact(p)]));
    }
}

/// The common tail of `compute_ob_info`: the state before the last step and the current one.
pub fn state_info(p: &Physics, prev_qpos: &[f64], prev_qvel: &[f64], info: &mut Info) {
    let d = p.data();
    let v = InfoValue::Vector;
    info.insert("prev_qpos", v(prev_qpos.to_vec()));
    info.insert("prev_qvel", v(prev_qvel.to_vec()));
    info.insert("qpos", v(d.qpos().to_vec()));
    info.insert("qvel", v(d.qvel().to_vec()));
    info.insert("control", v(d.ctrl().to_vec()));
    info.insert("time", v(vec![d.time()]));
}
