//! Headless rendering: an EGL context per render thread, one MuJoCo render context per model,
//! Gymnasium's cameras, two quality presets, pixel observations and a frame-stack helper.
//!
//! # Threading model (enforced by types)
//! [`EnvRenderer`] is the `Send` handle an environment owns: settings, views and camera state,
//! no GL objects. The GL objects live in a per-thread store: one [`egl`] GL context per thread
//! and, per handle, a `ModelRenderer` (`MjrContext` + `MjvScene`), all `!Send`. Rendering from a
//! thread that has none creates them there; a handle dropped on another thread queues its
//! renderers for removal by their own thread (unless that thread has exited, taking its store
//! with it). `offscreen()` is re-selected before every frame
//! (several `MjrContext`s in one GL context render black otherwise), and the EGL display is never
//! terminated.

pub mod camera;
pub mod egl;
pub mod frames;

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::ThreadId;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_rendering::{MjrContext, MjrRectangle, MjtDepthMap};
use mujoco_rs::wrappers::mj_visualization::{MjtRndFlag, MjvCamera, MjvOption, MjvPerturb, MjvScene};

pub use camera::{CameraConfig, CameraSpec};
pub use frames::FrameStack;

pub use crate::image::DepthImage;
use crate::image::Image;

/// Slices of builtin round shapes in the fast preset (MuJoCo's default: 28).
pub const FAST_NUMSLICES: i32 = 12;
/// Stacks of builtin round shapes in the fast preset (MuJoCo's default: 16).
pub const FAST_NUMSTACKS: i32 = 6;

/// Largest `max_geom` accepted: a scene of that many geoms is a few hundred MB; more makes
/// MuJoCo's allocation fail, which ends the process inside MuJoCo.
pub const MAX_GEOM: usize = 1_000_000;

/// Largest frame side accepted (MuJoCo ends the process when GL cannot allocate the buffer).
pub const MAX_SIDE: usize = 8192;

/// What can go wrong while rendering; never a process exit.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The EGL library could not be loaded.
    #[error(
        "cannot load the EGL library ({0}); install the Debian packages {pkgs} (apt-get install {pkgs}), or point {var} at libEGL.so.1",
        pkgs = egl::DEBIAN_PACKAGES,
        var = egl::LIBRARY_ENV
    )]
    NoEgl(String),
    /// `MUJOCO_GL` names a backend this build does not have.
    #[error("MUJOCO_GL={0:?} is not supported; valid values: egl (or unset, which means egl)")]
    UnsupportedBackend(String),
    /// `MUJOCO_EGL_DEVICE_ID` is not an index of an EGL device.
    #[error("MUJOCO_EGL_DEVICE_ID={0:?} is not valid: {1}")]
    BadDeviceId(String, String),
    /// No EGL display could be initialised.
    #[error("no EGL display could be initialised ({0}); install {pkgs} for Mesa's llvmpipe, or the NVIDIA driver's EGL", pkgs = egl::DEBIAN_PACKAGES)]
    NoDisplay(String),
    /// Making or using the GL context failed.
    #[error("EGL/OpenGL context error: {0}")]
    Context(String),
    /// A bad rendering setting (camera, size, preset, visual option).
    #[error("render setting '{key}': {reason}")]
    BadSetting {
        /// The keyword argument.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

/// A quality preset, applied to the model copy the render context is made from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// MuJoCo's defaults: byte-identical to Python's `mujoco.Renderer` on the same GL.
    #[default]
    Reference,
    /// For CPU-bound work: 512² shadow map, no MSAA, no shadows, no reflections, coarser
    /// builtin shapes (12 slices × 6 stacks) and each plane drawn as one quad.
    Fast,
}

impl Quality {
    /// Parses `reference` or `fast`.
    pub fn parse(s: &str) -> Result<Self, RenderError> {
        match s {
            "reference" => Ok(Quality::Reference),
            "fast" => Ok(Quality::Fast),
            other => Err(RenderError::BadSetting {
                key: "render_quality".into(),
                reason: format!("unknown preset '{other}' (valid: reference, fast)"),
            }),
        }
    }

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            Quality::Reference => "reference",
            Quality::Fast => "fast",
        }
    }
}

