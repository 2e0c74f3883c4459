//! The generic MuJoCo environment: [`MujocoEnv`] owns the physics, the seeded generator, the
//! renderer and the episode bookkeeping (Gymnasium's reset/step protocol); a [`Task`] owns
//! everything that makes one env differ from another (EnvPool's `MujocoEnv`, dm_control's
//! Physics/Task split): its episode start (with reset options such as `task_id`), the mapping
//! from an action to the actuator controls, the substeps, observation, reward, termination and
//! info keys. Every env family (locomotion, maze, manipulation) is a set of tasks over this.

use crate::env::{Env, EnvSpec, Info, InfoValue, ResetOptions, State, Step, check_action};
use crate::error::{EnvError, Result};
use crate::image::{DepthImage, Image, Observation};
use crate::kwargs::Kwargs;
use crate::physics::{Physics, SubstepStart};
use crate::render::{CameraConfig, CameraSpec, EnvRenderer, Quality, RenderSettings, ViewConfig};
use crate::rng::Rng;
use crate::space::{BoxSpace, DType};

/// What a task says about one step once the physics has advanced.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The reward of the step.
    pub reward: f64,
    /// Whether a terminal state of the MDP was reached.
    pub terminated: bool,
    /// The info dict of the step (the reference env's keys).
    pub info: Info,
}

/// A copy of the scene at a goal state, kept by a task-mode reset so that the env can render the
/// goal frame once the episode has started (OGBench renders it before restoring the initial state).
#[derive(Debug)]
pub struct GoalScene {
    /// The simulation data at the goal (a copy; it shares the compiled model).
    pub data: mujoco_rs::wrappers::MjData<std::sync::Arc<mujoco_rs::wrappers::MjModel>>,
    /// The model's geom colours at the goal (puzzle buttons show their goal states).
    pub geom_rgba: Vec<[f32; 4]>,
    /// Whether the frame is `info["goal"]` (pixel observations without `use_oracle_rep`).
    pub as_goal: bool,
    /// Whether the frame is `info["goal_rendered"]` (the `render_goal` reset option).
    pub as_rendered: bool,
}

impl GoalScene {
    /// The scene of `physics` now, or `None` when neither frame is wanted.
    pub fn capture(physics: &Physics, as_goal: bool, as_rendered: bool) -> Option<Self> {
        (as_goal || as_rendered).then(|| Self { data: physics.copy_data(), geom_rgba: physics.geom_rgba_all(), as_goal, as_rendered })
    }
}

