//! `pss view FILE` (feature `gpu`): the point set surface in a window, drawn by the wgpu
//! back-end from the sphere tree of `pss render`.
//!
//! - **Mouse:** drag with the left button to orbit, with the right button (or shift and the
//!   left) to pan; the wheel zooms.
//! - **Keys:** `M` the next mode (patches, splats, points, patch ids, curvature), `L` the
//!   headlight or a light from the upper left, `E` the environment map, `B` back-face
//!   culling, `R` the default camera, `Q` or Escape to close.
//! - **Level of detail:** while the camera moves, the tree is cut for an image of half the
//!   window's size (nodes under two pixels become points, patches take coarser grids), and
//!   once it has been still for [`SETTLE`] the frame is drawn again at full detail.
//! - **Readout:** the window's title gives the mode, the time of the last frame (traversal,
//!   upload and drawing, to the GPU's end) and the patches drawn.
//! - **Scripted camera:** `--orbit N` turns the camera once about the model in N moving
//!   frames, then lets it settle; with `--screenshot OUT.png` the settled frame, as the
//!   window shows it, is written to OUT.png and the window closes. This is how the tests
//!   drive it under Xvfb.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use pss_render::glam::Vec3;
use pss_render::gpu::GpuScene;
use pss_render::{
    Camera, Light, Lighting, Mode, Primitive, RenderFrame, SurfaceTree, TraversalOptions, View,
    traverse, write_png,
};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, ModifiersState, NamedKey};
use winit::window::{Window, WindowId};

use super::progress;
use super::render::{Drawable, ModeArg, centre, drawable, frame_of, parse_size};
use super::surface_args::SurfaceArgs;

/// How long the camera must be still before the frame is refined to full detail.
pub const SETTLE: Duration = Duration::from_millis(150);

/// The modes the viewer cycles through with `M`.
const MODES: [Mode; 5] = [
    Mode::Patches,
    Mode::Splats,
    Mode::Points,
    Mode::PatchIds,
    Mode::Curvature,
];

/// Arguments of `pss view`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// The points to show (any format `pss info` reads; a mesh's vertices).
    pub input: PathBuf,
    /// The first mode (M cycles: patches, splats, points, patch-ids, curvature).
    #[arg(long, value_enum, default_value_t = ModeArg::Patches)]
    pub mode: ModeArg,
    /// The window's size, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x800", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Scripted camera: turn once about the model in N moving frames, then settle.
    #[arg(long, value_name = "N")]
    pub orbit: Option<u32>,
    /// Write the first settled frame (after --orbit, if given) as the window shows it to
    /// this PNG, and close.
    #[arg(long, value_name = "OUT.png")]
    pub screenshot: Option<PathBuf>,
    // The surface of the patches, as `pss render` builds it.
    #[command(flatten)]
    pub surface: SurfaceArgs,
}

/// The camera as the user moves it: angles and distance about the box's centre.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Orbit {
    azimuth: f32,
    elevation: f32,
    /// A multiple of the default distance ([`Camera::fit_box`]).
    distance: f32,
    /// The target's offset from the box's centre.
    pan: Vec3,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit {
            azimuth: 0.0,
            elevation: 15.0,
            distance: 1.0,
            pan: Vec3::ZERO,
        }
    }
}

/// What the window and GPU hold once the event loop has started.
struct Gpu {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    scene: GpuScene,
}

/// The timing of the frames drawn, for the summary at the end.
#[derive(Default)]
struct Timings {
    moving: Vec<f64>,
    settled: Vec<f64>,
}

struct App {
    name: String,
    tree: SurfaceTree,
    bounds: (Vec3, Vec3),
    size: (u32, u32),
    mode: usize,
    lighting: Lighting,
    culling: bool,
    orbit: Orbit,
    /// The scripted orbit: frames left, and frames in all.
    script: Option<(u32, u32)>,
    screenshot: Option<PathBuf>,
    gpu: Option<Gpu>,
    /// When the camera last moved, and whether the frame since was drawn at full detail.
    last_move: Instant,
    refined: bool,
    buttons: (bool, bool),
    cursor: Option<(f64, f64)>,
    modifiers: ModifiersState,
    timings: Timings,
    error: Option<String>,
}

impl App {
    fn camera(&self) -> Result<Camera, String> {
        let (min, max) = self.bounds;
        let fitted = Camera::fit_box(min, max, self.orbit.azimuth, self.orbit.elevation, 1.0)
            .map_err(|e| e.to_string())?;
        let distance = (fitted.eye - fitted.target).length() * self.orbit.distance;
        Camera::orbit(
            fitted.target + self.orbit.pan,
            distance,
            self.orbit.azimuth,
            self.orbit.elevation,
            fitted.fov.to_degrees(),
        )
        .map_err(|e| e.to_string())
    }

    fn moved(&mut self) {
        self.last_move = Instant::now();
        self.refined = false;
        if let Some(gpu) = &self.gpu {
            gpu.window.request_redraw();
        }
    }

