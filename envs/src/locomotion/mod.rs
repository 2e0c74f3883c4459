//! The Gymnasium MuJoCo locomotion tasks (HalfCheetah, Hopper, Walker2d, Ant) in their v5 form and
//! in the gym-v2 form that D4RL's datasets were recorded with.
//!
//! Each task is a config struct with Gymnasium's keyword names and defaults plus a [`Task`] that
//! computes observation, reward and termination; [`MujocoEnv`] owns the physics, the seeded
//! generator and the episode bookkeeping shared by all of them (EnvPool's `MujocoEnv`, dm_control's
//! Physics/Task split). Version differences are fields of the configs, not separate files.

pub mod ant;
pub mod antmaze;
pub mod half_cheetah;
pub mod hopper;
pub mod walker2d;

use crate::env::{check_action, Env, EnvSpec, Image, Info, InfoValue, ResetOptions, State, Step};
use crate::render::{CameraConfig, CameraSpec, DepthImage, EnvRenderer, Quality, RenderSettings, ViewConfig};
use crate::kwargs::Kwargs;
use crate::error::{EnvError, Result};
use crate::physics::Physics;
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// Which generation of the reference environment to reproduce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Version {
    /// Gymnasium 1.4.0 `*-v5`: no action clipping, `mj_rnePostConstraint` after each step,
    /// healthy reward only while healthy.
    V5,
    /// gym 0.18.3 `*-v2` under D4RL's `NormalizedBoxEnv`: actions clipped to [-1, 1], no
    /// `mj_rnePostConstraint`, alive bonus paid on every step (also the terminal one).
    D4rlV2,
}

impl Version {
    /// Whether `mj_rnePostConstraint` runs after each step.
    pub fn rne_post_constraint(self) -> bool {
        matches!(self, Version::V5)
    }
}

/// The reset-noise distribution of a task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ResetNoise {
    /// qpos += U(-s, s), then qvel += U(-s, s) (Hopper, Walker2d).
    UniformBoth(f64),
    /// qpos += U(-s, s), then qvel += s·N(0, 1) (HalfCheetah, Ant).
    UniformNormal(f64),
}

/// What a task reads before the physics advances (the position its velocity reward needs).
pub type Before = [f64; 2];

/// The task half of an environment: observation, reward and termination over [`Physics`].
pub trait Task: Send + 'static {
    /// The observation dimension.
    fn obs_dim(&self) -> usize;
    /// Writes the observation of the current state into `out` (cleared first by the caller).
    fn observe(&self, physics: &Physics, out: &mut Vec<f64>);
    /// Reads what the reward needs from the state before the step.
    fn before_step(&self, physics: &Physics) -> Before;
    /// Reward, termination and info after the step; `action` is what reached the actuators.
    fn after_step(&self, physics: &Physics, before: Before, action: &[f64], dt: f64) -> (f64, bool, Info);
    /// The info dict of `reset`.
    fn reset_info(&self, physics: &Physics) -> Info;
    /// The reset-noise distribution.
    fn reset_noise(&self) -> ResetNoise;
    /// Whether observation or reward read `cfrc_ext` (filled by `mj_rnePostConstraint`).
    fn reads_contact_forces(&self) -> bool {
        false
    }
    /// Gymnasium's `DEFAULT_CAMERA_CONFIG` of the env (the free camera of `render()`).
    fn default_camera_config(&self) -> CameraConfig {
        CameraConfig::default()
    }
    /// Per-episode task state drawn after the reset noise (AntMaze's goal), from the env's generator.
    fn on_reset(&mut self, _rng: &mut Rng) {}
    /// D4RL's `NormalizedBoxEnv` bound: an action a ∈ [-1, 1] becomes `s·clip(a)` with s this
    /// (1 for the gym-v2 tasks, 30 for AntMaze's gear-1 motors). Unused by v5.
    fn action_scale(&self) -> f64 {
        1.0
    }
}