/// The task half of an environment, over [`Physics`].
pub trait Task: Send + 'static {
    /// The dimension of the state observation.
    fn obs_dim(&self) -> usize;
    /// Writes the state observation of the current state into `out` (cleared by the caller).
    fn observe(&self, physics: &Physics, out: &mut Vec<f64>);
    /// The action space. The default is Gymnasium's: the actuators' ctrlrange cast to float32.
    fn action_space(&self, physics: &Physics) -> BoxSpace {
        let ranges = physics.model().actuator_ctrlrange();
        let low: Vec<f64> = ranges.iter().map(|r| f64::from(r[0] as f32)).collect();
        let high: Vec<f64> = ranges.iter().map(|r| f64::from(r[1] as f32)).collect();
        BoxSpace::bounded(low, high, DType::Float32)
    }
    /// MuJoCo steps per env step (Gymnasium's `frame_skip`).
    fn n_substeps(&self) -> usize;
    /// Whether `mj_rnePostConstraint` runs after the substeps (it fills `cfrc_ext`, which only
    /// tasks that read contact forces need).
    fn rne_post_constraint(&self) -> bool {
        false
    }
    /// Checks the reset options before anything moves (the default takes none), so a bad option
    /// leaves the env as it was.
    fn check_options(&self, options: &ResetOptions) -> Result<()> {
        match options.task_id {
            None => Ok(()),
            Some(id) => Err(EnvError::BadResetOption {
                key: "task_id".into(),
                reason: format!("this env has no evaluation tasks (got task_id {id})"),
            }),
        }
    }
    /// Starts an episode on freshly reset physics (`mj_resetData`: qpos0, zero velocities),
    /// drawing its randomness from `rng` only.
    fn initialize_episode(&mut self, physics: &mut Physics, rng: &mut Rng, options: &ResetOptions) -> Result<()>;
    /// Before the physics advances: reads what the reward needs from the current state and writes
    /// the actuator controls for `action` (already checked for shape and finiteness) into `ctrl`.
    fn before_step(&mut self, physics: &Physics, action: &[f64], ctrl: &mut [f64]) -> Result<()>;
    /// Just before the substeps: changes the state itself where the reference's step does
    /// (OGBench's point mass moves its `qpos` by the action). The default changes nothing.
    fn before_substeps(&mut self, _physics: &mut Physics, _action: &[f64]) -> Result<()> {
        Ok(())
    }
    /// After the substeps: reward, termination and info; `ctrl` is what reached the actuators.
    fn after_step(&mut self, physics: &mut Physics, ctrl: &[f64], dt: f64) -> Result<Outcome>;
    /// After the step's observation was taken: changes the state the next step starts from
    /// (OGBench's teleport maze moves the agent to a portal's exit). The default changes nothing.
    fn after_observation(&mut self, _physics: &mut Physics) -> Result<()> {
        Ok(())
    }
    /// The info dict of `reset`.
    fn reset_info(&self, physics: &Physics) -> Info;
    /// The goal scene the last reset kept, if any, for the env to render into the reset info.
    fn take_goal_scene(&mut self) -> Option<GoalScene> {
        None
    }
    /// OGBench's `task_infos`: each evaluation task's name, start and goal under OGBench's keys
    /// (`task_name`, `init_xyzs`, `goal_ij`, ...); empty for envs without evaluation tasks.
    fn task_infos(&self) -> Vec<serde_json::Value> {
        Vec::new()
    }
    /// Task state beyond the physics that an exact replay needs (`task_id`, `success`, ...).
    fn task_state(&self) -> Vec<(String, Vec<f64>)> {
        Vec::new()
    }
    /// Checks one key of a [`Task::task_state`] to be restored, before anything moves; the
    /// default accepts every value.
    fn check_task_state(&self, _key: &str, _value: &[f64]) -> Result<()> {
        Ok(())
    }
    /// Restores one key of [`Task::task_state`]; `Ok(false)` for a key the task does not have.
    /// Called after the physics keys are restored.
    fn set_task_state(&mut self, _physics: &mut Physics, _key: &str, _value: &[f64]) -> Result<bool> {
        Ok(false)
    }
    /// The keys of [`Task::task_state`] that change the compiled model (the Adroit pen's target
    /// orientation): `set_full_state` restores them before the physics, so the derived quantities
    /// it recomputes see them. The default has none.
    fn model_state_keys(&self) -> &'static [&'static str] {
        &[]
    }
    /// The env's free camera for `render()` (Gymnasium's `DEFAULT_CAMERA_CONFIG`).
    fn default_camera_config(&self) -> CameraConfig {
        CameraConfig::default()
    }
}

/// An environment: [`Physics`] plus a [`Task`], with Gymnasium's reset/step protocol.
pub struct MujocoEnv<T: Task> {
    physics: Physics,
    task: T,
    spec: EnvSpec,
    dt: f64,
    observation_space: BoxSpace,
    action_space: BoxSpace,
    rng: Option<Rng>,
    elapsed_steps: usize,
    needs_reset: bool,
    ctrl: Vec<f64>,
    obs_buf: Vec<f64>,
    /// The rendering handle (no GL objects until the first frame); view 0 is `render()`'s.
    renderer: EnvRenderer,
    obs_type: ObsType,
    /// The last pixel observation (`obs_type="pixels"`), so `observation()` needs no GL.
    frame: Option<Image>,
}

impl<T: Task> std::fmt::Debug for MujocoEnv<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MujocoEnv").field("id", &self.spec.id).field("elapsed_steps", &self.elapsed_steps).finish()
    }
}

