//! A headless EGL context for MuJoCo's OpenGL renderer (toolchain.md route (b)).
//!
//! One EGL display per process (created once and never terminated: Mesa shares one display per
//! process, and `eglTerminate` on env drop breaks the other envs), one GL context per render
//! thread. `GlContext` is `!Send`: it is made, used and destroyed on one thread, which is how
//! EGL's thread binding (`EGL_BAD_ACCESS` otherwise) is enforced by the types.
//!
//! Platform choice: with `MUJOCO_EGL_DEVICE_ID` set, the EGL device platform on that device (as
//! `mujoco.egl` does); otherwise the first hardware EGL device (NVIDIA), else Mesa's surfaceless
//! platform (llvmpipe on a CPU machine), else the default display.

use std::ffi::c_void;
use std::marker::PhantomData;
use std::sync::Mutex;

use khronos_egl as egl;

use super::RenderError;

/// `EGL_PLATFORM_SURFACELESS_MESA`.
const PLATFORM_SURFACELESS_MESA: egl::Enum = 0x31DD;
/// `EGL_PLATFORM_DEVICE_EXT`.
const PLATFORM_DEVICE_EXT: egl::Enum = 0x313F;
/// `EGL_EXTENSIONS` as a device-string name.
const DEVICE_EXTENSIONS: egl::Int = 0x3055;

/// The Debian packages that provide a working EGL on CPU machines.
pub const DEBIAN_PACKAGES: &str = "libegl1 libegl-mesa0 libgl1-mesa-dri";

/// The environment variable that overrides the EGL library loaded (for tests and odd installs).
pub const LIBRARY_ENV: &str = "NSPG_EGL_LIBRARY";

type EglInstance = egl::DynamicInstance<egl::EGL1_5>;
type QueryDevices = unsafe extern "system" fn(egl::Int, *mut *mut c_void, *mut egl::Int) -> egl::Boolean;
type QueryDeviceString = unsafe extern "system" fn(*mut c_void, egl::Int) -> *const std::ffi::c_char;

/// The process-wide EGL state: the library, the initialised display and the chosen config.
pub(crate) struct EglDisplay {
    egl: EglInstance,
    display: egl::Display,
    config: egl::Config,
    /// Which platform the display is on, for messages and the benchmark table.
    pub(crate) platform: String,
}

// SAFETY: EGL display and config handles are process-wide objects that EGL 1.5 lets any thread
// use; the library handle and its function pointers are immutable after loading. What is
// thread-bound (contexts) lives in `GlContext`, which is not `Send`.
unsafe impl Send for EglDisplay {}
// SAFETY: see the `Send` impl; the shared methods only call thread-safe EGL entry points.
unsafe impl Sync for EglDisplay {}

impl std::fmt::Debug for EglDisplay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EglDisplay").field("platform", &self.platform).finish()
    }
}

static DISPLAY: Mutex<Option<&'static EglDisplay>> = Mutex::new(None);

/// Checks `MUJOCO_GL`: unset or `egl` render through EGL; anything else is a clear error.
pub fn check_mujoco_gl() -> Result<(), RenderError> {
    match std::env::var("MUJOCO_GL") {
        Err(_) => Ok(()),
        Ok(v) if v.eq_ignore_ascii_case("egl") || v.is_empty() => Ok(()),
        Ok(v) => Err(RenderError::UnsupportedBackend(v)),
    }
}

/// The process's EGL display, made on first use. A failure is not cached, so a later call (after
/// the user fixed the environment) tries again.
pub(crate) fn display() -> Result<&'static EglDisplay, RenderError> {
    check_mujoco_gl()?;
    let mut slot = DISPLAY.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(d) = *slot {
        return Ok(d);
    }
    let d: &'static EglDisplay = Box::leak(Box::new(open_display()?));
    *slot = Some(d);
    Ok(d)
}

fn load_library() -> Result<EglInstance, RenderError> {
    let custom = std::env::var_os(LIBRARY_ENV);
    let names: Vec<std::ffi::OsString> = match &custom {
        Some(path) => vec![path.clone()],
        None => vec!["libEGL.so.1".into(), "libEGL.so".into()],
    };
    let mut last = String::new();
    for name in &names {
        // SAFETY: the named library is the system's EGL (or the user's explicit choice); loading
        // runs its initialisers, which is what any EGL client does.
        match unsafe { EglInstance::load_required_from_filename(name) } {
            Ok(lib) => return Ok(lib),
            Err(e) => last = format!("{}: {e}", name.to_string_lossy()),
        }
    }
    Err(RenderError::NoEgl(last))
}

