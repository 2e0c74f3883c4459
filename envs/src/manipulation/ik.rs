//! ogbench's differential inverse kinematics (`controllers/diff_ik.py`) on a UR5e-only model:
//! up to 20 iterations of forward kinematics, the 6-D site error, a damped least-squares step
//! `Δq = Jᵀ (J Jᵀ + 1e-12 I)⁻¹ e` scaled so that `max |Δq| ≤ 45°`, and `mj_integratePos`.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::fun::utility::{mju_mul_quat, mju_neg_quat, mju_quat_2_vel};

use crate::error::{EnvError, Result};
use crate::manipulation::lie::{Quat, from_matrix};

/// The controller: its own model and data of the arm alone.
#[derive(Debug)]
pub struct DiffIk {
    model: Arc<MjModel>,
    data: MjData<Arc<MjModel>>,
    site: usize,
    nv: usize,
}

/// Iterations per solve.
const MAX_ITERS: usize = 20;
/// Position and rotation error at which a solve stops.
const THRESH: f64 = 1e-4;
/// `damping_coeff`.
const DAMPING: f64 = 1e-12;

impl DiffIk {
    /// The controller for `site` of `model` (ogbench: `ur5e.xml`, `attachment_site`).
    pub fn new(model: MjModel, site: &str) -> Result<Self> {
        let site_id = model
            .name_to_id(MjtObjBase::mjOBJ_SITE, site)
            .ok_or_else(|| EnvError::MissingElement { kind: "site", name: site.to_string() })?;
        let nv = model.ffi().nv as usize;
        let model = Arc::new(model);
        let data = MjData::try_new(Arc::clone(&model))
            .map_err(|e| EnvError::ModelLoad { source_name: "IK model".into(), message: e.to_string() })?;
        Ok(Self { model, data, site: site_id, nv })
    }

    /// Joint positions that put the site at `pos` with orientation `quat`, starting from `q0`.
    pub fn solve(&mut self, pos: &[f64; 3], quat: &Quat, q0: &[f64]) -> Vec<f64> {
        let nv = self.nv;
        self.data.qpos_mut().copy_from_slice(q0);
        let mut err = [0.0f64; 6];
        for _ in 0..MAX_ITERS {
            self.data.kinematics();
            self.data.com_pos();
            let xpos = self.data.site_xpos()[self.site];
            for i in 0..3 {
                err[i] = pos[i] - xpos[i];
            }
            let site_quat = from_matrix(&self.data.site_xmat()[self.site]);
            let mut inv = [0.0; 4];
            mju_neg_quat(&mut inv, &site_quat);
            let mut eq = [0.0; 4];
            mju_mul_quat(&mut eq, quat, &inv);
            let mut rot = [0.0; 3];
            mju_quat_2_vel(&mut rot, &eq, 1.0);
            err[3..].copy_from_slice(&rot);
            let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm(&err[..3]) <= THRESH && norm(&err[3..]) <= THRESH {
                break;
            }
            let (jacp, jacr) = self.data.jac_site(true, true, self.site);
            // J: 6 × nv, rows 0-2 translational, 3-5 rotational (row-major).
            let jac: Vec<f64> = jacp.iter().chain(&jacr).copied().collect();
            let mut h = [[0.0f64; 6]; 6];
            for (i, row) in h.iter_mut().enumerate() {
                for (j, x) in row.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for k in 0..nv {
                        s += jac[i * nv + k] * jac[j * nv + k];
                    }
                    *x = s + if i == j { DAMPING } else { 0.0 };
                }
            }
            let y = solve6(h, err);
            let mut dq: Vec<f64> = (0..nv).map(|k| (0..6).map(|i| jac[i * nv + k] * y[i]).sum()).collect();
            let max = dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let limit = 45.0f64.to_radians();
            if max > limit {
                let s = limit / max;
                dq.iter_mut().for_each(|x| *x *= s);
            }
            self.model.integrate_pos(self.data.qpos_mut(), &dq, 1.0);
        }
        self.data.qpos().to_vec()
    }
}

/// `H x = b` for a 6×6 system by LU with partial pivoting (LAPACK's `dgesv` algorithm).
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> [f64; 6] {
    for c in 0..6 {
        let p = (c..6).fold(c, |best, r| if a[r][c].abs() > a[best][c].abs() { r } else { best });
        if p != c {
            a.swap(p, c);
            b.swap(p, c);
        }
        let piv = a[c][c];
        if piv == 0.0 {
            continue;
        }
        let pivot_row = a[c];
        for r in c + 1..6 {
            let f = a[r][c] / piv;
            a[r][c] = f;
            for (x, &y) in a[r][c + 1..].iter_mut().zip(&pivot_row[c + 1..]) {
                *x -= f * y;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 6];
    for r in (0..6).rev() {
        let mut s = b[r];
        for k in r + 1..6 {
            s -= a[r][k] * x[k];
        }
        x[r] = s / a[r][r];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve6_solves() {
        let mut a = [[0.0; 6]; 6];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = if i == j { 4.0 } else { 1.0 / (1.0 + (i + 2 * j) as f64) };
            }
        }
        a.swap(0, 3);
        let want = [1.0, -2.0, 0.5, 3.0, -1.5, 0.25];
        let b: Vec<f64> = a.iter().map(|r| r.iter().zip(&want).map(|(x, y)| x * y).sum()).collect();
        let x = solve6(a, b.try_into().expect("6"));
        for (g, w) in x.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12, "{x:?}");
        }
    }
}