/// A locomotion environment: [`Physics`] plus a [`Task`], with Gymnasium's reset/step protocol.
pub struct MujocoEnv<T: Task> {
    physics: Physics,
    task: T,
    spec: EnvSpec,
    frame_skip: usize,
    dt: f64,
    version: Version,
    observation_space: BoxSpace,
    action_space: BoxSpace,
    init_qpos: Vec<f64>,
    init_qvel: Vec<f64>,
    rng: Option<Rng>,
    elapsed_steps: usize,
    needs_reset: bool,
    ctrl: Vec<f64>,
    obs_buf: Vec<f64>,
    /// Gymnasium v5 calls `mj_rnePostConstraint` after every step; it only writes `cacc`,
    /// `cfrc_int` and `cfrc_ext`, which nothing else reads, so nspg calls it where the task reads
    /// `cfrc_ext` (Ant) and skips it elsewhere: observations and rewards are the same bits.
    rne_post_constraint: bool,
    /// The rendering handle (no GL objects until the first frame); view 0 is `render()`'s.
    renderer: EnvRenderer,
    obs_type: ObsType,
    /// The last pixel observation (`obs_type="pixels"`).
    pixels: Option<Image>,
}

impl<T: Task> std::fmt::Debug for MujocoEnv<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MujocoEnv").field("id", &self.spec.id).field("elapsed_steps", &self.elapsed_steps).finish()
    }
}

impl<T: Task> MujocoEnv<T> {
    /// Builds the env. `spec.max_episode_steps` is the time limit this env applies itself
    /// (`None` when a wrapper such as Gymnasium's `TimeLimit` does it).
    pub fn new(physics: Physics, task: T, spec: EnvSpec, frame_skip: usize, version: Version) -> Result<Self> {
        let nu = physics.nu();
        let ranges = physics.model().actuator_ctrlrange();
        // Gymnasium builds the action space from ctrlrange cast to float32.
        let low: Vec<f64> = ranges.iter().map(|r| f64::from(r[0] as f32)).collect();
        let high: Vec<f64> = ranges.iter().map(|r| f64::from(r[1] as f32)).collect();
        let action_space = match version {
            Version::V5 => BoxSpace::bounded(low, high, DType::Float32),
            Version::D4rlV2 => BoxSpace::bounded(vec![-1.0; nu], vec![1.0; nu], DType::Float32),
        };
        let observation_space = BoxSpace::unbounded(task.obs_dim(), DType::Float64);
        let init_qpos = physics.data().qpos().to_vec();
        let init_qvel = physics.data().qvel().to_vec();
        let dt = physics.timestep() * frame_skip as f64;
        let obs_dim = task.obs_dim();
        let rne_post_constraint = version.rne_post_constraint() && task.reads_contact_forces();
        let renderer = EnvRenderer::new(
            physics.model(),
            RenderSettings::default(),
            vec![ViewConfig { width: 480, height: 480, camera: CameraSpec::Free(task.default_camera_config()) }],
        )?;
        Ok(Self {
            physics,
            task,
            spec,
            frame_skip,
            dt,
            version,
            observation_space,
            action_space,
            init_qpos,
            init_qvel,
            rng: None,
            elapsed_steps: 0,
            needs_reset: true,
            ctrl: vec![0.0; nu],
            obs_buf: Vec::with_capacity(obs_dim),
            rne_post_constraint,
            renderer,
            obs_type: ObsType::State,
            pixels: None,
        })
    }