fn open_display() -> Result<EglDisplay, RenderError> {
    let egl = load_library()?;
    let client_ext = egl.query_string(None, egl::EXTENSIONS).map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let device_id = match std::env::var("MUJOCO_EGL_DEVICE_ID") {
        Err(_) => None,
        Ok(v) => {
            Some(v.trim().parse::<usize>().map_err(|_| RenderError::BadDeviceId(v.clone(), "it must be a non-negative integer".into()))?)
        }
    };
    let mut tried = Vec::new();
    let mut found: Option<(egl::Display, String)> = None;
    if client_ext.contains("EGL_EXT_platform_device") && client_ext.contains("EGL_EXT_device_enumeration") {
        let devices = query_devices(&egl);
        let chosen: Vec<(usize, *mut c_void)> = match device_id {
            Some(i) if i < devices.len() => vec![(i, devices[i].0)],
            Some(i) => {
                return Err(RenderError::BadDeviceId(
                    i.to_string(),
                    match devices.len() {
                        0 => "EGL lists no devices".to_string(),
                        n => format!("it must be an integer between 0 and {} (inclusive)", n - 1),
                    },
                ));
            }
            // Without an explicit id, only hardware devices here; Mesa's software device is
            // reached through the surfaceless platform below.
            None => devices.iter().enumerate().filter(|(_, d)| !d.1).map(|(i, d)| (i, d.0)).collect(),
        };
        for (i, dev) in chosen {
            // SAFETY: `dev` is an EGLDeviceEXT returned by eglQueryDevicesEXT, the native
            // display type that EGL_PLATFORM_DEVICE_EXT takes.
            match unsafe { egl.get_platform_display(PLATFORM_DEVICE_EXT, dev, &[egl::ATTRIB_NONE]) } {
                Ok(d) if egl.initialize(d).is_ok() => {
                    found = Some((d, format!("EGL device {i}")));
                    break;
                }
                Ok(_) => tried.push(format!("EGL device {i}: eglInitialize failed")),
                Err(e) => tried.push(format!("EGL device {i}: {e}")),
            }
        }
    } else if device_id.is_some() {
        return Err(RenderError::BadDeviceId(
            device_id.map(|i| i.to_string()).unwrap_or_default(),
            "this EGL has no device enumeration (unset it to use Mesa's surfaceless platform)".into(),
        ));
    }
    if found.is_none() && client_ext.contains("EGL_MESA_platform_surfaceless") {
        // SAFETY: the surfaceless platform takes EGL_DEFAULT_DISPLAY (null) as native display.
        match unsafe { egl.get_platform_display(PLATFORM_SURFACELESS_MESA, std::ptr::null_mut(), &[egl::ATTRIB_NONE]) } {
            Ok(d) if egl.initialize(d).is_ok() => found = Some((d, "Mesa surfaceless".into())),
            Ok(_) => tried.push("surfaceless: eglInitialize failed".into()),
            Err(e) => tried.push(format!("surfaceless: {e}")),
        }
    }
    if found.is_none() {
        // SAFETY: EGL_DEFAULT_DISPLAY (null) is always a valid argument to eglGetDisplay.
        match unsafe { egl.get_display(egl::DEFAULT_DISPLAY) } {
            Some(d) if egl.initialize(d).is_ok() => found = Some((d, "EGL default display".into())),
            _ => tried.push("default display: unavailable".into()),
        }
    }
    let (display, platform) = found.ok_or_else(|| RenderError::NoDisplay(tried.join("; ")))?;
    let attribs = [
        egl::RED_SIZE,
        8,
        egl::GREEN_SIZE,
        8,
        egl::BLUE_SIZE,
        8,
        egl::ALPHA_SIZE,
        8,
        egl::DEPTH_SIZE,
        24,
        egl::STENCIL_SIZE,
        8,
        egl::COLOR_BUFFER_TYPE,
        egl::RGB_BUFFER,
        egl::SURFACE_TYPE,
        egl::PBUFFER_BIT,
        egl::RENDERABLE_TYPE,
        egl::OPENGL_BIT,
        egl::NONE,
    ];
    let config = egl
        .choose_first_config(display, &attribs)
        .map_err(|e| RenderError::Context(format!("eglChooseConfig: {e}")))?
        .ok_or_else(|| RenderError::Context(format!("no EGL config with RGBA8, depth 24, stencil 8, OpenGL on {platform}")))?;
    Ok(EglDisplay { egl, display, config, platform })
}

