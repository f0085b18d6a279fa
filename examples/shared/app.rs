//! The demo's window, input and drawing on winit 0.30 + wgpu, shared by the desktop demo
//! and the Android app: only the entry point differs (how the event loop is built).

use std::path::PathBuf;
use std::sync::Arc;
// `std::time::Instant::now` traps on the web; `web_time` reads `performance.now()` there.
#[cfg(not(target_arch = "wasm32"))]
use std::time::Instant;
#[cfg(target_arch = "wasm32")]
use web_time::Instant;

use sph2d::glam::Vec2;
use sph2d::render::{
    self, Camera2d, ColorMode, FluidRenderer, RenderConfig, ShapeRenderer, TextOverlay,
};
use winit::application::ApplicationHandler;
use winit::dpi::{LogicalSize, PhysicalPosition};
use winit::event::{ElementState, MouseButton, TouchPhase, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::input::{self, Budget, ButtonAction, Gesture, Lifecycle, Phase, Touches};
use super::scene::{Action, BodyShape, Scene};

/// Background (linear RGB).
const BACKGROUND: [f64; 4] = [0.02, 0.025, 0.035, 1.0];
/// Gravity tilt per arrow-key press, radians.
const TILT_STEP: f32 = 0.087;
/// Fixed frame time used when capturing (`--frames`), so captures are reproducible.
const CAPTURE_DT: f32 = 1.0 / 60.0;

/// Reads the accelerometer: `([x, y, z] in m/s², display quarter turns)`, or `None` when
/// there is no new reading. The Android app provides one; the desktop has none.
pub type Accelerometer = Box<dyn FnMut() -> Option<([f32; 3], u32)>>;

/// Pixels per glyph cell of the overlay and the buttons, at a display scale factor of 1
/// (multiplied by the window's scale factor: about 3 on a phone).
const UI_SCALE: f32 = 2.0;

/// Called after every frame with the demo's [`Status`].
pub type FrameHook = Box<dyn FnMut(&Status)>;

/// How the demo runs.
#[derive(Default)]
pub struct Options {
    /// Particles in the initial column.
    pub particles: usize,
    /// Stop after this many frames (with a fixed 1/60 s frame time).
    pub frames: Option<u32>,
    /// Save the last frame here as PNG (needs `frames`).
    pub screenshot: Option<PathBuf>,
    /// Start at this scene preset (an index into `Preset::ALL`, wrapping).
    pub scene: usize,
    /// The accelerometer, if the platform has one.
    pub accelerometer: Option<Accelerometer>,
    /// Adapt the particle budget to the measured step time (see [`Budget`]).
    pub adaptive_budget: bool,
    /// Step every frame by a fixed 1/60 s, as captures do, but keep running: the web page's
    /// test mode, whose state hash after N frames must equal the native one.
    pub fixed_dt: bool,
    /// Called after every frame with what the page or a test reports.
    pub on_frame: Option<FrameHook>,
    /// Which graphics backends to try: `None` for the platform's choice; on the web
    /// `Some(Backends::BROWSER_WEBGPU)` or `Some(Backends::GL)` (WebGL2) forces one.
    pub backends: Option<wgpu::Backends>,
}

/// What the demo reports after each frame (the web page shows and exports it).
#[derive(Debug, Clone, Default)]
#[allow(dead_code)] // The desktop and Android builds read none of it.
pub struct Status {
    /// Frames stepped so far.
    pub frames: u32,
    /// The liquid's state hash after them ([`sph2d::Particles::state_hash`]).
    pub hash: u64,
    /// Particles in the liquid.
    pub particles: usize,
    /// Frames per second (smoothed).
    pub fps: f32,
    /// Wall-clock time of the last step (bodies, liquid, coupling). Unit: ms.
    pub step_ms: f64,
    /// The adapter and its backend, once the graphics are up.
    pub adapter: String,
    /// The backend alone (`"BrowserWebGpu"`, `"Gl"`, `"Vulkan"`, …).
    pub backend: String,
}

/// The graphics, once created (asynchronously on the web).
#[cfg(target_arch = "wasm32")]
type PendingGfx = std::rc::Rc<std::cell::RefCell<Option<Result<Gfx, String>>>>;

struct Gfx {
    /// The format the renderers draw in: the surface's, or its sRGB view.
    view_format: wgpu::TextureFormat,
    backend: wgpu::Backend,
    instance: wgpu::Instance,
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    renderer: FluidRenderer,
    shapes: ShapeRenderer,
    overlay: TextOverlay,
    adapter_name: String,
}

/// Colour of a body: light wood to dark stone by density, red for the paddle.
fn body_color(density: f32, kinematic: bool) -> [f32; 4] {
    if kinematic {
        return [0.75, 0.2, 0.15, 1.0];
    }
    let t = (density / 2500.0).clamp(0.0, 1.0);
    let wood = [0.62, 0.42, 0.2];
    let stone = [0.3, 0.3, 0.32];
    [
        wood[0] + (stone[0] - wood[0]) * t,
        wood[1] + (stone[1] - wood[1]) * t,
        wood[2] + (stone[2] - wood[2]) * t,
        1.0,
    ]
}

/// The demo application: a [`Scene`] in a window.
pub struct App {
    options: Options,
    scene: Scene,
    gfx: Option<Gfx>,
    cursor: Option<Vec2>,
    pouring: bool,
    pushing: bool,
    touches: Touches,
    lifecycle: Lifecycle,
    /// Whether the accelerometer tilts gravity.
    tilt: bool,
    budget: Budget,
    floor: usize,
    frames: u32,
    last_frame: Option<Instant>,
    frame_time: f32,
    /// Per-particle colours of presets that colour particles themselves.
    colors: Vec<[u8; 4]>,
    /// The graphics being created on the web (adapters and devices come from promises).
    #[cfg(target_arch = "wasm32")]
    pending: Option<(Arc<Window>, PendingGfx)>,
    /// Set when the app stops with an error (or a blank capture).
    pub error: Option<String>,
}

fn render_config(scene: &Scene, per_particle: bool) -> RenderConfig {
    RenderConfig {
        radius: scene.render_radius(),
        clear: Some(BACKGROUND),
        color_mode: if per_particle {
            ColorMode::PerParticle
        } else if scene.color_by_speed {
            ColorMode::Speed {
                slow: [0.02, 0.12, 0.45, 1.0],
                fast: [0.55, 0.8, 1.0, 1.0],
                max_speed: 3.0,
            }
        } else {
            ColorMode::Fill
        },
        ..RenderConfig::default()
    }
}

impl App {
    /// A demo with the given options.
    pub fn new(options: Options) -> Result<Self, sph2d::Error> {
        let mut scene = Scene::new(options.particles)?;
        for _ in 0..options.scene % super::scene::Preset::ALL.len() {
            scene.apply(Action::NextScene)?;
        }
        Ok(Self {
            options,
            scene,
            gfx: None,
            cursor: None,
            pouring: false,
            pushing: false,
            touches: Touches::default(),
            lifecycle: Lifecycle::default(),
            tilt: true,
            budget: Budget::new(60.0, 0.5),
            floor: 0,
            frames: 0,
            last_frame: None,
            frame_time: 1.0 / 60.0,
            colors: Vec::new(),
            #[cfg(target_arch = "wasm32")]
            pending: None,
            error: None,
        })
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, message: String) {
        eprintln!("{message}");
        // The web page shows errors on the page (its logger).
        log::error!("{message}");
        self.error = Some(message);
        event_loop.exit();
    }

    fn init_gfx(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let attributes = Window::default_attributes()
            .with_title("sph2d — dam break")
            .with_inner_size(LogicalSize::new(960.0, 640.0));
        // On the web the window is a canvas, added to the page's `#sph2d` element (or the
        // body).
        #[cfg(target_arch = "wasm32")]
        let attributes = {
            use winit::platform::web::WindowAttributesExtWebSys;
            attributes.with_append(true)
        };
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| e.to_string())?,
        );
        let config = render_config(&self.scene, false);
        #[cfg(not(target_arch = "wasm32"))]
        {
            let mut desc = wgpu::InstanceDescriptor::new_with_display_handle(Box::new(
                event_loop.owned_display_handle(),
            ))
            .with_env();
            if let Some(b) = self.options.backends {
                desc.backends = b;
            }
            let instance = wgpu::Instance::new(desc);
            let gfx = pollster::block_on(Gfx::create(instance, window, config))?;
            self.install(gfx);
        }
        #[cfg(target_arch = "wasm32")]
        {
            let slot = PendingGfx::default();
            let (out, win) = (slot.clone(), window.clone());
            let backends = self.options.backends;
            wasm_bindgen_futures::spawn_local(async move {
                let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
                desc.backends =
                    backends.unwrap_or(wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL);
                // WebGPU where the browser has an adapter for it, WebGL2 otherwise.
                let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
                let result = Gfx::create(instance, win, config).await;
                *out.borrow_mut() = Some(result);
            });
            self.pending = Some((window, slot));
        }
        Ok(())
    }

    fn install(&mut self, mut gfx: Gfx) {
        // On the web the canvas gets its size after the window is made, and that resize
        // may come while the graphics are still being created: take the size now.
        let size = gfx.window.inner_size();
        if size.width > 0
            && size.height > 0
            && (size.width, size.height) != (gfx.config.width, gfx.config.height)
        {
            gfx.config.width = size.width;
            gfx.config.height = size.height;
            gfx.renderer.resize(size.width, size.height);
            gfx.surface.configure(&gfx.device, &gfx.config);
        }
        log(&format!(
            "sph2d demo on {}, {} particles",
            gfx.adapter_name,
            self.scene.world.particles().len()
        ));
        self.gfx = Some(gfx);
    }

    /// Steps `frames` frames of 1/60 s with no window and no input, as the web page's test
    /// mode ([`Options::fixed_dt`]) does when nobody touches it: the state it must reach.
    #[allow(dead_code)] // Only the web demo's native hash tool calls it.
    pub fn run_headless(&mut self, frames: u32) -> Result<Status, sph2d::Error> {
        for _ in 0..frames {
            self.scene.update(CAPTURE_DT)?;
            self.frames += 1;
        }
        Ok(self.status())
    }

    /// The demo's status after the last frame.
    pub fn status(&self) -> Status {
        Status {
            frames: self.frames,
            hash: self.scene.world.particles().state_hash(),
            particles: self.scene.world.particles().len(),
            fps: 1.0 / self.frame_time.max(1e-6),
            step_ms: self.scene.last_step.as_secs_f64() * 1e3,
            adapter: self
                .gfx
                .as_ref()
                .map_or(String::new(), |g| g.adapter_name.clone()),
            backend: self
                .gfx
                .as_ref()
                .map_or(String::new(), |g| format!("{:?}", g.backend)),
        }
    }

    fn camera(&self, size: (u32, u32)) -> Camera2d {
        let (min, max) = self.scene.bounds();
        let aspect = size.0.max(1) as f32 / size.1.max(1) as f32;
        Camera2d::fit(min, max, aspect, 0.02).expect("the tank is a valid box")
    }

    fn cursor_world(&self) -> Option<Vec2> {
        let gfx = self.gfx.as_ref()?;
        let size = (gfx.config.width, gfx.config.height);
        let px = self.cursor?;
        Some(
            self.camera(size)
                .screen_to_world(px, Vec2::new(size.0 as f32, size.1 as f32)),
        )
    }

    fn act(&mut self, event_loop: &ActiveEventLoop, action: Action) {
        if let Err(e) = self.scene.apply(action) {
            self.fail(event_loop, format!("{action:?}: {e}"));
        }
    }

    fn pixel_to_world(&self, px: Vec2) -> Option<Vec2> {
        let gfx = self.gfx.as_ref()?;
        let size = (gfx.config.width, gfx.config.height);
        Some(
            self.camera(size)
                .screen_to_world(px, Vec2::new(size.0 as f32, size.1 as f32)),
        )
    }

    /// Pixels per glyph cell on this display.
    fn ui_scale(&self) -> f32 {
        let factor = self.gfx.as_ref().map_or(1.0, |g| g.window.scale_factor());
        UI_SCALE * factor.clamp(0.5, 8.0) as f32
    }

    fn buttons(&self) -> [input::Button; 3] {
        let size = self.gfx.as_ref().map_or(Vec2::ONE, |g| {
            Vec2::new(g.config.width as f32, g.config.height as f32)
        });
        input::buttons(size, self.ui_scale())
    }

    /// Runs a button's action; `true` if `at` (pixels) was on a button.
    fn press(&mut self, event_loop: &ActiveEventLoop, at: Vec2) -> bool {
        let Some(b) = input::hit(&self.buttons(), at) else {
            return false;
        };
        match b.scene_action() {
            Some(action) => self.act(event_loop, action),
            None => {
                debug_assert_eq!(b, ButtonAction::ToggleTilt);
                self.tilt = !self.tilt;
                if !self.tilt {
                    self.act(event_loop, Action::SetGravityDirection(Vec2::NEG_Y));
                }
            }
        }
        true
    }

    fn frame(&mut self, event_loop: &ActiveEventLoop) {
        if !self.lifecycle.running() {
            return;
        }
        let now = Instant::now();
        let capture = self.options.frames.is_some() || self.options.fixed_dt;
        let dt = match (capture, self.last_frame) {
            (true, _) | (false, None) => CAPTURE_DT,
            (false, Some(t)) => self.lifecycle.frame_dt((now - t).as_secs_f32(), CAPTURE_DT),
        };
        // The FPS shown is the wall clock's, also when the step's time is fixed.
        let wall = self.last_frame.map_or(dt, |t| (now - t).as_secs_f32());
        self.last_frame = Some(now);
        self.frame_time += 0.05 * (wall - self.frame_time);
        if let Some(at) = self.cursor_world() {
            if self.pouring {
                self.act(event_loop, Action::Pour(at));
            }
            if self.pushing {
                self.act(event_loop, Action::Push(at));
            }
        }
        // Touch: one finger pours, two push.
        match self.touches.gesture() {
            Gesture::None => {}
            Gesture::Pour(px) => {
                if let Some(at) = self.pixel_to_world(px) {
                    self.act(event_loop, Action::Pour(at));
                }
            }
            Gesture::Push(px) => {
                if let Some(at) = self.pixel_to_world(px) {
                    self.act(event_loop, Action::Push(at));
                }
            }
        }
        if self.tilt {
            let reading = self.options.accelerometer.as_mut().and_then(|read| read());
            if let Some(g) =
                reading.and_then(|(r, turns)| input::gravity_from_accelerometer(r, turns))
            {
                self.act(event_loop, Action::SetGravityDirection(g));
            }
        }
        if let Err(e) = self.scene.update(dt) {
            return self.fail(event_loop, format!("step failed: {e}"));
        }
        if self.options.adaptive_budget {
            let n = self.scene.world.particles().len();
            if self.floor == 0 {
                self.floor = n;
            }
            let step = self.scene.last_step.as_secs_f32();
            self.scene.max_particles =
                self.budget
                    .update(step, n, self.scene.max_particles, self.floor);
        }
        self.frames += 1;
        let last = self.options.frames.is_some_and(|n| self.frames >= n);
        if let Err(e) = self.draw(last) {
            return self.fail(event_loop, e);
        }
        if self.options.on_frame.is_some() {
            let status = self.status();
            if let Some(report) = self.options.on_frame.as_mut() {
                report(&status);
            }
        }
        if last {
            event_loop.exit();
        }
    }

    fn overlay_lines(&self) -> [String; 4] {
        let fps = 1.0 / self.frame_time.max(1e-6);
        let step_ms = self.scene.last_step.as_secs_f64() * 1e3;
        let p = self.scene.world.params();
        [
            format!(
                "{}  FPS {fps:.0}  STEP {step_ms:.2} MS  PARTICLES {}  BODIES {}  SUBSTEPS {}  {:?}{}",
                self.scene.preset.name(),
                self.scene.world.particles().len(),
                self.scene.body_count(),
                p.substeps,
                p.relaxation,
                if self.scene.paused { "  PAUSED" } else { "" }
            ),
            "LMB/TOUCH POUR  RMB PUSH  B/MMB DROP BODY  R RESET  ARROWS TILT  SPACE PAUSE"
                .to_string(),
            "S NEXT SCENE  1 COLOUR BY SPEED  2 SOLVER  3 FAST/BALANCED  4 PADDLE  5 TWO-WAY"
                .to_string(),
            format!(
                "COUPLING: {} BODIES NEAR LIQUID, {} CONTACTS{}",
                self.scene.coupling.report().colliders,
                self.scene.coupling.report().contacts,
                if self.scene.coupling.params().two_way {
                    ""
                } else {
                    "  (ONE-WAY)"
                }
            ),
        ]
    }

    /// Draws one frame; with `capture`, also into an offscreen texture saved as the
    /// screenshot.
    fn draw(&mut self, capture: bool) -> Result<(), String> {
        let lines = self.overlay_lines();
        let per_particle = self.scene.particle_colors(&mut self.colors);
        let config_wanted = render_config(&self.scene, per_particle);
        let size = match &self.gfx {
            Some(g) => (g.config.width, g.config.height),
            None => return Ok(()),
        };
        let camera = self.camera(size);
        let Some(gfx) = self.gfx.as_mut() else {
            return Ok(());
        };
        if size.0 == 0 || size.1 == 0 {
            return Ok(()); // minimised
        }
        if gfx.renderer.config() != &config_wanted {
            gfx.renderer
                .set_config(config_wanted)
                .map_err(|e| e.to_string())?;
        }
        let particles = self.scene.world.particles();
        if per_particle {
            gfx.renderer
                .prepare_colored(&gfx.queue, particles.positions(), &self.colors, &camera)
                .map_err(|e| e.to_string())?;
        } else {
            gfx.renderer
                .prepare(&gfx.queue, particles, &camera)
                .map_err(|e| e.to_string())?;
        }
        gfx.shapes.clear();
        for body in self.scene.drawn_bodies() {
            let color = body_color(body.density, body.kinematic);
            match &body.shape {
                BodyShape::Polygon(points) => gfx.shapes.polygon(points, color),
                BodyShape::Circle(c, r) => gfx.shapes.circle(*c, *r, color),
            }
        }
        // The touch buttons: a panel each, its label on top.
        let ui = UI_SCALE * gfx.window.scale_factor().clamp(0.5, 8.0) as f32;
        let buttons = input::buttons(Vec2::new(size.0 as f32, size.1 as f32), ui);
        let screen = Vec2::new(size.0 as f32, size.1 as f32);
        for b in &buttons {
            let corners = [
                Vec2::new(b.min.x, b.min.y),
                Vec2::new(b.max.x, b.min.y),
                Vec2::new(b.max.x, b.max.y),
                Vec2::new(b.min.x, b.max.y),
            ]
            .map(|p| camera.screen_to_world(p, screen));
            let lit = b.action == ButtonAction::ToggleTilt && self.tilt;
            let shade = if lit { 0.35 } else { 0.18 };
            gfx.shapes
                .polygon(&corners, [shade, shade, shade + 0.05, 0.85]);
        }
        gfx.shapes
            .prepare(&gfx.queue, &camera)
            .map_err(|e| e.to_string())?;
        let line_refs: Vec<&str> = lines.iter().map(String::as_str).collect();
        let labels: Vec<[&str; 1]> = buttons.iter().map(|b| [b.label]).collect();
        let mut blocks: Vec<([f32; 2], &[&str])> = vec![([8.0, 8.0], &line_refs[..])];
        for (b, label) in buttons.iter().zip(&labels) {
            blocks.push(([b.min.x + 4.0 * ui, b.min.y + 3.5 * ui], &label[..]));
        }
        gfx.overlay
            .set_blocks(&gfx.queue, &blocks, ui, [0.9, 0.9, 0.9, 1.0], size)
            .map_err(|e| e.to_string())?;
        let mut reconfigure = false;
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => {
                // Draw this one; reconfigure once it is presented (configuring while a
                // surface texture is alive is not allowed).
                reconfigure = true;
                Some(t)
            }
            wgpu::CurrentSurfaceTexture::Outdated => {
                gfx.surface.configure(&gfx.device, &gfx.config);
                None
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                gfx.surface = gfx
                    .instance
                    .create_surface(gfx.window.clone())
                    .map_err(|e| format!("cannot recreate the lost surface: {e}"))?;
                gfx.surface.configure(&gfx.device, &gfx.config);
                None
            }
            // Timeout, occluded, validation: skip this frame.
            _ => None,
        };
        let mut encoder = gfx.device.create_command_encoder(&Default::default());
        if let Some(frame) = &frame {
            let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
                format: Some(gfx.view_format),
                ..Default::default()
            });
            gfx.renderer.render(&mut encoder, &view);
            gfx.shapes.render(&mut encoder, &view);
            gfx.overlay.render(&mut encoder, &view);
        }
        let shot = if capture && self.options.screenshot.is_some() {
            let texture = render::create_target(
                &gfx.device,
                "screenshot",
                size,
                gfx.view_format,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let view = texture.create_view(&Default::default());
            gfx.renderer.render(&mut encoder, &view);
            gfx.shapes.render(&mut encoder, &view);
            gfx.overlay.render(&mut encoder, &view);
            Some(texture)
        } else {
            None
        };
        gfx.queue.submit([encoder.finish()]);
        if let Some(frame) = frame {
            gfx.window.pre_present_notify();
            gfx.queue.present(frame);
        }
        if reconfigure {
            gfx.surface.configure(&gfx.device, &gfx.config);
        }
        if let (Some(texture), Some(path)) = (shot, self.options.screenshot.clone()) {
            let mut rgba = render::read_texture_rgba8(&gfx.device, &gfx.queue, &texture)
                .map_err(|e| e.to_string())?;
            if matches!(
                gfx.view_format,
                wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
            ) {
                for px in rgba.chunks_mut(4) {
                    px.swap(0, 2);
                }
            }
            save_png(&path, size, &rgba)?;
            let liquid = liquid_fraction(&rgba);
            log(&format!(
                "saved {} ({}×{}, {:.1}% liquid, on {})",
                path.display(),
                size.0,
                size.1,
                100.0 * liquid,
                gfx.adapter_name
            ));
            if liquid < 0.01 {
                return Err(format!(
                    "the screenshot is blank ({:.3}% liquid pixels)",
                    100.0 * liquid
                ));
            }
        }
        Ok(())
    }
}