/// Settings shared by every view of one env (they shape its render context).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// The quality preset.
    pub quality: Quality,
    /// Maximum number of geoms in the scene (Gymnasium: 1000).
    pub max_geom: usize,
    /// `mjvOption.flags` entries to set (Gymnasium's `visual_options`: flag index → on/off).
    pub visual_flags: Vec<(usize, bool)>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self { quality: Quality::Reference, max_geom: 1000, visual_flags: Vec::new() }
    }
}

/// One camera and frame size.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewConfig {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The camera.
    pub camera: CameraSpec,
}

struct View {
    cfg: ViewConfig,
    /// Resolved at the view's first frame (Gymnasium initialises its camera then).
    cam: Option<MjvCamera>,
}

impl std::fmt::Debug for View {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("View").field("cfg", &self.cfg).field("initialised", &self.cam.is_some()).finish()
    }
}

/// The `Send` rendering handle of one env: settings, views and camera state; the GL objects it
/// uses live on each rendering thread.
#[derive(Debug)]
pub struct EnvRenderer {
    key: u64,
    settings: RenderSettings,
    views: Vec<View>,
    offscreen: (usize, usize),
    threads: Vec<ThreadId>,
}

static NEXT_KEY: AtomicU64 = AtomicU64::new(1);
/// Renderers whose handle was dropped on another thread, and the threads that hold a GL store.
static ORPHANS: Mutex<Orphans> = Mutex::new(Orphans { queue: Vec::new(), live: Vec::new() });

/// The removal queue, kept with the threads it may name so that no entry outlives its thread.
struct Orphans {
    /// (owning thread, key) of renderers to remove.
    queue: Vec<(ThreadId, u64)>,
    /// Threads whose GL store is alive (a store's renderers go with it when its thread exits).
    live: Vec<ThreadId>,
}
static ORPHAN_COUNT: AtomicUsize = AtomicUsize::new(0);