/// The EGL devices, each with whether it is Mesa's software device.
fn query_devices(egl: &EglInstance) -> Vec<(*mut c_void, bool)> {
    let (Some(qd), Some(qs)) = (egl.get_proc_address("eglQueryDevicesEXT"), egl.get_proc_address("eglQueryDeviceStringEXT")) else {
        return Vec::new();
    };
    // SAFETY: eglGetProcAddress returned these entry points for the names whose signatures
    // (EGL_EXT_device_enumeration / EGL_EXT_device_query) the aliases spell out.
    let (qd, qs): (QueryDevices, QueryDeviceString) = unsafe {
        (std::mem::transmute::<extern "system" fn(), QueryDevices>(qd), std::mem::transmute::<extern "system" fn(), QueryDeviceString>(qs))
    };
    let mut devices = vec![std::ptr::null_mut::<c_void>(); 16];
    let mut n: egl::Int = 0;
    // SAFETY: `devices` has room for the 16 entries announced; `n` receives the count.
    let ok = unsafe { qd(16, devices.as_mut_ptr(), &mut n) };
    if ok != egl::TRUE {
        return Vec::new();
    }
    devices.truncate(usize::try_from(n).unwrap_or(0).min(16));
    devices
        .into_iter()
        .map(|d| {
            // SAFETY: `d` is a device handle from eglQueryDevicesEXT; the returned string is
            // static and NUL-terminated, or null.
            let ext = unsafe { qs(d, DEVICE_EXTENSIONS) };
            let software = !ext.is_null()
                // SAFETY: non-null, NUL-terminated string owned by EGL.
                && unsafe { std::ffi::CStr::from_ptr(ext) }.to_string_lossy().contains("EGL_MESA_device_software");
            (d, software)
        })
        .collect()
}

/// A GL context current on the thread that made it. Not `Send`: it stays on its thread.
pub(crate) struct GlContext {
    display: &'static EglDisplay,
    context: egl::Context,
    _thread_bound: PhantomData<*const ()>,
}

impl std::fmt::Debug for GlContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GlContext").field("platform", &self.display.platform).finish()
    }
}

impl GlContext {
    /// Makes a new OpenGL (compatibility profile) context and makes it current on this thread.
    pub(crate) fn new() -> Result<Self, RenderError> {
        let display = display()?;
        let egl = &display.egl;
        egl.bind_api(egl::OPENGL_API).map_err(|e| RenderError::Context(format!("eglBindAPI(OpenGL): {e}")))?;
        let context = egl
            .create_context(display.display, display.config, None, &[egl::NONE])
            .map_err(|e| RenderError::Context(format!("eglCreateContext: {e}")))?;
        let gl = Self { display, context, _thread_bound: PhantomData };
        gl.make_current()?;
        Ok(gl)
    }

    /// Makes this context current on this thread if it is not (another library may have changed
    /// it), and verifies that it is: MuJoCo ends the process on GL calls without a context.
    pub(crate) fn make_current(&self) -> Result<(), RenderError> {
        let egl = &self.display.egl;
        if egl.get_current_context().map(|c| c.as_ptr()) == Some(self.context.as_ptr()) {
            return Ok(());
        }
        egl.make_current(self.display.display, None, None, Some(self.context))
            .map_err(|e| RenderError::Context(format!("eglMakeCurrent: {e}")))?;
        if egl.get_current_context().map(|c| c.as_ptr()) != Some(self.context.as_ptr()) {
            return Err(RenderError::Context("eglMakeCurrent returned but the context is not current".into()));
        }
        Ok(())
    }

    /// The platform of the display, for messages.
    pub(crate) fn platform(&self) -> &str {
        &self.display.platform
    }
}

impl Drop for GlContext {
    fn drop(&mut self) {
        let egl = &self.display.egl;
        if egl.get_current_context().map(|c| c.as_ptr()) == Some(self.context.as_ptr()) {
            let _ = egl.make_current(self.display.display, None, None, None);
        }
        let _ = egl.destroy_context(self.display.display, self.context);
        // Never eglTerminate: the display is shared by the whole process.
    }
}