/// An adapter for `surface` that the renderer supports, and a device on it with the
/// limits Android's GLES 3 and the web's WebGL2 give, so every platform runs the same
/// path. `label` names the device; `what` says in the adapter error what it was for.
pub async fn adapter_and_device(
    instance: &wgpu::Instance,
    surface: &wgpu::Surface<'_>,
    label: &str,
    what: &str,
) -> Result<(wgpu::Adapter, wgpu::Device, wgpu::Queue), String> {
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            compatible_surface: Some(surface),
            ..Default::default()
        })
        .await
        .map_err(|e| format!("no GPU adapter {what}: {e}"))?;
    FluidRenderer::check_support(&adapter).map_err(|e| e.to_string())?;
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some(label),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_webgl2_defaults()
                .using_resolution(adapter.limits()),
            ..Default::default()
        })
        .await
        .map_err(|e| format!("no device: {e}"))?;
    Ok((adapter, device, queue))
}

impl Gfx {
    /// Adapter, device, surface configuration and renderers for `window`.
    async fn create(
        instance: wgpu::Instance,
        window: Arc<Window>,
        render: RenderConfig,
    ) -> Result<Self, String> {
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| format!("cannot create a surface: {e}"))?;
        let (adapter, device, queue) =
            adapter_and_device(&instance, &surface, "sph2d demo", "for this window").await?;
        let info = adapter.get_info();
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the surface is not supported by the adapter")?;
        // Prefer an sRGB format so the linear colours are encoded correctly.
        let caps = surface.get_capabilities(&adapter);
        if let Some(&f) = caps.formats.iter().find(|f| f.is_srgb()) {
            config.format = f;
        }
        // A WebGPU canvas offers only linear formats (`bgra8unorm`): draw through an sRGB
        // view of it, so the page shows the colours the desktop and WebGL2 show.
        let view_format = config.format.add_srgb_suffix();
        if view_format != config.format {
            config.view_formats.push(view_format);
        }
        config.usage |= wgpu::TextureUsages::RENDER_ATTACHMENT;
        surface.configure(&device, &config);
        let mut renderer =
            FluidRenderer::new(&device, &queue, view_format, render).map_err(|e| e.to_string())?;
        renderer.resize(config.width, config.height);
        let overlay = TextOverlay::new(&device, view_format);
        let shapes = ShapeRenderer::new(&device, view_format);
        Ok(Self {
            view_format,
            backend: info.backend,
            instance,
            window,
            surface,
            device,
            queue,
            config,
            renderer,
            shapes,
            overlay,
            adapter_name: if info.name.is_empty() {
                format!("{:?}", info.backend)
            } else {
                format!("{} ({:?})", info.name, info.backend)
            },
        })
    }
}

