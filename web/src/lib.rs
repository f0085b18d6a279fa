//! The sph2d demo in a web page: the desktop demo's scene, input and rendering
//! (`examples/shared`), on WebGPU where the browser has it and WebGL2 otherwise.
//!
//! `bash web/build` builds it into `target/web/` (this crate as WebAssembly with SIMD128,
//! wasm-bindgen's JS glue, `index.html`); serve that folder with any static file server.
//! The page takes its options from the query string:
//!
//! | parameter | meaning |
//! |---|---|
//! | `backend=webgpu` / `backend=webgl2` | force a backend (default: WebGPU if an adapter is available, else WebGL2) |
//! | `particles=N` | particles in the initial column (default 3000) |
//! | `scene=K` | start at scene preset K |
//! | `fixed=1` | step exactly 1/60 s per frame (the test mode: reproducible) |
//! | `hash_at=N` | record the state hash after frame N (with `fixed=1`) |
//! | `golden=1` | start no demo: `window.sph2dGolden(backend)` renders the renderer's golden scene |
//!
//! `window.sph2dStatus()` returns the page's status as JSON: frames, state hash, the hash
//! recorded at `hash_at`, particles, FPS, step time, backend, adapter, and the error if the
//! demo stopped. `window.sph2dGolden("webgl2" | "webgpu")` (with `golden=1`) draws the
//! renderer's golden scene (`examples/shared/golden.rs`) offscreen at 128×128 and resolves
//! to its RGBA pixels, for comparison with `tests/golden/dam_break.png`. `web/test.mjs`
//! drives the page in headless Chromium through both.

#[cfg(target_arch = "wasm32")]
#[path = "../../examples/shared/mod.rs"]
mod shared;

#[cfg(target_arch = "wasm32")]
mod defaults;

#[cfg(target_arch = "wasm32")]
#[allow(dead_code)] // Its tolerances are for the comparison, which web/test.mjs does.
#[path = "../../examples/shared/golden.rs"]
mod golden;

#[cfg(target_arch = "wasm32")]
mod page {
    use std::cell::{Cell, RefCell};
    use std::fmt::Write as _;
    use std::rc::Rc;

    use wasm_bindgen::prelude::*;
    use winit::event_loop::EventLoop;
    use winit::platform::web::EventLoopExtWebSys;

    use crate::shared::app::{App, Options, Status};

    /// What `sph2dStatus()` reports.
    #[derive(Default)]
    struct PageStatus {
        status: Status,
        hash_at: Option<u64>,
        error: Option<String>,
    }

    thread_local! {
        static STATUS: RefCell<PageStatus> = RefCell::new(PageStatus::default());
    }

