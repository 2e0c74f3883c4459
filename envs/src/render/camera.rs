//! Gymnasium 1.4.0's camera policy for `rgb_array` (`MujocoRenderer` + `OffScreenViewer`).
//!
//! With neither `camera_id` nor `camera_name`, Gymnasium renders from a *free* camera (even when
//! the model has a `track` camera, since PR #1618): at the first frame its `lookat` is the
//! per-axis median of `geom_xpos` and its `distance` the model's extent, then the env's
//! `default_camera_config` is applied. `camera_id = -1` is that free camera too; any other id or a
//! `camera_name` is a fixed model camera. A free camera ignores `trackbodyid` (its type stays
//! `mjCAMERA_FREE`), exactly as in Gymnasium.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_visualization::{MjtCamera, MjvCamera};

use super::RenderError;

/// Free-camera settings (Gymnasium's `default_camera_config`); `None` keeps the default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CameraConfig {
    /// `mjvCamera.type` (overridden at render time, as in Gymnasium).
    pub type_: Option<i32>,
    /// `mjvCamera.fixedcamid` (overridden at render time).
    pub fixedcamid: Option<i32>,
    /// `mjvCamera.trackbodyid` (no effect on a free camera).
    pub trackbodyid: Option<i32>,
    /// The point looked at.
    pub lookat: Option<[f64; 3]>,
    /// Distance from `lookat`.
    pub distance: Option<f64>,
    /// Azimuth in degrees.
    pub azimuth: Option<f64>,
    /// Elevation in degrees.
    pub elevation: Option<f64>,
    /// Orthographic projection (0/1).
    pub orthographic: Option<i32>,
}

fn bad(reason: String) -> RenderError {
    RenderError::BadSetting { key: "default_camera_config".into(), reason }
}

impl CameraConfig {
    /// Parses a JSON object with `mjvCamera` attribute names, as Gymnasium's `setattr` loop takes.
    pub fn from_json(v: &serde_json::Value) -> Result<Self, RenderError> {
        let obj = v.as_object().ok_or_else(|| bad(format!("expected an object, got {v}")))?;
        let mut c = Self::default();
        let num = |k: &str, x: &serde_json::Value| {
            x.as_f64().filter(|f| f.is_finite()).ok_or_else(|| bad(format!("{k}: expected a finite number, got {x}")))
        };
        let int = |k: &str, x: &serde_json::Value| {
            x.as_i64().and_then(|i| i32::try_from(i).ok()).ok_or_else(|| bad(format!("{k}: expected an integer, got {x}")))
        };
        for (k, x) in obj {
            match k.as_str() {
                "type" => c.type_ = Some(int(k, x)?),
                "fixedcamid" => c.fixedcamid = Some(int(k, x)?),
                "trackbodyid" => c.trackbodyid = Some(int(k, x)?),
                "orthographic" => c.orthographic = Some(int(k, x)?),
                "distance" => c.distance = Some(num(k, x)?),
                "azimuth" => c.azimuth = Some(num(k, x)?),
                "elevation" => c.elevation = Some(num(k, x)?),
                "lookat" => {
                    let a = x.as_array().filter(|a| a.len() == 3).ok_or_else(|| bad(format!("lookat: expected [x, y, z], got {x}")))?;
                    c.lookat = Some([num(k, &a[0])?, num(k, &a[1])?, num(k, &a[2])?]);
                }
                other => {
                    return Err(bad(format!(
                        "unknown key '{other}' (valid: type, fixedcamid, trackbodyid, lookat, distance, azimuth, elevation, orthographic)"
                    )));
                }
            }
        }
        Ok(c)
    }

    /// `self` with the entries of `over` that are set.
    pub fn merged(&self, over: &CameraConfig) -> CameraConfig {
        CameraConfig {
            type_: over.type_.or(self.type_),
            fixedcamid: over.fixedcamid.or(self.fixedcamid),
            trackbodyid: over.trackbodyid.or(self.trackbodyid),
            lookat: over.lookat.or(self.lookat),
            distance: over.distance.or(self.distance),
            azimuth: over.azimuth.or(self.azimuth),
            elevation: over.elevation.or(self.elevation),
            orthographic: over.orthographic.or(self.orthographic),
        }
    }