    fn moving(&self) -> bool {
        self.script.is_some_and(|(left, _)| left > 0) || self.last_move.elapsed() < SETTLE
    }

    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let (w, h) = self.size;
        let window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title(format!("pss view: {}", self.name))
                        .with_inner_size(PhysicalSize::new(w, h)),
                )
                .map_err(|e| format!("cannot open a window: {e}"))?,
        );
        let instance = pss_render::gpu::instance();
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| format!("cannot draw into the window: {e}"))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| {
            format!("no GPU adapter for the window ({e}); on Debian, mesa-vulkan-drivers provides lavapipe")
        })?;
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.remove_srgb_suffix() != *f)
            .or_else(|| caps.formats.first().copied())
            .ok_or("the window's surface offers no format")?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the window's surface is not supported by the adapter")?;
        config.format = format;
        // COPY_SRC lets --screenshot read back what the window shows.
        if caps.usages.contains(wgpu::TextureUsages::COPY_SRC) {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        let scene = GpuScene::new(&adapter, format).map_err(|e| e.to_string())?;
        surface.configure(scene.device(), &config);
        eprintln!(
            "pss view: {} on {}; drag to orbit (right button to pan), wheel to zoom, \
             M mode, L light, E environment, B culling, R reset, Q quit",
            self.name,
            scene.adapter_name()
        );
        window.request_redraw();
        self.gpu = Some(Gpu {
            window,
            surface,
            config,
            scene,
        });
        Ok(())
    }

    /// Draws one frame; returns whether the event loop should close.
    fn redraw(&mut self) -> Result<bool, String> {
        let moving = self.moving();
        let camera = self.camera()?;
        let mode = MODES[self.mode];
        let Some(gpu) = self.gpu.as_mut() else {
            return Ok(false);
        };
        let (w, h) = (gpu.config.width, gpu.config.height);
        let view = View::new(camera, w, h).map_err(|e| e.to_string())?;
        let start = Instant::now();
        // Moving: the cut of an image of half the size, its points twice as large.
        let cut = if moving {
            View::new(camera, w.div_ceil(2), h.div_ceil(2)).map_err(|e| e.to_string())?
        } else {
            view
        };
        let options = TraversalOptions {
            mode,
            base_color: self.lighting.base_color,
            point_size: 2.0,
            backface_culling: self.culling,
        };
        let (mut primitives, stats) = traverse(&self.tree, &cut, &options);
        if moving {
            for p in &mut primitives {
                if let Primitive::Point { size, .. } = p {
                    *size *= 2.0;
                }
            }
        }
        let texture = match gpu.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gpu.surface.configure(gpu.scene.device(), &gpu.config);
                gpu.window.request_redraw();
                return Ok(false);
            }
            other => return Err(format!("the window's surface: {other:?}")),
        };
        let target = texture.texture.create_view(&Default::default());
        let frame = RenderFrame {
            view: &view,
            lighting: &self.lighting,
            primitives: &primitives,
        };
        gpu.scene
            .draw_into(&frame, &target)
            .map_err(|e| e.to_string())?;
        gpu.scene
            .device()
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| e.to_string())?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        if moving {
            self.timings.moving.push(ms);
        } else {
            self.timings.settled.push(ms);
            self.refined = true;
        }
        gpu.window.set_title(&format!(
            "pss view: {}, {}, {ms:.1} ms/frame, {} patches{}",
            self.name,
            mode.name(),
            stats.leaves_drawn,
            if moving { ", moving: half detail" } else { "" }
        ));
        let close = if !moving && let Some(path) = self.screenshot.take() {
            let image = gpu
                .scene
                .read_back(&texture.texture)
                .map_err(|e| format!("--screenshot: {e}"))?;
            write_png(&image, &path).map_err(|e| e.to_string())?;
            eprintln!("pss view: wrote the window's frame to {}", path.display());
            true
        } else {
            false
        };
        gpu.window.pre_present_notify();
        gpu.scene.queue().present(texture);
        if let Some((left, all)) = &mut self.script {
            if *left > 0 {
                *left -= 1;
                self.orbit.azimuth += 360.0 / *all as f32;
                self.last_move = Instant::now();
                self.refined = false;
            }
            if let Some(gpu) = &self.gpu {
                gpu.window.request_redraw();
            }
        }
        Ok(close)
    }

    fn key(&mut self, key: &Key) -> bool {
        match key {
            Key::Named(NamedKey::Escape) => return true,
            Key::Character(c) => match c.to_lowercase().as_str() {
                "q" => return true,
                "m" => self.mode = (self.mode + 1) % MODES.len(),
                "l" => {
                    self.lighting.light = match self.lighting.light {
                        Light::Headlight => Light::Directional(Vec3::new(-1.0, 1.0, 1.0)),
                        Light::Directional(_) => Light::Headlight,
                    }
                }
                "e" => self.lighting.environment = !self.lighting.environment,
                "b" => self.culling = !self.culling,
                "r" => self.orbit = Orbit::default(),
                _ => return false,
            },
            _ => return false,
        }
        self.moved();
        false
    }

    fn drag(&mut self, dx: f64, dy: f64) {
        let (dx, dy) = (dx as f32, dy as f32);
        let pan = self.buttons.1 || (self.buttons.0 && self.modifiers.shift_key());
        if pan {
            let Ok(camera) = self.camera() else { return };
            let Some(gpu) = &self.gpu else { return };
            let Ok(view) = View::new(camera, gpu.config.width, gpu.config.height) else {
                return;
            };
            let rotation = view.rotation();
            let per_pixel = (camera.eye - camera.target).length() / view.focal;
            self.orbit.pan += (rotation.row(1) * dy - rotation.row(0) * dx) * per_pixel;
        } else if self.buttons.0 {
            self.orbit.azimuth -= 0.4 * dx;
            self.orbit.elevation = (self.orbit.elevation + 0.4 * dy).clamp(-89.0, 89.0);
        } else {
            return;
        }
        self.moved();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gpu.is_none()
            && let Err(e) = self.start(event_loop)
        {
            self.error = Some(e);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let close = match event {
            WindowEvent::CloseRequested => true,
            WindowEvent::Resized(size) => {
                if let Some(gpu) = &mut self.gpu
                    && size.width > 0
                    && size.height > 0
                {
                    gpu.config.width = size.width;
                    gpu.config.height = size.height;
                    gpu.surface.configure(gpu.scene.device(), &gpu.config);
                }
                self.moved();
                false
            }
            WindowEvent::RedrawRequested => match self.redraw() {
                Ok(close) => close,
                Err(e) => {
                    self.error = Some(e);
                    true
                }
            },
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                self.key(&event.logical_key)
            }
            WindowEvent::ModifiersChanged(m) => {
                self.modifiers = m.state();
                false
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left => self.buttons.0 = down,
                    MouseButton::Right | MouseButton::Middle => self.buttons.1 = down,
                    _ => {}
                }
                false
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let Some((x, y)) = self.cursor {
                    self.drag(position.x - x, position.y - y);
                }
                self.cursor = Some((position.x, position.y));
                false
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.orbit.distance = (self.orbit.distance * 0.9f32.powf(lines)).clamp(0.02, 50.0);
                self.moved();
                false
            }
            _ => false,
        };
        if close {
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        // Refine once the camera has been still for SETTLE.
        if !self.refined && !self.moving() {
            if let Some(gpu) = &self.gpu {
                gpu.window.request_redraw();
            }
            event_loop.set_control_flow(ControlFlow::Wait);
        } else if !self.refined {
            event_loop.set_control_flow(ControlFlow::WaitUntil(self.last_move + SETTLE));
        } else {
            event_loop.set_control_flow(ControlFlow::Wait);
        }
    }
}