impl EnvRenderer {
    /// A handle for `model` with the given views (checked against the model: camera ids and
    /// names, sizes). Nothing is allocated on the GL side until the first frame.
    pub fn new(model: &MjModel, settings: RenderSettings, views: Vec<ViewConfig>) -> Result<Self, RenderError> {
        let mut off = (0usize, 0usize);
        for v in &views {
            for (key, side) in [("width", v.width), ("height", v.height)] {
                if side == 0 || side > MAX_SIDE {
                    return Err(RenderError::BadSetting { key: key.into(), reason: format!("{side} is outside 1..={MAX_SIDE}") });
                }
            }
            v.camera.validate(model)?;
            off = (off.0.max(v.width), off.1.max(v.height));
        }
        let nflag = MjvOption::default().flags.len();
        if let Some((i, _)) = settings.visual_flags.iter().find(|(i, _)| *i >= nflag) {
            return Err(RenderError::BadSetting {
                key: "visual_options".into(),
                reason: format!("flag index {i} is out of range (mjtVisFlag has {nflag} flags)"),
            });
        }
        if settings.max_geom == 0 || settings.max_geom > MAX_GEOM {
            // MuJoCo ends the process when it cannot allocate the scene.
            return Err(RenderError::BadSetting {
                key: "max_geom".into(),
                reason: format!("{} is outside 1..={MAX_GEOM}", settings.max_geom),
            });
        }
        Ok(Self {
            key: NEXT_KEY.fetch_add(1, Ordering::Relaxed),
            settings,
            views: views.into_iter().map(|cfg| View { cfg, cam: None }).collect(),
            offscreen: off,
            threads: Vec::new(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// The configuration of view `i`.
    pub fn view(&self, i: usize) -> Option<&ViewConfig> {
        self.views.get(i).map(|v| &v.cfg)
    }

    /// Renders view `view` of the current state of `data` (RGB, and depth when asked).
    pub fn render(
        &mut self,
        view: usize,
        data: &mut MjData<Arc<MjModel>>,
        with_depth: bool,
    ) -> Result<(Image, Option<DepthImage>), RenderError> {
        let v =
            self.views.get_mut(view).ok_or_else(|| RenderError::BadSetting { key: "view".into(), reason: format!("no view {view}") })?;
        let cam = v.cam.get_or_insert_with(|| v.cfg.camera.initial_camera(data));
        let (w, h) = (v.cfg.width, v.cfg.height);
        let tid = std::thread::current().id();
        if !self.threads.contains(&tid) {
            self.threads.push(tid);
        }
        let (key, settings, off) = (self.key, &self.settings, self.offscreen);
        with_thread_gl(|tgl| {
            let ThreadGl { gl, renderers, .. } = tgl;
            gl.make_current()?;
            let r = match renderers.entry(key) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => e.insert(ModelRenderer::new(gl, data.model(), settings, off)?),
            };
            r.render(gl, data, cam, w, h, with_depth)
        })
    }
}

impl Drop for EnvRenderer {
    fn drop(&mut self) {
        let here = std::thread::current().id();
        if self.threads.contains(&here) {
            // `try_with`: during thread teardown the store may already be gone.
            let _ = THREAD_GL.try_with(|t| {
                if let Ok(mut slot) = t.try_borrow_mut()
                    && let Some(tgl) = slot.as_mut()
                    && tgl.gl.make_current().is_ok()
                {
                    tgl.renderers.remove(&self.key);
                }
            });
        }
        if self.threads.iter().any(|t| *t != here) {
            let mut q = ORPHANS.lock().unwrap_or_else(|e| e.into_inner());
            // Threads that have exited took their renderers with them.
            let others: Vec<(ThreadId, u64)> =
                self.threads.iter().filter(|t| **t != here && q.live.contains(t)).map(|t| (*t, self.key)).collect();
            ORPHAN_COUNT.fetch_add(others.len(), Ordering::Relaxed);
            q.queue.extend(others);
        }
    }
}

/// This thread's GL context and the renderers made in it. Renderers are dropped first, with the
/// context current (an `MjrContext` frees GL objects), then the context.
struct ThreadGl {
    gl: egl::GlContext,
    /// The thread (read at creation: `thread::current` may not work during TLS teardown).
    id: ThreadId,
    renderers: HashMap<u64, ModelRenderer>,
}

impl Drop for ThreadGl {
    fn drop(&mut self) {
        let here = self.id;
        {
            let mut q = ORPHANS.lock().unwrap_or_else(|e| e.into_inner());
            q.live.retain(|t| *t != here);
            let before = q.queue.len();
            q.queue.retain(|(t, _)| *t != here);
            ORPHAN_COUNT.fetch_sub(before - q.queue.len(), Ordering::Relaxed);
        }
        if self.gl.make_current().is_ok() {
            self.renderers.clear();
        } else {
            // Without a current context freeing GL objects is undefined; leak them instead.
            for (_, r) in self.renderers.drain() {
                std::mem::forget(r);
            }
        }
    }
}

thread_local! {
    static THREAD_GL: RefCell<Option<ThreadGl>> = const { RefCell::new(None) };
}

/// Runs `f` with this thread's GL store, creating the GL context on first use.
fn with_thread_gl<T>(f: impl FnOnce(&mut ThreadGl) -> Result<T, RenderError>) -> Result<T, RenderError> {
    THREAD_GL.with(|t| {
        let mut slot = t.try_borrow_mut().map_err(|_| RenderError::Context("re-entrant render call on this thread".into()))?;
        if slot.is_none() {
            let id = std::thread::current().id();
            *slot = Some(ThreadGl { gl: egl::GlContext::new()?, id, renderers: HashMap::new() });
            ORPHANS.lock().unwrap_or_else(|e| e.into_inner()).live.push(id);
        }
        let tgl = slot.as_mut().ok_or_else(|| RenderError::Context("GL store missing".into()))?;
        if ORPHAN_COUNT.load(Ordering::Relaxed) > 0 {
            let here = std::thread::current().id();
            let mut q = ORPHANS.lock().unwrap_or_else(|e| e.into_inner());
            let before = q.queue.len();
            q.queue.retain(|(t, key)| {
                if *t == here {
                    tgl.renderers.remove(key);
                    false
                } else {
                    true
                }
            });
            ORPHAN_COUNT.fetch_sub(before - q.queue.len(), Ordering::Relaxed);
        }
        f(tgl)
    })
}

/// The GL platform this thread renders on (making the context if needed), for reports.
pub fn platform() -> Result<String, RenderError> {
    with_thread_gl(|t| Ok(t.gl.platform().to_string()))
}

/// Number of render contexts alive on this thread (for tests of create/drop cycles).
pub fn live_renderers_on_this_thread() -> usize {
    THREAD_GL.with(|t| t.borrow().as_ref().map_or(0, |g| g.renderers.len()))
}

/// Meshes with fewer faces than this are drawn as they are in the fast preset.
const FAST_MESH_MIN_FACES: usize = 200;
/// The fast preset's mesh simplification bound, relative to each mesh's extent (meshoptimizer's
/// error metric): 1 % of a 20 cm arm link is 2 mm, far below a pixel of a 64×64 frame.
const FAST_MESH_ERROR: f32 = 0.01;
/// The fraction of faces the simplifier aims for (the error bound usually stops it earlier).
const FAST_MESH_RATIO: f64 = 0.02;

/// The fast preset draws simplified meshes: in the rendering copy of the model (the physics
/// model is untouched, so collisions, inertias and every simulated number stay exact), each mesh
/// of at least `FAST_MESH_MIN_FACES` faces is decimated with meshoptimizer's simplifier within
/// `FAST_MESH_ERROR`; the kept triangles reuse the mesh's own vertices, and each corner takes
/// the normal and texture coordinate its vertex had in the original faces. Only `mesh_face*` and
/// `mesh_facenum` change, which is what MuJoCo uploads to the GL context. Returns the faces
/// (before, after).
pub fn decimate_meshes(m: &mut MjModel) -> (usize, usize) {
    let nmesh = usize::try_from(m.ffi().nmesh).unwrap_or(0);
    let (mut before, mut after) = (0usize, 0usize);
    for i in 0..nmesh {
        let (vadr, vnum) = (m.mesh_vertadr()[i] as usize, m.mesh_vertnum()[i] as usize);
        let (fadr, fnum) = (m.mesh_faceadr()[i] as usize, m.mesh_facenum()[i] as usize);
        before += fnum;
        if fnum < FAST_MESH_MIN_FACES || vnum < 3 {
            after += fnum;
            continue;
        }
        let verts: Vec<[f32; 3]> = m.mesh_vert()[vadr..vadr + vnum].to_vec();
        let faces: Vec<[i32; 3]> = m.mesh_face()[fadr..fadr + fnum].to_vec();
        let normals: Vec<[i32; 3]> = m.mesh_facenormal()[fadr..fadr + fnum].to_vec();
        let texcoords: Vec<[i32; 3]> = m.mesh_facetexcoord()[fadr..fadr + fnum].to_vec();
        if faces.iter().flatten().any(|&v| v < 0 || v as usize >= vnum) {
            after += fnum;
            continue;
        }
        // Weld vertices at equal positions first (mesh files often store each triangle's corners
        // separately, which leaves the simplifier no edge to collapse); `rep` maps a welded
        // vertex back to its first original vertex.
        let mut weld: HashMap<[u32; 3], u32> = HashMap::with_capacity(vnum);
        let mut rep: Vec<u32> = Vec::new();
        let mut welded_pos: Vec<[f32; 3]> = Vec::new();
        let remap: Vec<u32> = verts
            .iter()
            .enumerate()
            .map(|(v, p)| {
                *weld.entry([p[0].to_bits(), p[1].to_bits(), p[2].to_bits()]).or_insert_with(|| {
                    rep.push(v as u32);
                    welded_pos.push(*p);
                    (rep.len() - 1) as u32
                })
            })
            .collect();
        let idx: Vec<u32> = faces.iter().flatten().map(|&v| remap[v as usize]).collect();
        let target = 3 * ((fnum as f64 * FAST_MESH_RATIO) as usize).max(4);
        let welded = meshopt::simplify_decoder(&idx, &welded_pos, target, FAST_MESH_ERROR, meshopt::SimplifyOptions::None, None);
        if welded.len() < 3 || welded.len() >= idx.len() {
            after += fnum;
            continue;
        }
        let out: Vec<u32> = welded.iter().map(|&w| rep[w as usize]).collect();
        // The normal and texcoord index each vertex had at its first corner.
        let mut vnormal = vec![-1i32; vnum];
        let mut vtex = vec![-1i32; vnum];
        for ((f, n), t) in faces.iter().zip(&normals).zip(&texcoords) {
            for k in 0..3 {
                let v = f[k] as usize;
                if vnormal[v] < 0 {
                    vnormal[v] = n[k];
                    vtex[v] = t[k];
                }
            }
        }
        let kept = out.len() / 3;
        // SAFETY: the writes stay inside this mesh's face range (kept < fnum), in a model copy
        // used only to build the render context; the indices written are valid vertex, normal
        // and texcoord indices of the same mesh (taken from its own faces).
        unsafe {
            let face = m.mesh_face_mut();
            for (j, tri) in out.chunks_exact(3).enumerate() {
                face[fadr + j] = [tri[0] as i32, tri[1] as i32, tri[2] as i32];
            }
            let fnormal = m.mesh_facenormal_mut();
            for (j, tri) in out.chunks_exact(3).enumerate() {
                fnormal[fadr + j] = [vnormal[tri[0] as usize], vnormal[tri[1] as usize], vnormal[tri[2] as usize]];
            }
            let ftex = m.mesh_facetexcoord_mut();
            for (j, tri) in out.chunks_exact(3).enumerate() {
                ftex[fadr + j] = [vtex[tri[0] as usize], vtex[tri[1] as usize], vtex[tri[2] as usize]];
            }
            m.mesh_facenum_mut()[i] = kept as i32;
        }
        after += kept;
    }
    (before, after)
}

/// One model's MuJoCo render context and scene, on the thread of its GL context.
struct ModelRenderer {
    ctx: MjrContext,
    scene: MjvScene,
    opt: MjvOption,
    pert: MjvPerturb,
    rgb: Vec<u8>,
    depth: Vec<f32>,
    znear: f32,
    zfar: f32,
}

impl ModelRenderer {
    fn new(gl: &egl::GlContext, model: &MjModel, s: &RenderSettings, off: (usize, usize)) -> Result<Self, RenderError> {
        // The preset and the grown offscreen buffer are set on a copy of the model (same
        // layout) before the context is made, so the physics model stays untouched.
        // The copy shares the model's layout record (computed here, before any edit): the fast
        // preset's simplified meshes change face counts, not which ids the scene may name.
        let _ = model.layout();
        let mut m = model.clone();
        {
            let vis = m.vis_mut();
            // Gymnasium grows (never shrinks) the offscreen buffer to the requested size.
            vis.global.offwidth = vis.global.offwidth.max(i32::try_from(off.0).unwrap_or(i32::MAX));
            vis.global.offheight = vis.global.offheight.max(i32::try_from(off.1).unwrap_or(i32::MAX));
            if s.quality == Quality::Fast {
                vis.quality.shadowsize = 512;
                vis.quality.offsamples = 0;
                // Builtin spheres, capsules and cylinders with 12 slices × 6 stacks instead of
                // 28 × 16: vertex work dominates a small frame on llvmpipe (Hopper 64×64:
                // 0.79 → 0.28 ms of draw calls per frame), and the silhouettes are
                // indistinguishable at 64×64 and barely so at 256×256.
                vis.quality.numslices = FAST_NUMSLICES;
                vis.quality.numstacks = FAST_NUMSTACKS;
            }
        }
        if s.quality == Quality::Fast {
            // A plane's third size is the spacing of the grid MuJoCo draws it with: Hopper's floor
            // (20×20 m at 0.125 m) is 100k quads and dominated the frame on llvmpipe. The fast
            // preset draws each plane as one quad (textures still repeat as before).
            let planes: Vec<usize> = m
                .geom_type()
                .iter()
                .enumerate()
                .filter(|(_, t)| **t == mujoco_rs::prelude::MjtGeomBase::mjGEOM_PLANE)
                .map(|(i, _)| i)
                .collect();
            let sizes = m.geom_size_mut();
            for i in planes {
                let span = 2.0 * sizes[i][0].max(sizes[i][1]);
                if span > 0.0 {
                    sizes[i][2] = sizes[i][2].max(span);
                }
            }
        }
        if s.quality == Quality::Fast {
            decimate_meshes(&mut m);
        }
        gl.make_current()?;
        // SAFETY: `gl` is current on this thread (checked just above: MuJoCo would end the
        // process otherwise); the context is stored next to `gl`'s owner in `ThreadGl`, which
        // drops it on this thread with the context current.
        let mut ctx = unsafe { MjrContext::new(&m) };
        // SAFETY: writes a valid mjtDepthMap value into a plain field; `mujoco.Renderer` does
        // the same (reversed-Z depth), which also keeps the depth test identical to it.
        unsafe { ctx.ffi_mut().readDepthMap = MjtDepthMap::mjDEPTH_ZEROFAR as i32 };
        ctx.offscreen();
        if (ctx.off_width() as usize) < off.0 || (ctx.off_height() as usize) < off.1 {
            return Err(RenderError::Context(format!(
                "offscreen buffer is {}x{}, {}x{} was asked for",
                ctx.off_width(),
                ctx.off_height(),
                off.0,
                off.1
            )));
        }
        let mut scene = MjvScene::new(model, s.max_geom);
        if s.quality == Quality::Fast {
            // SAFETY: toggles render flags (plain bytes) of a scene this struct owns.
            let flags = unsafe { &mut scene.ffi_mut().flags };
            flags[MjtRndFlag::mjRND_SHADOW as usize] = 0;
            flags[MjtRndFlag::mjRND_REFLECTION as usize] = 0;
        }
        let mut opt = MjvOption::default();
        for &(i, on) in &s.visual_flags {
            opt.flags[i] = u8::from(on);
        }
        let extent = model.stat().extent as f32;
        Ok(Self {
            ctx,
            scene,
            opt,
            pert: MjvPerturb::default(),
            rgb: Vec::new(),
            depth: Vec::new(),
            znear: model.vis().map.znear * extent,
            zfar: model.vis().map.zfar * extent,
        })
    }

    fn render(
        &mut self,
        gl: &egl::GlContext,
        data: &mut MjData<Arc<MjModel>>,
        cam: &mut MjvCamera,
        w: usize,
        h: usize,
        with_depth: bool,
    ) -> Result<(Image, Option<DepthImage>), RenderError> {
        gl.make_current()?;
        // Re-select this context's offscreen buffer: another MjrContext may have bound its own.
        self.ctx.offscreen();
        self.scene.update(data, &self.opt, &self.pert, cam);
        let rect = MjrRectangle::new(0, 0, w as i32, h as i32);
        self.scene.render(&rect, &self.ctx);
        self.rgb.resize(w * h * 3, 0);
        if with_depth {
            self.depth.resize(w * h, 0.0);
        }
        self.ctx
            .read_pixels(Some(&mut self.rgb), with_depth.then_some(&mut self.depth[..]), &rect)
            .map_err(|e| RenderError::Context(format!("mjr_readPixels: {e}")))?;
        // MuJoCo reads bottom-up: flip to top row first.
        let row = w * 3;
        let mut rgb = Vec::with_capacity(w * h * 3);
        for r in (0..h).rev() {
            rgb.extend_from_slice(&self.rgb[r * row..(r + 1) * row]);
        }
        let depth = with_depth.then(|| {
            let mut out = Vec::with_capacity(w * h);
            let ortho = self.scene.ffi().camera[0].orthographic != 0;
            let (zn, zf) = (f64::from(self.znear), f64::from(self.zfar));
            // mujoco.Renderer's linearisation of the reversed-Z buffer.
            let c = -0.5 * (-(zf + zn) / (zf - zn)) - 0.5;
            let d = -0.5 * (-(2.0 * zf * zn) / (zf - zn));
            for r in (0..h).rev() {
                out.extend(self.depth[r * w..(r + 1) * w].iter().map(|&z| {
                    let z = f64::from(z);
                    (if ortho { zf - z * (zf - zn) } else { d / (z + c) }) as f32
                }));
            }
            DepthImage { width: w, height: h, depth: out }
        });
        Ok((Image { width: w, height: h, rgb }, depth))
    }
}