    /// Applies Gymnasium's rendering keyword arguments (camera, size, preset) and the
    /// observation type; with `obs_type="pixels"` the observation space becomes
    /// `Box(0, 255, (height, width, 3), uint8)`.
    pub fn with_render(mut self, rk: &RenderKwargs) -> Result<Self> {
        let config = rk.default_camera_config.clone().unwrap_or_else(|| self.task.default_camera_config());
        let camera = match (rk.camera_id, &rk.camera_name) {
            (Some(_), Some(_)) => unreachable_camera_pair()?,
            (None, None) | (Some(-1), None) => CameraSpec::Free(config),
            (Some(i), None) => match usize::try_from(i) {
                Ok(i) => CameraSpec::Fixed(i),
                Err(_) => {
                    return Err(EnvError::BadKwarg {
                        env: self.spec.id.clone(),
                        key: "camera_id".into(),
                        reason: format!("{i} is not a camera id (-1 is the free camera)"),
                    });
                }
            },
            (None, Some(name)) => CameraSpec::Named(name.clone()),
        };
        let settings = RenderSettings { quality: rk.render_quality, max_geom: rk.max_geom, visual_flags: rk.visual_options.clone() };
        self.renderer = EnvRenderer::new(
            self.physics.model(),
            settings,
            vec![ViewConfig { width: rk.width, height: rk.height, camera }],
        )?;
        self.obs_type = rk.obs_type;
        if rk.obs_type == ObsType::Pixels {
            self.observation_space = crate::space::BoxSpace::image(rk.height, rk.width, 3);
        }
        Ok(self)
    }

    /// The rendering handle.
    pub fn renderer(&self) -> &EnvRenderer {
        &self.renderer
    }

    /// The physics (for benchmarks, rendering and tests).
    pub fn physics(&self) -> &Physics {
        &self.physics
    }

    /// The task.
    pub fn task(&self) -> &T {
        &self.task
    }

    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> usize {
        self.elapsed_steps
    }