fn summary(t: &Timings) -> String {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    format!(
        "{} moving frames at half detail, mean {:.1} ms; {} settled frames, mean {:.1} ms",
        t.moving.len(),
        mean(&t.moving),
        t.settled.len(),
        mean(&t.settled)
    )
}

/// `pss view`.
pub fn run(args: &ViewArgs, quiet: bool) -> Result<(), String> {
    if args.orbit == Some(0) {
        return Err("--orbit needs at least 1 frame".into());
    }
    args.surface.check_renderer()?;
    if let Some(path) = &args.screenshot
        && let Some(parent) = path.parent()
        && !parent.as_os_str().is_empty()
        && !parent.is_dir()
    {
        return Err(format!(
            "{}: the folder {} does not exist",
            path.display(),
            parent.display()
        ));
    }
    let event_loop = EventLoop::new().map_err(|e| {
        format!("cannot reach a window system ({e}); pss view needs X11 (is DISPLAY set?)")
    })?;
    let mut model = progress::read::<f64>(&args.input, quiet)
        .map_err(|e| e.to_string())?
        .model;
    // As `pss render` draws it: about the centre of its box, so that f32 holds it.
    centre(&mut model.points)?;
    let bounds = frame_of(&model.points)
        .ok_or_else(|| format!("{}: no points to show", args.input.display()))?;
    let mode = args.mode.mode();
    let first = MODES.iter().position(|&m| m == mode).ok_or_else(|| {
        format!(
            "--mode {}: the viewer shows patches, splats, points, patch-ids and curvature",
            mode.name()
        )
    })?;
    let tree = match drawable(&model, mode, &args.surface, None, quiet)? {
        Drawable::Tree(tree) => tree,
        Drawable::Mesh(_) => return Err("--mode mesh: the viewer draws point sets".into()),
    };
    let mut app = App {
        name: file_name(&args.input),
        tree: *tree,
        bounds,
        size: args.size,
        mode: first,
        lighting: Lighting::default(),
        culling: true,
        orbit: Orbit::default(),
        script: args.orbit.map(|n| (n, n)),
        screenshot: args.screenshot.clone(),
        gpu: None,
        last_move: Instant::now() - SETTLE,
        refined: false,
        buttons: (false, false),
        cursor: None,
        modifiers: ModifiersState::empty(),
        timings: Timings::default(),
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| format!("the window's event loop: {e}"))?;
    if !quiet {
        eprintln!("pss view: {}", summary(&app.timings));
    }
    app.error.map_or(Ok(()), Err)
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