/// Fraction of pixels far from the background colour (the most common colour): the liquid,
/// the bodies and the text.
fn liquid_fraction(rgba: &[u8]) -> f64 {
    let mut counts = std::collections::HashMap::new();
    for p in rgba.chunks(4) {
        *counts
            .entry([p[0] / 8, p[1] / 8, p[2] / 8])
            .or_insert(0usize) += 1;
    }
    let Some((bg, _)) = counts.into_iter().max_by_key(|&(_, n)| n) else {
        return 0.0;
    };
    let far = rgba
        .chunks(4)
        .filter(|p| (0..3).any(|c| (p[c] / 8).abs_diff(bg[c]) > 4))
        .count();
    far as f64 / (rgba.len() / 4).max(1) as f64
}

fn save_png(path: &std::path::Path, size: (u32, u32), rgba: &[u8]) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    }
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .and_then(|mut w| w.write_image_data(rgba))
        .map_err(|e| e.to_string())
}

/// To stderr on the desktop, to logcat on Android (through the `log` crate).
fn log(message: &str) {
    eprintln!("{message}");
    log::info!("{message}");
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        event_loop.set_control_flow(ControlFlow::Poll);
        self.lifecycle.resume();
        if self.gfx.is_none() {
            if let Err(e) = self.init_gfx(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    fn suspended(&mut self, _event_loop: &ActiveEventLoop) {
        // Android destroys the native window on suspend; a new one comes with `resumed`.
        // The scene stays, and is not stepped meanwhile.
        self.lifecycle.suspend();
        self.touches.clear();
        self.gfx = None;
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(gfx) = self.gfx.as_mut() {
                    gfx.config.width = size.width;
                    gfx.config.height = size.height;
                    gfx.renderer.resize(size.width, size.height);
                    if size.width > 0 && size.height > 0 {
                        gfx.surface.configure(&gfx.device, &gfx.config);
                    }
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.cursor = Some(Vec2::new(position.x as f32, position.y as f32));
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left
                        if down
                            && self
                                .cursor
                                .is_some_and(|c| input::hit(&self.buttons(), c).is_some()) =>
                    {
                        let at = self.cursor.unwrap_or_default();
                        self.press(event_loop, at);
                    }
                    MouseButton::Left => self.pouring = down,
                    MouseButton::Right => self.pushing = down,
                    MouseButton::Middle if down => {
                        if let Some(at) = self.cursor_world() {
                            self.act(event_loop, Action::DropBody(at));
                        }
                    }
                    _ => {}
                }
            }
            WindowEvent::Touch(touch) => {
                let PhysicalPosition { x, y } = touch.location;
                let at = Vec2::new(x as f32, y as f32);
                let phase = match touch.phase {
                    TouchPhase::Started => Phase::Started,
                    TouchPhase::Moved => Phase::Moved,
                    TouchPhase::Ended => Phase::Ended,
                    TouchPhase::Cancelled => Phase::Cancelled,
                };
                // A finger that lands on a button presses it and does not pour, even when it
                // moves afterwards.
                if phase == Phase::Started && self.press(event_loop, at) {
                    self.touches.ignore(touch.id);
                    return;
                }
                self.touches.update(touch.id, phase, at);
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let action = match event.logical_key.as_ref() {
                    Key::Named(NamedKey::ArrowLeft) => Some(Action::Tilt(-TILT_STEP)),
                    Key::Named(NamedKey::ArrowRight) => Some(Action::Tilt(TILT_STEP)),
                    Key::Named(NamedKey::ArrowUp) | Key::Named(NamedKey::ArrowDown) => {
                        Some(Action::SetGravityDirection(Vec2::NEG_Y))
                    }
                    Key::Named(NamedKey::Space) => Some(Action::TogglePause),
                    Key::Named(NamedKey::Escape) => {
                        event_loop.exit();
                        None
                    }
                    Key::Character("r") | Key::Character("R") => Some(Action::Reset),
                    Key::Character("s") | Key::Character("S") => Some(Action::NextScene),
                    Key::Character("b") | Key::Character("B") => {
                        let at = self.cursor_world().unwrap_or(Vec2::new(1.5, 1.8));
                        Some(Action::DropBody(at))
                    }
                    Key::Character(c) => c.parse::<u8>().ok().map(Action::Toggle),
                    _ => None,
                };
                if let Some(action) = action {
                    self.act(event_loop, action);
                }
            }
            WindowEvent::RedrawRequested => self.frame(event_loop),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        #[cfg(target_arch = "wasm32")]
        if let Some((window, slot)) = self.pending.take() {
            let ready = slot.borrow_mut().take();
            match ready {
                Some(Ok(gfx)) => self.install(gfx),
                Some(Err(e)) => return self.fail(event_loop, e),
                None => {
                    window.request_redraw();
                    self.pending = Some((window, slot));
                }
            }
        }
        let _ = event_loop;
        if let Some(gfx) = &self.gfx {
            gfx.window.request_redraw();
        }
    }
}