    /// Shows `message` on the page (the `#message` element) and keeps it for the status.
    /// An error before the graphics came up says what the page needs.
    fn show_error(message: &str) {
        // `try_borrow`: this also runs in the panic hook, which may fire while the status
        // is borrowed.
        let no_graphics =
            STATUS.with(|s| s.try_borrow().is_ok_and(|s| s.status.backend.is_empty()));
        let message = if no_graphics {
            format!(
                "The sph2d demo needs WebGPU or WebGL2, and this browser gave it neither \
                 (is hardware acceleration off?). Details: {message}"
            )
        } else {
            message.to_string()
        };
        let message = message.as_str();
        STATUS.with(|s| {
            if let Ok(mut s) = s.try_borrow_mut() {
                s.error = Some(message.to_string());
            }
        });
        let element = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id("message"));
        if let Some(e) = element {
            e.set_text_content(Some(message));
            let _ = e.set_attribute("class", "error");
        }
    }

    /// `log` to the browser console; errors also go on the page.
    struct ConsoleLog;

    impl log::Log for ConsoleLog {
        fn enabled(&self, metadata: &log::Metadata) -> bool {
            // wgpu's and naga's own info logs are noise in the console.
            metadata.level() <= log::Level::Warn || metadata.target().starts_with("sph2d")
        }

        fn log(&self, record: &log::Record) {
            if !self.enabled(record.metadata()) {
                return;
            }
            let text = format!("{}: {}", record.target(), record.args());
            match record.level() {
                log::Level::Error => {
                    web_sys::console::error_1(&text.as_str().into());
                    show_error(&record.args().to_string());
                }
                log::Level::Warn => web_sys::console::warn_1(&text.as_str().into()),
                _ => web_sys::console::log_1(&text.as_str().into()),
            }
        }

        fn flush(&self) {}
    }

    static LOGGER: ConsoleLog = ConsoleLog;

    /// The page's status as JSON (see the crate docs).
    #[wasm_bindgen(js_name = sph2dStatus)]
    pub fn status() -> String {
        STATUS.with(|s| {
            let s = s.borrow();
            let st = &s.status;
            let quote = |v: &str| format!("{v:?}");
            let mut out = String::new();
            let _ = write!(
                out,
                "{{\"frames\":{},\"hash\":\"0x{:016x}\",\"hash_at\":{},\"particles\":{},\
                 \"fps\":{:.2},\"step_ms\":{:.3},\"backend\":{},\"adapter\":{},\"error\":{}}}",
                st.frames,
                st.hash,
                s.hash_at
                    .map_or("null".to_string(), |h| format!("\"0x{h:016x}\"")),
                st.particles,
                st.fps,
                st.step_ms,
                quote(&st.backend),
                quote(&st.adapter),
                s.error.as_deref().map_or("null".to_string(), quote),
            );
            out
        })
    }

    fn query() -> Option<web_sys::UrlSearchParams> {
        let search = web_sys::window()?.location().search().ok()?;
        web_sys::UrlSearchParams::new_with_str(&search).ok()
    }

    /// The device's accelerometer through the browser's `devicemotion` events (gravity
    /// included, device axes as on Android: x right, y up the screen, z out of it), and
    /// the screen's rotation in quarter turns.
    fn accelerometer() -> Option<crate::shared::app::Accelerometer> {
        let window = web_sys::window()?;
        let reading: Rc<Cell<Option<[f32; 3]>>> = Rc::default();
        let sink = reading.clone();
        let listener = Closure::<dyn FnMut(web_sys::DeviceMotionEvent)>::new(
            move |e: web_sys::DeviceMotionEvent| {
                if let Some(a) = e.acceleration_including_gravity() {
                    if let (Some(x), Some(y), Some(z)) = (a.x(), a.y(), a.z()) {
                        sink.set(Some([x as f32, y as f32, z as f32]));
                    }
                }
            },
        );
        window
            .add_event_listener_with_callback("devicemotion", listener.as_ref().unchecked_ref())
            .ok()?;
        // The page lives as long as the listener.
        listener.forget();
        Some(Box::new(move || {
            let r = reading.take()?;
            let turns = web_sys::window()
                .and_then(|w| w.screen().ok())
                .and_then(|s| s.orientation().angle().ok())
                .map_or(0, |a| (a as u32 / 90) % 4);
            Some((r, turns))
        }))
    }

    /// Starts the demo when the module loads.
    #[wasm_bindgen(start)]
    pub fn start() {
        std::panic::set_hook(Box::new(|info| {
            let message = format!("sph2d panicked: {info}");
            web_sys::console::error_1(&message.as_str().into());
            show_error(&message);
        }));
        let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Info));
        if let Err(e) = run() {
            log::error!("{e}");
        }
    }

    /// The renderer's golden scene drawn offscreen on `backend` (`"webgl2"` or
    /// `"webgpu"`): 128×128 RGBA8 pixels, rows top to bottom.
    #[wasm_bindgen(js_name = sph2dGolden)]
    pub async fn golden(backend: String) -> Result<js_sys::Uint8Array, JsValue> {
        let backends = match backend.as_str() {
            "webgpu" => wgpu::Backends::BROWSER_WEBGPU,
            "webgl2" => wgpu::Backends::GL,
            other => return Err(format!("backend {other:?}: expected webgpu or webgl2").into()),
        };
        let rgba = render_golden(backends).await.map_err(JsValue::from)?;
        Ok(js_sys::Uint8Array::from(&rgba[..]))
    }

    async fn render_golden(backends: wgpu::Backends) -> Result<Vec<u8>, String> {
        use crate::golden;
        let js = |e: JsValue| format!("{e:?}");
        let canvas: web_sys::HtmlCanvasElement = web_sys::window()
            .and_then(|w| w.document())
            .ok_or("no document")?
            .create_element("canvas")
            .map_err(js)?
            .dyn_into()
            .map_err(|_| "not a canvas")?;
        canvas.set_width(golden::SIZE);
        canvas.set_height(golden::SIZE);
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| e.to_string())?;
        let what = format!("for {backends:?}");
        let (_, device, queue) =
            crate::shared::app::adapter_and_device(&instance, &surface, "sph2d golden", &what)
                .await?;
        let world = golden::world();
        let mut renderer =
            sph2d::render::FluidRenderer::new(&device, &queue, golden::FORMAT, golden::config())
                .map_err(|e| e.to_string())?;
        renderer.resize(golden::SIZE, golden::SIZE);
        renderer
            .prepare(&queue, world.particles(), &golden::camera())
            .map_err(|e| e.to_string())?;
        let texture = sph2d::render::create_target(
            &device,
            "golden",
            (golden::SIZE, golden::SIZE),
            golden::FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let view = texture.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&Default::default());
        renderer.render(&mut encoder, &view);
        queue.submit([encoder.finish()]);
        let readback =
            sph2d::render::Readback::start(&device, &queue, &texture).map_err(|e| e.to_string())?;
        // WebGPU maps the buffer on the browser's schedule; WebGL2 (wgpu-core) when polled.
        // Poll, then yield to the browser for a few milliseconds, until the callback ran.
        let mapped: Rc<Cell<Option<bool>>> = Rc::default();
        let done = mapped.clone();
        readback
            .buffer()
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| done.set(Some(r.is_ok())));
        for _ in 0..2000 {
            let _ = device.poll(wgpu::PollType::Poll);
            if mapped.get().is_some() {
                break;
            }
            let pause = js_sys::Promise::new(&mut |resolve, _reject| {
                if let Some(w) = web_sys::window() {
                    let _ = w.set_timeout_with_callback_and_timeout_and_arguments_0(&resolve, 5);
                }
            });
            wasm_bindgen_futures::JsFuture::from(pause)
                .await
                .map_err(js)?;
        }
        if mapped.get() != Some(true) {
            return Err("the golden image could not be read back".into());
        }
        let rgba = readback.finish().map_err(|e| e.to_string())?;
        Ok(rgba)
    }

    fn run() -> Result<(), String> {
        let q = query();
        let get = |name: &str| q.as_ref().and_then(|q| q.get(name));
        if get("golden").is_some_and(|v| v == "1") {
            // The test calls `sph2dGolden` itself.
            return Ok(());
        }
        let number = |name: &str| -> Result<Option<u32>, String> {
            get(name)
                .map(|v| v.parse().map_err(|_| format!("?{name}={v}: not a number")))
                .transpose()
        };
        let backends = match get("backend").as_deref() {
            None | Some("") | Some("auto") => None,
            Some("webgpu") => Some(wgpu::Backends::BROWSER_WEBGPU),
            Some("webgl2") => Some(wgpu::Backends::GL),
            Some(other) => return Err(format!("?backend={other}: expected webgpu or webgl2")),
        };
        let hash_at = number("hash_at")?;
        let on_frame = Box::new(move |st: &Status| {
            STATUS.with(|s| {
                let mut s = s.borrow_mut();
                if Some(st.frames) == hash_at {
                    s.hash_at = Some(st.hash);
                }
                s.status = st.clone();
            })
        });
        let options = Options {
            particles: number("particles")?.map_or(crate::defaults::PARTICLES, |n| n as usize),
            scene: number("scene")?.unwrap_or(0) as usize,
            fixed_dt: get("fixed").is_some_and(|v| v == "1"),
            accelerometer: accelerometer(),
            on_frame: Some(on_frame),
            backends,
            ..Options::default()
        };
        let event_loop = EventLoop::new().map_err(|e| e.to_string())?;
        let app = App::new(options).map_err(|e| e.to_string())?;
        event_loop.spawn_app(app);
        Ok(())
    }
}