    fn apply(&self, cam: &mut MjvCamera) {
        if let Some(v) = self.type_ {
            cam.type_ = v;
        }
        if let Some(v) = self.fixedcamid {
            cam.fixedcamid = v;
        }
        if let Some(v) = self.trackbodyid {
            cam.trackbodyid = v;
        }
        if let Some(v) = self.lookat {
            cam.lookat = v;
        }
        if let Some(v) = self.distance {
            cam.distance = v;
        }
        if let Some(v) = self.azimuth {
            cam.azimuth = v;
        }
        if let Some(v) = self.elevation {
            cam.elevation = v;
        }
        if let Some(v) = self.orthographic {
            cam.orthographic = v;
        }
    }
}

/// Which camera a view renders from.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSpec {
    /// Gymnasium's free camera with this configuration.
    Free(CameraConfig),
    /// A fixed model camera by id.
    Fixed(usize),
    /// A fixed model camera by name (resolved against the model).
    Named(String),
}

impl CameraSpec {
    /// Checks ids and names against `model`.
    pub fn validate(&self, model: &MjModel) -> Result<(), RenderError> {
        self.fixed_id(model).map(|_| ())
    }

    fn fixed_id(&self, model: &MjModel) -> Result<Option<usize>, RenderError> {
        let ncam = usize::try_from(model.ffi().ncam).unwrap_or(0);
        let names = || {
            let n: Vec<String> = (0..ncam).filter_map(|i| model.id_to_name(MjtObjBase::mjOBJ_CAMERA, i).map(str::to_string)).collect();
            if n.is_empty() { "the model has no named cameras".to_string() } else { format!("cameras: {}", n.join(", ")) }
        };
        match self {
            CameraSpec::Free(_) => Ok(None),
            CameraSpec::Fixed(i) if *i < ncam => Ok(Some(*i)),
            CameraSpec::Fixed(i) => Err(RenderError::BadSetting {
                key: "camera_id".into(),
                reason: format!("camera id {i} is out of range: the model has {ncam} cameras (-1 is the free camera; {})", names()),
            }),
            CameraSpec::Named(n) => model.name_to_id(MjtObjBase::mjOBJ_CAMERA, n).map(Some).ok_or_else(|| RenderError::BadSetting {
                key: "camera_name".into(),
                reason: format!("no camera named '{n}' ({})", names()),
            }),
        }
    }

    /// The `mjvCamera` Gymnasium would render with, built from the state at the first frame.
    pub(crate) fn initial_camera(&self, data: &MjData<Arc<MjModel>>) -> MjvCamera {
        // OffScreenViewer._init_camera.
        let mut cam = MjvCamera { type_: MjtCamera::mjCAMERA_FREE as i32, fixedcamid: -1, ..MjvCamera::default() };
        let xpos = data.geom_xpos();
        for i in 0..3 {
            // numpy's median of a column (the tracked bodies: never none).
            cam.lookat[i] = crate::stats::median(&xpos.iter().map(|p| p[i]).collect::<Vec<_>>());
        }
        cam.distance = data.model().stat().extent;
        match self {
            CameraSpec::Free(cfg) => {
                cfg.apply(&mut cam);
                // OffScreenViewer.render(camera_id=-1).
                cam.type_ = MjtCamera::mjCAMERA_FREE as i32;
                cam.fixedcamid = -1;
            }
            _ => {
                // Validated at construction; a fixed camera by id.
                let id = self.fixed_id(data.model()).ok().flatten().unwrap_or(0);
                cam.type_ = MjtCamera::mjCAMERA_FIXED as i32;
                cam.fixedcamid = i32::try_from(id).unwrap_or(0);
            }
        }
        cam
    }
}