impl<T: Task> MujocoEnv<T> {
    /// Builds the env. `spec.max_episode_steps` is the time limit this env applies itself
    /// (`None` when a wrapper such as Gymnasium's `TimeLimit` does it).
    pub fn new(physics: Physics, task: T, spec: EnvSpec) -> Result<Self> {
        let nu = physics.nu();
        let action_space = task.action_space(&physics);
        let observation_space = BoxSpace::unbounded(task.obs_dim(), DType::Float64);
        let dt = physics.timestep() * task.n_substeps() as f64;
        let obs_dim = task.obs_dim();
        let renderer = EnvRenderer::new(
            physics.model(),
            RenderSettings::default(),
            vec![ViewConfig { width: 480, height: 480, camera: CameraSpec::Free(task.default_camera_config()) }],
        )?;
        Ok(Self {
            physics,
            task,
            spec,
            dt,
            observation_space,
            action_space,
            rng: None,
            elapsed_steps: 0,
            needs_reset: true,
            ctrl: vec![0.0; nu],
            obs_buf: Vec::with_capacity(obs_dim),
            renderer,
            obs_type: ObsType::State,
            frame: None,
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
        self.renderer = EnvRenderer::new(self.physics.model(), settings, vec![ViewConfig { width: rk.width, height: rk.height, camera }])?;
        self.obs_type = rk.obs_type;
        if rk.obs_type == ObsType::Pixels {
            self.observation_space = BoxSpace::image(rk.height, rk.width, 3);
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

    /// The task and the physics, mutably (for data collection's `set_new_target`, which moves the
    /// goal mid-episode; state observations do not change, pixel ones only through colours that
    /// the next step renders).
    pub fn task_and_physics_mut(&mut self) -> (&mut T, &mut Physics) {
        (&mut self.task, &mut self.physics)
    }

    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> usize {
        self.elapsed_steps
    }

    /// `render()`'s frame of a goal scene: its colours are put on the model for the frame only.
    fn render_goal_scene(
        &mut self,
        mut data: mujoco_rs::wrappers::MjData<std::sync::Arc<mujoco_rs::wrappers::MjModel>>,
        geom_rgba: &[[f32; 4]],
    ) -> Result<Image> {
        let now = self.physics.geom_rgba_all();
        self.physics.set_geom_rgba_all(geom_rgba);
        let frame = self.renderer.render(0, &mut data, false);
        self.physics.set_geom_rgba_all(&now);
        Ok(frame?.0)
    }

    /// The observation of the current state: the state vector (also left in `obs_buf`), or with
    /// pixel observations the rendered frame.
    fn obs_now(&mut self) -> Result<Observation> {
        self.obs_buf.clear();
        self.task.observe(&self.physics, &mut self.obs_buf);
        match self.obs_type {
            ObsType::State => Ok(Observation::State(self.obs_buf.clone())),
            ObsType::Pixels => {
                let (img, _) = self.renderer.render(0, self.physics.data_mut(), false)?;
                self.frame = Some(img.clone());
                Ok(Observation::Pixels(img))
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

    fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(Observation, Info)> {
        self.task.check_options(options)?;
        let rng = match (seed, self.rng.take()) {
            (Some(s), _) => Rng::seed_from_u64(s),
            (None, Some(r)) => r,
            (None, None) => Rng::from_entropy(),
        };
        let rng = self.rng.insert(rng);
        self.physics.reset();
        // Until the episode has started, stepping is refused (a failed start leaves no half episode).
        self.needs_reset = true;
        self.task.initialize_episode(&mut self.physics, rng, options)?;
        self.physics.check_fatal()?;
        self.elapsed_steps = 0;
        let obs = self.obs_now()?;
        let mut info = self.task.reset_info(&self.physics);
        if let Some(scene) = self.task.take_goal_scene() {
            let frame = self.render_goal_scene(scene.data, &scene.geom_rgba)?;
            if scene.as_goal {
                info.insert("goal", InfoValue::Image(frame.clone()));
            }
            if scene.as_rendered {
                info.insert("goal_rendered", InfoValue::Image(frame));
            }
        }
        self.needs_reset = false;
        Ok((obs, info))
    }

    fn step(&mut self, action: &[f64]) -> Result<Step> {
        if self.needs_reset {
            return Err(EnvError::StepBeforeReset);
        }
        check_action(action, self.action_space.size())?;
        self.task.before_step(&self.physics, action, &mut self.ctrl)?;
        self.task.before_substeps(&mut self.physics, action)?;
        let warning = self.physics.step(&self.ctrl, self.task.n_substeps(), self.task.rne_post_constraint());
        if let Err(e) = self.physics.check_fatal() {
            self.needs_reset = true;
            return Err(e);
        }
        let Outcome { reward, terminated, mut info } = self.task.after_step(&mut self.physics, &self.ctrl, self.dt)?;
        let obs = self.obs_now()?;
        if let Some(i) = self.obs_buf.iter().position(|x| !x.is_finite()) {
            return Err(EnvError::Diverged(format!(
                "observation entry {i} is {} after step {}{}",
                self.obs_buf[i],
                self.elapsed_steps + 1,
                warning.map(|w| format!(" (MuJoCo: {w})")).unwrap_or_default()
            )));
        }
        self.task.after_observation(&mut self.physics)?;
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

    fn task_infos(&self) -> Vec<serde_json::Value> {
        self.task.task_infos()
    }

    fn model_mjb(&self) -> Option<Vec<u8>> {
        let m = self.physics.model();
        let mut buf = vec![0u8; m.size()];
        m.save_to_buffer(&mut buf).ok().map(|()| buf)
    }

    unsafe fn copy_data_into(&self, dest_model: *const mujoco_rs::mujoco_c::mjModel, dest: *mut mujoco_rs::mujoco_c::mjData) -> bool {
        let m = self.physics.model().ffi();
        if dest_model.is_null() || dest.is_null() {
            return false;
        }
        // SAFETY: the caller guarantees a live model; only its size fields are read.
        let other = unsafe { &*dest_model };
        let same = m.nq == other.nq
            && m.nv == other.nv
            && m.nu == other.nu
            && m.na == other.na
            && m.nbody == other.nbody
            && m.nmocap == other.nmocap
            && m.nuserdata == other.nuserdata
            && m.nsensordata == other.nsensordata
            && m.nplugin == other.nplugin
            && m.nbuffer == other.nbuffer
            && m.narena == other.narena;
        if same {
            // SAFETY: `dest` was made for a model of these sizes (checked above; the caller
            // guarantees it is live and unaliased); the source is this env's own data.
            unsafe { mujoco_rs::mujoco_c::mj_copyData(dest, m, self.physics.data().ffi()) };
        }
        same
    }

    fn full_state(&self) -> Vec<(String, Vec<f64>)> {
        let d = self.physics.data();
        // After a step, the last substep's start (from which one mj_step gives the step's derived
        // quantities again); otherwise the current state, whose derived quantities are fresh.
        let (sq, sv, sw, st) = match self.physics.last_substep() {
            Some(s) => (s.qpos.to_vec(), s.qvel.to_vec(), s.qacc_warmstart.to_vec(), s.time),
            None => (d.qpos().to_vec(), d.qvel().to_vec(), d.qacc_warmstart().to_vec(), d.time()),
        };
        let mut out = vec![
            ("qpos".to_string(), d.qpos().to_vec()),
            ("qvel".to_string(), d.qvel().to_vec()),
            ("qacc_warmstart".to_string(), d.qacc_warmstart().to_vec()),
            ("ctrl".to_string(), d.ctrl().to_vec()),
            ("substep_qpos".to_string(), sq),
            ("substep_qvel".to_string(), sv),
            ("substep_qacc_warmstart".to_string(), sw),
            ("substep_time".to_string(), vec![st]),
        ];
        if !d.act().is_empty() {
            let act = self.physics.last_substep().map_or_else(|| d.act().to_vec(), |s| s.act.clone());
            out.push(("substep_act".to_string(), act));
        }
        if !d.mocap_pos().is_empty() {
            out.push(("mocap_pos".into(), d.mocap_pos().iter().flatten().copied().collect()));
            out.push(("mocap_quat".into(), d.mocap_quat().iter().flatten().copied().collect()));
        }
        out.push(("cfrc_ext".into(), d.cfrc_ext().iter().flatten().copied().collect()));
        out.push(("elapsed_steps".into(), vec![self.elapsed_steps as f64]));
        out.extend(self.task.task_state());
        out
    }

    /// Restores a [`full_state`](Env::full_state): qpos, qvel, mocap and ctrl, `mj_forward` (or,
    /// for a state taken after a step, whose `substep_*` differ from qpos/qvel, one `mj_step`
    /// from the last substep's start and qpos/qvel set again: such a state's derived quantities
    /// are that substep's), then the
    /// solver warm start and `cfrc_ext` (which `mj_forward` leaves alone), the step counter and
    /// the task's keys. Every key and length is checked before anything moves.
    fn set_full_state(&mut self, entries: &[(String, Vec<f64>)]) -> Result<()> {
        let (nq, nv) = (self.physics.nq(), self.physics.nv());
        let nmocap = self.physics.data().mocap_pos().len();
        let nbody = self.physics.data().cfrc_ext().len();
        let known: Vec<String> = self.full_state().into_iter().map(|(k, _)| k).collect();
        for (k, v) in entries {
            let want = match k.as_str() {
                "qpos" | "substep_qpos" => Some(nq),
                "qvel" | "qacc_warmstart" | "substep_qvel" | "substep_qacc_warmstart" => Some(nv),
                "ctrl" => Some(self.physics.nu()),
                "substep_act" => Some(self.physics.data().act().len()),
                "substep_time" => Some(1),
                "mocap_pos" => Some(3 * nmocap),
                "mocap_quat" => Some(4 * nmocap),
                "cfrc_ext" => Some(6 * nbody),
                "elapsed_steps" => Some(1),
                other if known.iter().any(|n| n == other) => {
                    self.task.check_task_state(other, v)?;
                    None
                }
                other => {
                    return Err(EnvError::BadState(format!(
                        "{}: the state has no key '{other}' (keys: {})",
                        self.spec.id,
                        known.join(", ")
                    )));
                }
            };
            if let Some(n) = want
                && v.len() != n
            {
                return Err(EnvError::BadState(format!("{}: '{k}' has {} entries, expected {n}", self.spec.id, v.len())));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(EnvError::BadState(format!("{}: '{k}'[{i}] is not finite", self.spec.id)));
            }
        }
        let get = |k: &str| entries.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_slice());
        let (Some(qpos), Some(qvel)) = (get("qpos"), get("qvel")) else {
            return Err(EnvError::BadState(format!("{}: the state needs qpos and qvel", self.spec.id)));
        };
        if let Some(e) = get("elapsed_steps").map(|e| e[0])
            && (e < 0.0 || e.fract() != 0.0)
        {
            return Err(EnvError::BadState(format!("{}: elapsed_steps {e} is not a step count", self.spec.id)));
        }
        let substep = match (get("substep_qpos"), get("substep_qvel"), get("substep_qacc_warmstart"), get("substep_time"), get("ctrl")) {
            (None, None, None, None, None) => None,
            (Some(sq), Some(sv), Some(sw), Some(st), Some(_)) => {
                let act = get("substep_act").map_or_else(|| self.physics.data().act().to_vec(), <[f64]>::to_vec);
                Some(SubstepStart { qpos: sq.to_vec(), qvel: sv.to_vec(), act, qacc_warmstart: sw.to_vec(), time: st[0] })
            }
            _ => {
                return Err(EnvError::BadState(format!(
                    "{}: substep_qpos, substep_qvel, substep_qacc_warmstart, substep_time and ctrl go together \
                     (a state taken after a step needs all of them)",
                    self.spec.id
                )));
            }
        };
        // Task keys that change the model go first: the physics restore below recomputes the
        // derived quantities (mj_forward or the last substep) with them in place.
        let model_keys = self.task.model_state_keys();
        for (k, v) in entries.iter().filter(|(k, _)| model_keys.contains(&k.as_str())) {
            if !self.task.set_task_state(&mut self.physics, k, v)? {
                return Err(EnvError::BadState(format!("{}: the state has no key '{k}'", self.spec.id)));
            }
        }
        {
            let d = self.physics.data_mut();
            d.qpos_mut().copy_from_slice(qpos);
            d.qvel_mut().copy_from_slice(qvel);
            if let Some(p) = get("mocap_pos") {
                d.mocap_pos_mut().iter_mut().flatten().zip(p).for_each(|(x, &y)| *x = y);
            }
            if let Some(q) = get("mocap_quat") {
                d.mocap_quat_mut().iter_mut().flatten().zip(q).for_each(|(x, &y)| *x = y);
            }
        }
        if let Some(c) = get("ctrl") {
            self.physics.data_mut().ctrl_mut().copy_from_slice(c);
        }
        match substep {
            // A state taken after a step: its derived quantities are the last substep's.
            Some(start) if (start.qpos.as_slice(), start.qvel.as_slice()) != (qpos, qvel) => {
                self.physics.set_stepped_state(qpos, qvel, &start);
            }
            Some(start) => {
                // Fresh derived quantities: the state's time is the "substep" one.
                self.physics.data_mut().set_time(start.time);
                self.physics.forward();
            }
            None => self.physics.forward(),
        }
        {
            let d = self.physics.data_mut();
            if let Some(w) = get("qacc_warmstart") {
                d.qacc_warmstart_mut().copy_from_slice(w);
            }
            if let Some(f) = get("cfrc_ext") {
                d.cfrc_ext_mut().iter_mut().flatten().zip(f).for_each(|(x, &y)| *x = y);
            }
        }
        if let Some(e) = get("elapsed_steps") {
            self.elapsed_steps = e[0] as usize;
        }
        for (k, v) in entries {
            if !matches!(
                k.as_str(),
                "qpos"
                    | "qvel"
                    | "qacc_warmstart"
                    | "ctrl"
                    | "substep_qpos"
                    | "substep_qvel"
                    | "substep_qacc_warmstart"
                    | "substep_time"
                    | "substep_act"
                    | "mocap_pos"
                    | "mocap_quat"
                    | "cfrc_ext"
                    | "elapsed_steps"
            ) && !model_keys.contains(&k.as_str())
                && !self.task.set_task_state(&mut self.physics, k, v)?
            {
                return Err(EnvError::BadState(format!("{}: the state has no key '{k}'", self.spec.id)));
            }
        }
        self.physics.check_fatal()?;
        self.needs_reset = false;
        if self.obs_type == ObsType::Pixels {
            self.obs_now()?;
        }
        Ok(())
    }

    /// Sets qpos/qvel (with `mj_forward`); with pixel observations also renders the frame of
    /// the new state, so `observation()` describes it.
    fn set_state(&mut self, state: &State) -> Result<()> {
        self.physics.set_qpos_qvel(&state.qpos, &state.qvel)?;
        self.physics.check_fatal()?;
        if self.obs_type == ObsType::Pixels {
            self.obs_now()?;
        }
        Ok(())
    }

    /// With pixel observations this is the frame rendered by the last `reset`, `step` or
    /// `set_state` (rendering needs `&mut self`; a black frame before the first); state
    /// observations are computed from the current state.
    fn observation(&self) -> Observation {
        if self.obs_type == ObsType::Pixels {
            return Observation::Pixels(match &self.frame {
                Some(img) => img.clone(),
                None => {
                    let (h, w) = (self.observation_space.shape[0], self.observation_space.shape[1]);
                    Image { width: w, height: h, rgb: vec![0; h * w * 3] }
                }
            });
        }
        let mut out = Vec::with_capacity(self.task.obs_dim());
        self.task.observe(&self.physics, &mut out);
        Observation::State(out)
    }

    fn render(&mut self) -> Result<Image> {
        Ok(self.renderer.render(0, self.physics.data_mut(), false)?.0)
    }

    fn render_depth(&mut self) -> Result<DepthImage> {
        let (_, depth) = self.renderer.render(0, self.physics.data_mut(), true)?;
        depth.ok_or_else(|| EnvError::RenderUnavailable("no depth buffer was read".into()))
    }
}

fn unreachable_camera_pair() -> Result<CameraSpec> {
    Err(EnvError::BadKwarg {
        env: "render".into(),
        key: "camera_name".into(),
        reason: "camera_id and camera_name cannot both be given".into(),
    })
}

/// Checks a model against what a task indexes: at least `min_nq` generalised positions (named in
/// the message as `joints`, the reference model's), at least one actuator.
pub fn check_model(physics: &Physics, model: &str, task: &'static str, min_nq: usize, joints: &str) -> Result<()> {
    if physics.nq() < min_nq {
        return Err(EnvError::ModelMismatch {
            model: model.to_string(),
            task,
            reason: format!("it has {} generalised positions, the task reads at least {min_nq} ({joints})", physics.nq()),
        });
    }
    if physics.nu() == 0 {
        return Err(EnvError::ModelMismatch { model: model.to_string(), task, reason: "it has no actuators".into() });
    }
    Ok(())
}

/// Loads the task's model: the embedded asset, or the user's `xml_file`.
pub fn load_model(xml_file: &Option<String>, embedded: &str, name: &str) -> Result<mujoco_rs::prelude::MjModel> {
    match xml_file {
        Some(path) => Physics::from_xml_path(std::path::Path::new(path)),
        None => Physics::from_xml_str(embedded, name),
    }
}

/// Gymnasium's `xml_file`: its default names the packaged model (ours is embedded); any other
/// value is a path to an MJCF file.
pub fn xml_file_kwarg(kw: &mut Kwargs, default_name: &str) -> Result<Option<String>> {
    Ok(kw.opt_string("xml_file")?.filter(|f| f != default_name))
}

/// Reads Gymnasium's `MujocoEnv` rendering keyword arguments plus nspg's `render_quality`
/// (`reference` | `fast`) and `obs_type` (`state` | `pixels`).
pub fn render_kwargs(kw: &mut Kwargs) -> Result<RenderKwargs> {
    render_kwargs_sized(kw, (480, 480))
}

/// As [`render_kwargs`], with the family's default frame size (OGBench's envs: 200×200).
pub fn render_kwargs_sized(kw: &mut Kwargs, default_size: (usize, usize)) -> Result<RenderKwargs> {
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
        width: kw.positive_usize("width", default_size.0)?,
        height: kw.positive_usize("height", default_size.1)?,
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