    /// The state observation into `obs_buf`; with pixel observations also the frame, returned
    /// as the observation (its bytes as exact `f64` values).
    fn obs_now(&mut self) -> Result<Vec<f64>> {
        self.obs_buf.clear();
        self.task.observe(&self.physics, &mut self.obs_buf);
        match self.obs_type {
            ObsType::State => Ok(self.obs_buf.clone()),
            ObsType::Pixels => {
                let (img, _) = self.renderer.render(0, self.physics.data_mut(), false)?;
                let obs = img.rgb.iter().map(|&b| f64::from(b)).collect();
                self.pixels = Some(img);
                Ok(obs)
            }
        }
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn reset(&mut self, seed: Option<u64>, _options: &ResetOptions) -> Result<(Vec<f64>, Info)> {
        let rng = match (seed, self.rng.take()) {
            (Some(s), _) => Rng::seed_from_u64(s),
            (None, Some(r)) => r,
            (None, None) => Rng::from_entropy(),
        };
        let rng = self.rng.insert(rng);
        self.physics.reset();
        let mut qpos = self.init_qpos.clone();
        let mut qvel = self.init_qvel.clone();
        match self.task.reset_noise() {
            ResetNoise::UniformBoth(s) => {
                qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
                qvel.iter_mut().for_each(|v| *v += rng.uniform(-s, s));
            }
            ResetNoise::UniformNormal(s) => {
                qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
                qvel.iter_mut().for_each(|v| *v += s * rng.standard_normal());
            }
        }
        self.task.on_reset(rng);
        self.physics.set_qpos_qvel(&qpos, &qvel)?;
        self.elapsed_steps = 0;
        self.needs_reset = false;
        let obs = self.obs_now()?;
        Ok((obs, self.task.reset_info(&self.physics)))
    }

    fn step(&mut self, action: &[f64]) -> Result<Step> {
        if self.needs_reset {
            return Err(EnvError::StepBeforeReset);
        }
        check_action(action, self.ctrl.len())?;
        match self.version {
            Version::V5 => self.ctrl.copy_from_slice(action),
            // D4RL's NormalizedBoxEnv with lb = -s, ub = s, in its exact arithmetic.
            Version::D4rlV2 => {
                let s = self.task.action_scale();
                for (c, &a) in self.ctrl.iter_mut().zip(action) {
                    *c = (-s + (a + 1.0) * 0.5 * (s + s)).clamp(-s, s);
                }
            }
        }
        let before = self.task.before_step(&self.physics);
        let warning = self.physics.step(&self.ctrl, self.frame_skip, self.rne_post_constraint);
        let obs = self.obs_now()?;
        if let Some(i) = self.obs_buf.iter().position(|x| !x.is_finite()) {
            return Err(EnvError::Diverged(format!(
                "observation entry {i} is {} after step {}{}",
                self.obs_buf[i],
                self.elapsed_steps + 1,
                warning.map(|w| format!(" (MuJoCo: {w})")).unwrap_or_default()
            )));
        }
        let (reward, terminated, mut info) = self.task.after_step(&self.physics, before, &self.ctrl, self.dt);
        if let Some(w) = warning {
            info.insert("warning", InfoValue::Text(w));
        }
        self.elapsed_steps += 1;
        let truncated = self.spec.max_episode_steps.is_some_and(|m| self.elapsed_steps >= m);
        Ok(Step { obs, reward, terminated, truncated, info })
    }

    fn state(&self) -> State {
        State { qpos: self.physics.data().qpos().to_vec(), qvel: self.physics.data().qvel().to_vec() }
    }

    /// Sets qpos/qvel (with `mj_forward`); with pixel observations also renders the frame of
    /// the new state, so `observation()` describes it.
    fn set_state(&mut self, state: &State) -> Result<()> {
        self.physics.set_qpos_qvel(&state.qpos, &state.qvel)?;
        if self.obs_type == ObsType::Pixels {
            self.obs_now()?;
        }
        Ok(())
    }

    /// With pixel observations this is the frame rendered by the last `reset`, `step` or
    /// `set_state` (rendering needs `&mut self`); state observations are computed from the
    /// current state.
    fn observation(&self) -> Vec<f64> {
        if self.obs_type == ObsType::Pixels {
            return match &self.pixels {
                Some(img) => img.rgb.iter().map(|&b| f64::from(b)).collect(),
                None => vec![0.0; self.observation_space.size()],
            };
        }
        let mut out = Vec::with_capacity(self.task.obs_dim());
        self.task.observe(&self.physics, &mut out);
        out
    }

    fn render(&mut self) -> Result<Image> {
        Ok(self.renderer.render(0, self.physics.data_mut(), false)?.0)
    }

    fn render_depth(&mut self) -> Result<DepthImage> {
        let (_, depth) = self.renderer.render(0, self.physics.data_mut(), true)?;
        depth.ok_or_else(|| EnvError::RenderUnavailable("no depth buffer was read".into()))
    }

    fn pixels(&self) -> Option<&Image> {
        self.pixels.as_ref()
    }
}

fn unreachable_camera_pair() -> Result<CameraSpec> {
    Err(EnvError::BadKwarg {
        env: "render".into(),
        key: "camera_name".into(),
        reason: "camera_id and camera_name cannot both be given".into(),
    })
}

/// Σ a² (the control cost's core), summed in order.
#[inline]
pub(crate) fn sum_sq(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum()
}

/// Appends `qvel` clipped to [-10, 10] (Hopper/Walker2d observations).
#[inline]
pub(crate) fn push_clipped(out: &mut Vec<f64>, v: &[f64], lim: f64) {
    out.extend(v.iter().map(|x| x.clamp(-lim, lim)));
}

/// Loads the task's model: the embedded asset, or the user's `xml_file`.
pub(crate) fn load_model(xml_file: &Option<String>, embedded: &str, name: &str) -> Result<mujoco_rs::prelude::MjModel> {
    match xml_file {
        Some(path) => Physics::from_xml_path(std::path::Path::new(path)),
        None => Physics::from_xml_str(embedded, name),
    }
}

/// Gymnasium's `xml_file`: its default names the packaged model (ours is embedded); any other
/// value is a path to an MJCF file.
pub(crate) fn xml_file_kwarg(kw: &mut Kwargs, default_name: &str) -> Result<Option<String>> {
    Ok(kw.opt_string("xml_file")?.filter(|f| f != default_name))
}

/// Reads Gymnasium's `MujocoEnv` rendering keyword arguments plus nspg's `render_quality`
/// (`reference` | `fast`) and `obs_type` (`state` | `pixels`).
pub(crate) fn render_kwargs(kw: &mut Kwargs) -> Result<RenderKwargs> {
    let bad = |key: &str, reason: String| EnvError::BadKwarg { env: "render".into(), key: key.into(), reason };
    let render_mode = kw.opt_string("render_mode")?;
    if let Some(m) = &render_mode
        && !matches!(m.as_str(), "rgb_array" | "depth_array" | "rgbd_tuple" | "human")
    {
        return Err(bad("render_mode", format!("unknown render mode '{m}' (valid: rgb_array, depth_array, rgbd_tuple, human)")));
    }
    let camera_id = match kw.ignored("camera_id") {
        None => None,
        Some(v) => match v.as_i64() {
            Some(i) if i >= -1 => Some(i),
            _ => return Err(bad("camera_id", format!("expected -1 (free camera) or a camera index, got {v}"))),
        },
    };
    let camera_name = kw.opt_string("camera_name")?;
    if camera_id.is_some() && camera_name.is_some() {
        return Err(bad("camera_name", "camera_id and camera_name cannot both be given".into()));
    }
    let default_camera_config = match kw.ignored("default_camera_config") {
        None => None,
        Some(v) => Some(CameraConfig::from_json(&v)?),
    };
    let visual_options = match kw.ignored("visual_options") {
        None => Vec::new(),
        Some(serde_json::Value::Object(m)) => {
            let mut out = Vec::new();
            for (k, v) in m {
                let i: usize = k.parse().map_err(|_| bad("visual_options", format!("key '{k}' is not an mjtVisFlag index")))?;
                let on = match v {
                    serde_json::Value::Bool(b) => b,
                    serde_json::Value::Number(n) if n.as_u64().is_some_and(|x| x <= 1) => n.as_u64() == Some(1),
                    other => return Err(bad("visual_options", format!("flag {i}: expected true/false, got {other}"))),
                };
                out.push((i, on));
            }
            out
        }
        Some(v) => return Err(bad("visual_options", format!("expected an object {{flag index: bool}}, got {v}"))),
    };
    let render_quality = match kw.opt_string("render_quality")? {
        None => Quality::Reference,
        Some(q) => Quality::parse(&q)?,
    };
    let obs_type = match kw.opt_string("obs_type")?.as_deref() {
        None | Some("state") => ObsType::State,
        Some("pixels") => ObsType::Pixels,
        Some(other) => return Err(bad("obs_type", format!("unknown observation type '{other}' (valid: state, pixels)"))),
    };
    Ok(RenderKwargs {
        render_mode,
        width: kw.positive_usize("width", 480)?,
        height: kw.positive_usize("height", 480)?,
        camera_id,
        camera_name,
        default_camera_config,
        max_geom: kw.positive_usize("max_geom", 1000)?,
        visual_options,
        render_quality,
        obs_type,
    })
}

/// What an env observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObsType {
    /// The reference env's state vector (float64).
    #[default]
    State,
    /// An RGB frame of `render()`'s camera and size, `Box(0, 255, (H, W, 3), uint8)`.
    Pixels,
}

/// Gymnasium's rendering keyword arguments, plus nspg's preset and observation type.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderKwargs {
    /// `None`, or one of Gymnasium's MuJoCo render modes.
    pub render_mode: Option<String>,
    /// Frame width in pixels (480).
    pub width: usize,
    /// Frame height in pixels (480).
    pub height: usize,
    /// `camera_id`: -1 is the free camera, others a model camera.
    pub camera_id: Option<i64>,
    /// `camera_name`: a model camera.
    pub camera_name: Option<String>,
    /// Free-camera settings (replaces the env's `DEFAULT_CAMERA_CONFIG`, as in Gymnasium).
    pub default_camera_config: Option<CameraConfig>,
    /// Maximum number of geoms in the render scene.
    pub max_geom: usize,
    /// MuJoCo visual flags to set (mjtVisFlag index, on).
    pub visual_options: Vec<(usize, bool)>,
    /// The quality preset.
    pub render_quality: Quality,
    /// State or pixel observations.
    pub obs_type: ObsType,
}
