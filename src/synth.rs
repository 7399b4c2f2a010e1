//! Synthetic turntable scenario: a camera on a turntable pans to follow a vehicle driving across
//! a textured scene, so the background moves. Produces the clip, the OTB ground truth and the
//! exact state per frame. Used for the demo asset, for tests and by `ellitrack synth`.
//!
//! Spaces: **scene** px are panorama pixels; the camera's view is the window whose left edge is
//! at the pan offset `pan_px` (a pure rotation about the vertical axis, small field of view, is
//! a horizontal shift of the panorama). **image** px = scene px − (pan_px, 0). Lamp posts stand
//! nearer the camera than the road, so they shift by `parallax` × the pan.

use crate::error::{CvContext, Error, Result};

/// Refuses an option with a one-line reason (a usage error).
macro_rules! ensure {
    ($cond:expr, $($msg:tt)+) => {
        // NaN fails every comparison, so it is refused too.
        let holds: bool = $cond;
        if !holds {
            return Err(Error::Usage(format!($($msg)+)));
        }
    };
}
use opencv::core::{self, Mat, Point, Rect, Scalar, Size, Vec3b, CV_8UC1, CV_8UC3};
use opencv::imgproc;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::io::Write;
use std::path::{Path, PathBuf};

/// How the turntable follows the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PanBehaviour {
    /// Keeps the vehicle exactly centred.
    Exact,
    /// First-order lag behind the vehicle (time constant `pan_lag_s`).
    Lag,
    /// Under-damped second-order servo that overshoots the vehicle.
    Overshoot,
    /// The camera does not move.
    Static,
}

impl PanBehaviour {
    pub const ALL: [PanBehaviour; 4] =
        [PanBehaviour::Exact, PanBehaviour::Lag, PanBehaviour::Overshoot, PanBehaviour::Static];

    /// The name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            PanBehaviour::Exact => "exact",
            PanBehaviour::Lag => "lag",
            PanBehaviour::Overshoot => "overshoot",
            PanBehaviour::Static => "static",
        }
    }

    /// One line on what it does.
    pub fn help(&self) -> &'static str {
        match self {
            PanBehaviour::Exact => "Keeps the vehicle exactly centred",
            PanBehaviour::Lag => "First-order lag behind the vehicle (time constant `pan_lag_s`)",
            PanBehaviour::Overshoot => "Under-damped second-order servo that overshoots the vehicle",
            PanBehaviour::Static => "The camera does not move",
        }
    }
}

/// Everything that defines a synthetic clip; the same options and seed give the same clip.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SynthOptions {
    pub seed: u64,
    pub frames: usize,
    pub width: i32,
    pub height: i32,
    pub fps: f64,
    pub pan: PanBehaviour,
    /// Time constant of the lagging pan, s; natural period of the overshooting one is 4× this.
    pub pan_lag_s: f64,
    /// Random jitter of the turntable, px per frame (standard deviation).
    pub pan_jitter_px: f64,
    /// Mean vehicle speed along the road, scene px/s.
    pub speed_px_s: f64,
    /// Bound on the vehicle's acceleration, px/s² (the profile reaches it).
    pub accel_px_s2: f64,
    /// Vehicle size in px.
    pub vehicle_w: i32,
    pub vehicle_h: i32,
    /// Standard deviation of Gaussian sensor noise, grey levels.
    pub noise: f64,
    /// Relative amplitude of the slow exposure (gain) drift, e.g. 0.25 = ±25%.
    pub exposure_drift: f64,
    /// Number of lamp posts passing in front of the vehicle's road.
    pub occluders: usize,
    /// How much faster than the background the (nearer) lamp posts shift under the pan.
    pub parallax: f64,
    /// Lamp-post width as a share of the vehicle's width.
    pub post_width: f64,
    /// Relative change of the vehicle's size per second (approaching > 0, receding < 0).
    pub scale_rate: f64,
    /// More vehicles on the road at once (for tracking several targets), drawn after the main
    /// one (nearer the camera) with a blue body or as look-alikes of it; the camera follows the
    /// main vehicle only.
    pub others: Vec<OtherVehicle>,
}

/// A vehicle beside the main one ([`SynthOptions::others`]): a constant speed along the road, in
/// a lane of its own, at the main vehicle's size and depth (the pan moves it alike).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OtherVehicle {
    /// Scene px ahead of the main vehicle's start along the road (negative: behind).
    pub lead_px: f64,
    /// Scene px below the main vehicle's path (negative: a farther lane, higher in the image).
    pub lane_px: f64,
    /// Speed along the road, scene px/s (negative: the other way).
    pub speed_px_s: f64,
    /// Drawn as the main vehicle is (its sprite: a look-alike), not blue.
    pub look_alike: bool,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            frames: 250,
            width: 480,
            height: 270,
            fps: 25.0,
            pan: PanBehaviour::Overshoot,
            pan_lag_s: 0.35,
            pan_jitter_px: 0.3,
            speed_px_s: 90.0,
            accel_px_s2: 60.0,
            vehicle_w: 56,
            vehicle_h: 26,
            noise: 3.0,
            exposure_drift: 0.2,
            occluders: 4,
            parallax: 1.0,
            post_width: 0.12,
            scale_rate: 0.0,
            others: Vec::new(),
        }
    }
}

/// The exact state of one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TruthRow {
    pub frame: usize,
    pub time_s: f64,
    /// Vehicle centre in image px.
    pub cx: f64,
    pub cy: f64,
    /// Vehicle velocity in image px/s.
    pub vx: f64,
    pub vy: f64,
    pub scene_x: f64,
    pub scene_y: f64,
    pub scene_vx: f64,
    pub scene_vy: f64,
    pub pan_px: f64,
    /// Share of the vehicle's pixels hidden by lamp posts.
    pub occluded: f64,
    pub box_x: f64,
    pub box_y: f64,
    pub box_w: f64,
    pub box_h: f64,
}

/// A generated scenario: trajectories precomputed, frames rendered on demand.
pub struct Scenario {
    pub opts: SynthOptions,
    panorama: Mat,
    sprite: Mat,
    sprite_alpha: Vec<f32>,
    posts_scene_x: Vec<f64>,
    post_top: f64,
    post_bottom: f64,
    truth: Vec<TruthRow>,
    /// Each other vehicle's sprite, its alpha and its frames' truth.
    others: Vec<(Mat, Vec<f32>, Vec<TruthRow>)>,
    pan_y: Vec<f64>,
    noise_rng: ChaCha8Rng,
    scratch: Mat,
}

/// Integration sub-steps per frame of the vehicle's and the turntable's motion.
const SUBSTEPS: usize = 20;

/// Damping ratio of the overshooting pan servo.
const OVERSHOOT_DAMPING: f64 = 0.35;

/// Scene px left around the views when the panorama is sized.
const PANORAMA_MARGIN_PX: f64 = 64.0;

impl Scenario {
    /// Checks the options, integrates the trajectories, renders the panorama and the vehicle
    /// sprite and places the lamp posts. The random draws happen in a fixed order (trajectory,
    /// panorama, vehicle, posts), so the same options and seed give the same clip.
    pub fn new(opts: SynthOptions) -> Result<Self> {
        check_options(&opts)?;
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let w = opts.width as f64;
        let road_y = (opts.height as f64 * 0.62).round();
        let mut raw = trajectory(&opts, &mut rng, road_y);
        if opts.pan == PanBehaviour::Static {
            centre_still_camera(&mut raw, w);
        }
        let (origin, pano_w) = panorama_extent(&opts, &raw)?;
        let pano_h = opts.height + 16;
        let panorama =
            render_panorama(&mut rng, pano_w, pano_h, road_y + 8.0, opts.vehicle_h as f64).cv("synth: panorama")?;
        let (sprite, sprite_alpha) = render_vehicle(&mut rng, opts.vehicle_w, opts.vehicle_h).cv("synth: vehicle")?;
        let mut posts_scene_x = place_posts(&mut rng, opts.occluders, &raw);
        let vh = opts.vehicle_h as f64;
        let post_top = road_y - 3.5 * vh;
        let post_bottom = road_y + 1.2 * vh;
        let truth = truth_rows(&opts, &raw, &posts_scene_x, (post_top, post_bottom), origin);
        let pan_y = raw.iter().map(|r| r.jit_y).collect();
        // Panorama pixel coordinates of everything: add `origin` to scene x.
        for x in &mut posts_scene_x {
            *x += origin;
        }
        let noise_rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x05ee_d0fa_015e);
        // The others' sprites draw from their own generator: the main clip is the same with them.
        let mut others_rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x0be5_1de0_0c4a);
        let mut others = Vec::with_capacity(opts.others.len());
        for o in &opts.others {
            let (sprite, alpha) = if o.look_alike {
                (sprite.clone(), sprite_alpha.clone())
            } else {
                let body = Some(Scalar::new(200.0, 95.0, 40.0, 0.0));
                render_vehicle_in(&mut others_rng, opts.vehicle_w, opts.vehicle_h, body).cv("synth: vehicle")?
            };
            let rows = other_truth(&opts, o, &truth, &posts_scene_x, (post_top, post_bottom));
            others.push((sprite, alpha, rows));
        }
        Ok(Self {
            opts,
            panorama,
            sprite,
            sprite_alpha,
            posts_scene_x,
            post_top,
            post_bottom,
            truth,
            others,
            pan_y,
            noise_rng,
            scratch: Mat::default(),
        })
    }

    fn post_width(&self) -> f64 {
        (self.opts.vehicle_w as f64 * self.opts.post_width).max(3.0)
    }

    /// Image x of a post at scene x `px` when the camera's pan is `pan`. Under a pure rotation
    /// (`parallax` = 1) near and far objects shift alike; a turntable axis off the optical
    /// centre makes nearer objects shift more, which `parallax` > 1 imitates.
    fn post_image_x(px: f64, pan: f64, parallax: f64, width: f64) -> f64 {
        width / 2.0 + parallax * (px - pan - width / 2.0)
    }

    fn occlusion_share(posts: &[f64], pan: f64, parallax: f64, post_width: f64, width: f64, cx: f64, vw: f64) -> f64 {
        let pw = (vw * post_width).max(3.0);
        let (x0, x1) = (cx - vw / 2.0, cx + vw / 2.0);
        posts
            .iter()
            .map(|&p| {
                let ix = Self::post_image_x(p, pan, parallax, width);
                ((ix + pw / 2.0).min(x1) - (ix - pw / 2.0).max(x0)).max(0.0)
            })
            .sum::<f64>()
            .min(vw)
            / vw
    }

    /// Frames in which the vehicle's box is not wholly inside the image.
    pub fn frames_out_of_view(&self) -> usize {
        let (w, h) = (self.opts.width as f64, self.opts.height as f64);
        self.truth
            .iter()
            .filter(|t| t.box_x < 0.0 || t.box_y < 0.0 || t.box_x + t.box_w > w || t.box_y + t.box_h > h)
            .count()
    }

    pub fn truth(&self) -> &[TruthRow] {
        &self.truth
    }

    /// The frames' truth of other vehicle `j` ([`SynthOptions::others`]; its `occluded` share is
    /// of the posts in front of it, `pan_px` the camera's as for the main vehicle).
    pub fn other_truth(&self, j: usize) -> &[TruthRow] {
        &self.others[j].2
    }

    pub fn len(&self) -> usize {
        self.truth.len()
    }

    pub fn is_empty(&self) -> bool {
        self.truth.is_empty()
    }

    /// Renders frame `k` (0-based) as BGR into `out`.
    pub fn render(&mut self, k: usize, out: &mut Mat) -> Result<()> {
        self.render_cv(k, out).cv(&format!("synth: rendering frame {}", k + 1))
    }

    /// Draws frame `k`: the background, the vehicle, the lamp posts in front of it, then the
    /// exposure drift and the sensor noise.
    fn render_cv(&mut self, k: usize, out: &mut Mat) -> opencv::Result<()> {
        let t = self.truth[k];
        self.draw_background(k, &t, out)?;
        self.draw_vehicle(&t, out)?;
        for j in 0..self.others.len() {
            let (sprite, alpha, rows) = &self.others[j];
            let (vw, vh) = (self.opts.vehicle_w, self.opts.vehicle_h);
            draw_sprite(sprite, alpha, (vw, vh), &rows[k], &mut self.scratch, out)?;
        }
        self.draw_posts(k, &t, out)?;
        self.expose(&t, out)
    }

    /// Background: the panorama window at the pan offset (sub-pixel, bilinear).
    fn draw_background(&self, k: usize, t: &TruthRow, out: &mut Mat) -> opencv::Result<()> {
        let (w, h) = (self.opts.width, self.opts.height);
        let m = Mat::from_slice_2d(&[[1.0f64, 0.0, -t.pan_px], [0.0, 1.0, -(8.0 - self.pan_y[k])]])?;
        imgproc::warp_affine(
            &self.panorama,
            out,
            &m,
            Size::new(w, h),
            imgproc::INTER_LINEAR,
            core::BORDER_REFLECT,
            Scalar::default(),
        )
    }

    /// Vehicle: the sprite shifted and scaled to its sub-pixel box, then alpha-blended.
    fn draw_vehicle(&mut self, t: &TruthRow, out: &mut Mat) -> opencv::Result<()> {
        let size = (self.opts.vehicle_w, self.opts.vehicle_h);
        draw_sprite(&self.sprite, &self.sprite_alpha, size, t, &mut self.scratch, out)
    }

    /// Lamp posts (pole, head and lamp) in front of the road, shifted by the parallax.
    fn draw_posts(&self, k: usize, t: &TruthRow, out: &mut Mat) -> opencv::Result<()> {
        let w = self.opts.width;
        let pw = self.post_width();
        let top = self.post_top - (8.0 - self.pan_y[k]) + 8.0;
        for &p in &self.posts_scene_x {
            let ix = Self::post_image_x(p, t.pan_px, self.opts.parallax, w as f64);
            if ix < -40.0 || ix > w as f64 + 40.0 {
                continue;
            }
            fill_rect_subpixel(
                out,
                ix - pw / 2.0,
                top,
                pw,
                self.post_bottom - top + 8.0,
                Scalar::new(70.0, 72.0, 75.0, 0.0),
            )?;
            // lamp head
            fill_rect_subpixel(out, ix - pw / 2.0, top, pw * 3.0, pw * 0.8, Scalar::new(60.0, 60.0, 62.0, 0.0))?;
            fill_rect_subpixel(
                out,
                ix + pw * 1.5,
                top + pw * 0.8,
                pw * 1.4,
                pw * 0.6,
                Scalar::new(180.0, 230.0, 240.0, 0.0),
            )?;
        }
        Ok(())
    }

    /// Exposure drift (gain and bias, slow sines of time) and Gaussian sensor noise.
    fn expose(&mut self, t: &TruthRow, out: &mut Mat) -> opencv::Result<()> {
        let time = t.time_s;
        let gain = 1.0 + self.opts.exposure_drift * (std::f64::consts::TAU * time / 7.0).sin();
        let bias = 8.0 * self.opts.exposure_drift * (std::f64::consts::TAU * time / 3.1).cos();
        let mut tmp = Mat::default();
        out.convert_to(&mut tmp, CV_8UC3, gain, bias)?;
        std::mem::swap(out, &mut tmp);
        if self.opts.noise > 0.0 {
            let normal = Normal::new(0.0f32, self.opts.noise as f32).expect("finite noise");
            for v in out.data_bytes_mut()? {
                let n = normal.sample(&mut self.noise_rng);
                *v = (*v as f32 + n).round().clamp(0.0, 255.0) as u8;
            }
        }
        Ok(())
    }

    /// Writes the clip, `groundtruth_rect.txt` and `state.csv` into `dir`; returns the clip path.
    pub fn write_all(&mut self, dir: &Path, clip_name: &str) -> Result<(PathBuf, String)> {
        self.write_all_until(dir, clip_name, &std::sync::atomic::AtomicBool::new(false))
    }

    /// [`Self::write_all`], stopping with an error (and nothing written) once `interrupt` is set.
    pub fn write_all_until(
        &mut self,
        dir: &Path,
        clip_name: &str,
        interrupt: &std::sync::atomic::AtomicBool,
    ) -> Result<(PathBuf, String)> {
        // A bare file name: the clip goes into `dir`, never beside or above it.
        let bare = Path::new(clip_name).file_name().map(|n| n == std::ffi::OsStr::new(clip_name)).unwrap_or(false);
        ensure!(bare, "synth: --clip-name must be a file name inside OUTDIR, got {clip_name:?}");
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::output(dir.display(), format!("cannot create the folder: {e}")))?;
        let clip = dir.join(clip_name);
        let mut sink =
            crate::io::video::VideoSink::create(&clip, self.opts.fps, Size::new(self.opts.width, self.opts.height))?;
        let codec = sink.fourcc().to_string();
        let mut frame = Mat::default();
        for k in 0..self.len() {
            ensure!(
                !interrupt.load(std::sync::atomic::Ordering::SeqCst),
                "synth: interrupted at frame {}; nothing was written",
                k + 1
            );
            self.render(k, &mut frame)?;
            crate::io::video::FrameSink::write(&mut sink, &frame)?;
        }
        crate::io::video::FrameSink::finish(Box::new(sink))?;

        let gt_path = dir.join("groundtruth_rect.txt");
        let mut gt = crate::io::output::AtomicFile::create(&gt_path)?;
        for t in &self.truth {
            writeln!(gt, "{:.2},{:.2},{:.2},{:.2}", t.box_x, t.box_y, t.box_w, t.box_h)?;
        }
        gt.commit()?;
        for (j, (_, _, rows)) in self.others.iter().enumerate() {
            let path = dir.join(format!("groundtruth_rect.vehicle{}.txt", j + 2));
            let mut gt = crate::io::output::AtomicFile::create(&path)?;
            for t in rows {
                writeln!(gt, "{:.2},{:.2},{:.2},{:.2}", t.box_x, t.box_y, t.box_w, t.box_h)?;
            }
            gt.commit()?;
        }

        let state_path = dir.join("state.csv");
        let mut st = crate::io::output::AtomicFile::create(&state_path)?;
        {
            let mut w = csv::Writer::from_writer(&mut st);
            for t in &self.truth {
                w.serialize(t).map_err(|e| Error::output(state_path.display(), e.to_string()))?;
            }
            w.flush()?;
        }
        st.commit()?;
        Ok((clip, codec))
    }
}

/// Refuses options that cannot make a clip, with a one-line reason naming the option.
fn check_options(opts: &SynthOptions) -> Result<()> {
    ensure!(opts.frames > 0, "synth: --frames must be at least 1");
    ensure!(
        opts.width <= 4096 && opts.height <= 4096,
        "synth: the frame must be at most 4096x4096, got {}x{}",
        opts.width,
        opts.height
    );
    ensure!(
        opts.width >= 64 && opts.height >= 48,
        "synth: the frame must be at least 64x48, got {}x{}",
        opts.width,
        opts.height
    );
    ensure!(opts.fps > 0.0 && opts.fps.is_finite(), "synth: --fps must be positive");
    ensure!(
        opts.vehicle_w >= 8
            && opts.vehicle_h >= 6
            && opts.vehicle_w < opts.width / 2
            && opts.vehicle_h < opts.height / 2,
        "synth: the vehicle ({}x{}) must be at least 8x6 and under half the frame",
        opts.vehicle_w,
        opts.vehicle_h
    );
    for (name, v) in [
        ("--pan-lag", opts.pan_lag_s),
        ("--pan-jitter", opts.pan_jitter_px),
        ("--speed", opts.speed_px_s),
        ("--accel", opts.accel_px_s2),
        ("--noise", opts.noise),
        ("--exposure-drift", opts.exposure_drift),
        ("--parallax", opts.parallax),
        ("--post-width", opts.post_width),
        ("--scale-rate", opts.scale_rate),
    ] {
        ensure!(v.is_finite(), "synth: {name} must be a finite number, got {v}");
    }
    for (name, v) in [
        ("--pan-jitter", opts.pan_jitter_px),
        ("--noise", opts.noise),
        ("--exposure-drift", opts.exposure_drift),
        ("--accel", opts.accel_px_s2),
    ] {
        ensure!(v >= 0.0, "synth: {name} must not be negative, got {v}");
    }
    ensure!(opts.pan_lag_s > 0.0, "synth: --pan-lag must be positive");
    ensure!(opts.parallax > 0.0 && opts.post_width > 0.0, "synth: --parallax and --post-width must be positive");
    ensure!(opts.exposure_drift < 1.0, "synth: --exposure-drift must be below 1 (a share of the exposure)");
    Ok(())
}

/// The state of one frame as integrated, before the panorama's origin is known: scene
/// position and velocity of the vehicle, pan offset and rate, vertical jitter of the view.
#[derive(Debug, Clone, Copy)]
struct RawFrame {
    k: usize,
    sx: f64,
    sy: f64,
    svx: f64,
    svy: f64,
    pan_x: f64,
    pan_rate: f64,
    jit_y: f64,
}

/// The vehicle's smooth acceleration, bounded by `amax`: two sines along the road (weights
/// summing to 1) and a smaller one across it, with random periods and phases.
struct AccelProfile {
    amax: f64,
    phases: (f64, f64, f64),
    periods: (f64, f64, f64),
}

impl AccelProfile {
    /// Draws the phases, then the periods.
    fn draw(rng: &mut ChaCha8Rng, amax: f64) -> Self {
        let phases: (f64, f64, f64) = (rng.gen_range(0.0..6.3), rng.gen_range(0.0..6.3), rng.gen_range(0.0..6.3));
        let periods = (rng.gen_range(2.5..4.5), rng.gen_range(1.0..2.0), rng.gen_range(2.0..4.0));
        Self { amax, phases, periods }
    }

    /// Acceleration (along, across the road) at time `t`, px/s².
    fn at(&self, t: f64) -> (f64, f64) {
        let (ph1, ph2, ph3) = self.phases;
        let (p1, p2, p3) = self.periods;
        let amax = self.amax;
        let two_pi = std::f64::consts::TAU;
        (
            amax * (0.6 * (two_pi * t / p1 + ph1).sin() + 0.4 * (two_pi * t / p2 + ph2).sin()),
            0.25 * amax * (two_pi * t / p3 + ph3).sin(),
        )
    }
}

/// The vehicle's scene state and the turntable's pan while they are integrated.
struct Kinematics {
    sx: f64,
    sy: f64,
    svx: f64,
    svy: f64,
    pan: f64,
    pan_v: f64,
}

/// How the turntable follows the vehicle: behaviour, half the view's width (the pan that
/// centres the vehicle is its x minus this), lag time constant and servo frequency.
struct PanServo {
    behaviour: PanBehaviour,
    half_width: f64,
    tau: f64,
    omega: f64,
}

impl Kinematics {
    /// One sub-step of `h_` s under acceleration (ax, ay); the pan follows as `servo` says.
    fn step(&mut self, (ax, ay): (f64, f64), h_: f64, servo: &PanServo) {
        self.sx += self.svx * h_ + 0.5 * ax * h_ * h_;
        self.sy += self.svy * h_ + 0.5 * ay * h_ * h_;
        self.svx += ax * h_;
        self.svy += ay * h_;
        let target = self.sx - servo.half_width;
        match servo.behaviour {
            PanBehaviour::Exact => {
                self.pan = target;
                self.pan_v = self.svx;
            }
            PanBehaviour::Lag => {
                self.pan_v = (target - self.pan) / servo.tau;
                self.pan += self.pan_v * h_;
            }
            PanBehaviour::Overshoot => {
                let (omega, zeta) = (servo.omega, OVERSHOOT_DAMPING);
                let acc = omega * omega * (target - self.pan) - 2.0 * zeta * omega * (self.pan_v - self.svx);
                self.pan_v += acc * h_;
                self.pan += self.pan_v * h_;
            }
            PanBehaviour::Static => {}
        }
    }
}

/// Integrates the vehicle and the turntable frame by frame (random: the acceleration profile,
/// then per frame the pan jitter in x and in y).
fn trajectory(opts: &SynthOptions, rng: &mut ChaCha8Rng, road_y: f64) -> Vec<RawFrame> {
    let w = opts.width as f64;
    let dt = 1.0 / opts.fps;
    let accel = AccelProfile::draw(rng, opts.accel_px_s2);
    let sx = 0.0;
    let mut m =
        Kinematics { sx, sy: road_y, svx: opts.speed_px_s, svy: 0.0, pan: sx - w / 2.0, pan_v: opts.speed_px_s };
    let jitter = Normal::new(0.0, opts.pan_jitter_px.max(1e-12)).expect("finite jitter");
    let tau = opts.pan_lag_s.max(1e-3);
    let servo = PanServo { behaviour: opts.pan, half_width: w / 2.0, tau, omega: std::f64::consts::TAU / (4.0 * tau) };
    let mut raw = Vec::with_capacity(opts.frames);
    for k in 0..opts.frames {
        let jit = if opts.pan_jitter_px > 0.0 { jitter.sample(rng) } else { 0.0 };
        let jit_y = if opts.pan_jitter_px > 0.0 { 0.5 * jitter.sample(rng) } else { 0.0 };
        let pan_x = match opts.pan {
            PanBehaviour::Static => 0.0,
            _ => m.pan + jit,
        };
        let pan_rate = match opts.pan {
            PanBehaviour::Static => 0.0,
            PanBehaviour::Exact => m.svx,
            _ => m.pan_v,
        };
        raw.push(RawFrame { k, sx: m.sx, sy: m.sy, svx: m.svx, svy: m.svy, pan_x, pan_rate, jit_y });
        // integrate one frame with sub-steps
        let h_ = dt / SUBSTEPS as f64;
        for s in 0..SUBSTEPS {
            let t = k as f64 * dt + s as f64 * h_;
            m.step(accel.at(t), h_, &servo);
        }
    }
    raw
}

/// A still camera looks at the middle of the vehicle's path.
fn centre_still_camera(raw: &mut [RawFrame], w: f64) {
    let xs: Vec<f64> = raw.iter().map(|r| r.sx).collect();
    let mid =
        0.5 * (xs.iter().cloned().fold(f64::INFINITY, f64::min) + xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
    for r in raw {
        r.pan_x = mid - w / 2.0;
    }
}

/// Panorama extent: every view window plus margins, posts included. Returns the scene x of the
/// panorama's x = 0, negated (`origin`), and the panorama's width.
fn panorama_extent(opts: &SynthOptions, raw: &[RawFrame]) -> Result<(f64, i32)> {
    let w = opts.width as f64;
    let min_pan = raw.iter().map(|r| r.pan_x).fold(f64::INFINITY, f64::min);
    let max_pan = raw.iter().map(|r| r.pan_x).fold(f64::NEG_INFINITY, f64::max);
    let margin = PANORAMA_MARGIN_PX;
    let origin = margin - min_pan; // scene x of the panorama's x = 0 is -origin
    let span = max_pan - min_pan + w + 2.0 * margin;
    // OpenCV's remap addresses at most SHRT_MAX px, and the panorama is held in memory.
    ensure!(
        span.is_finite() && span <= MAX_PANORAMA_PX,
        "synth: the camera would pan over {span:.0} px of scene, more than {MAX_PANORAMA_PX:.0}: lower --speed or --frames (now {} px/s for {} frames)",
        opts.speed_px_s,
        opts.frames
    );
    Ok((origin, span.ceil() as i32))
}

/// Lamp posts: `n` spread along the part of the road the vehicle passes (scene x, sorted).
fn place_posts(rng: &mut ChaCha8Rng, n: usize, raw: &[RawFrame]) -> Vec<f64> {
    let x_start = raw.first().map(|r| r.sx).unwrap_or(0.0);
    let x_end = raw.last().map(|r| r.sx).unwrap_or(0.0);
    let mut posts: Vec<f64> = (0..n)
        .map(|i| {
            let f = (i as f64 + 0.5 + rng.gen_range(-0.3..0.3)) / n.max(1) as f64;
            x_start + (x_end - x_start) * f
        })
        .collect();
    posts.sort_by(|a, b| a.total_cmp(b));
    posts
}

/// The exact state of every frame in image px, the box grown by `scale_rate` and the share of
/// the vehicle hidden by the posts (at scene x `posts`, spanning `post_span` = (top, bottom)).
fn truth_rows(
    opts: &SynthOptions,
    raw: &[RawFrame],
    posts: &[f64],
    (post_top, post_bottom): (f64, f64),
    origin: f64,
) -> Vec<TruthRow> {
    let w = opts.width as f64;
    let dt = 1.0 / opts.fps;
    let (vw, vh) = (opts.vehicle_w as f64, opts.vehicle_h as f64);
    let mut truth = Vec::with_capacity(raw.len());
    for &RawFrame { k, sx, sy, svx, svy, pan_x, pan_rate, jit_y } in raw {
        let sc = (opts.scale_rate * k as f64 * dt).exp();
        let cx = sx - pan_x;
        let cy = sy + jit_y;
        let mut s = Scenario::occlusion_share(posts, pan_x, opts.parallax, opts.post_width, w, cx, vw);
        if cy - vh / 2.0 > post_bottom || cy + vh / 2.0 < post_top {
            s = 0.0;
        }
        truth.push(TruthRow {
            frame: k + 1,
            time_s: k as f64 * dt,
            cx,
            cy,
            vx: svx - pan_rate,
            vy: svy,
            scene_x: sx + origin,
            scene_y: sy,
            scene_vx: svx,
            scene_vy: svy,
            pan_px: pan_x + origin,
            occluded: s,
            box_x: cx - sc * vw / 2.0,
            box_y: cy - sc * vh / 2.0,
            box_w: sc * vw,
            box_h: sc * vh,
        });
    }
    truth
}

/// A vehicle sprite (`size` px, float `alpha`) shifted and scaled to `t`'s sub-pixel box, then
/// alpha-blended onto `out` (`scratch` holds the resampled sprite).
fn draw_sprite(
    sprite: &Mat,
    alpha: &[f32],
    (vw, vh): (i32, i32),
    t: &TruthRow,
    scratch: &mut Mat,
    out: &mut Mat,
) -> opencv::Result<()> {
    let sc = t.box_w / vw as f64;

    let x0 = (t.box_x).floor();
    let y0 = (t.box_y).floor();
    let (fx, fy) = (t.box_x - x0, t.box_y - y0);
    let patch = Size::new(t.box_w.ceil() as i32 + 2, t.box_h.ceil() as i32 + 2);
    // Sprite pixel edges [0, vw] map onto [box_x, box_x + box_w] (pixel-centre convention).
    let shift = Mat::from_slice_2d(&[[sc, 0.0, fx + 1.0 + 0.5 * sc - 0.5], [0.0, sc, fy + 1.0 + 0.5 * sc - 0.5]])?;
    imgproc::warp_affine(
        sprite,
        scratch,
        &shift,
        patch,
        imgproc::INTER_LINEAR,
        core::BORDER_CONSTANT,
        Scalar::default(),
    )?;
    let alpha = Mat::new_rows_cols_with_data(vh, vw, alpha)?;
    let mut alpha_shifted = Mat::default();
    imgproc::warp_affine(
        &alpha,
        &mut alpha_shifted,
        &shift,
        patch,
        imgproc::INTER_LINEAR,
        core::BORDER_CONSTANT,
        Scalar::default(),
    )?;
    blend(out, scratch, &alpha_shifted, x0 as i32 - 1, y0 as i32 - 1)
}

/// Other vehicle `o`'s truth, frame by frame: its scene position moved on at its speed from the
/// main vehicle's start, seen through the camera as the main vehicle is (`main`'s image-minus-
/// scene offset and pan rate), at the main vehicle's size; `posts` in panorama px.
fn other_truth(
    opts: &SynthOptions,
    o: &OtherVehicle,
    main: &[TruthRow],
    posts: &[f64],
    (post_top, post_bottom): (f64, f64),
) -> Vec<TruthRow> {
    let start = main[0];
    let w = opts.width as f64;
    main.iter()
        .map(|t| {
            let (sx, sy) = (start.scene_x + o.lead_px + o.speed_px_s * t.time_s, start.scene_y + o.lane_px);
            let (cx, cy) = (sx + (t.cx - t.scene_x), sy + (t.cy - t.scene_y));
            let pan_rate = t.scene_vx - t.vx;
            let mut occluded =
                Scenario::occlusion_share(posts, t.pan_px, opts.parallax, opts.post_width, w, cx, t.box_w);
            if cy - t.box_h / 2.0 > post_bottom || cy + t.box_h / 2.0 < post_top {
                occluded = 0.0;
            }
            TruthRow {
                cx,
                cy,
                vx: o.speed_px_s - pan_rate,
                vy: t.vy - t.scene_vy,
                scene_x: sx,
                scene_y: sy,
                scene_vx: o.speed_px_s,
                scene_vy: 0.0,
                occluded,
                box_x: cx - t.box_w / 2.0,
                box_y: cy - t.box_h / 2.0,
                ..*t
            }
        })
        .collect()
}

/// Alpha-blends the BGR `patch` (float `alpha`, 0…1) onto `out` with the patch's top-left at
/// (`x0`, `y0`), clipped to the frame.
fn blend(out: &mut Mat, patch: &Mat, alpha: &Mat, x0: i32, y0: i32) -> opencv::Result<()> {
    let (w, h) = (out.cols(), out.rows());
    for r in 0..patch.rows() {
        let yy = y0 + r;
        if yy < 0 || yy >= h {
            continue;
        }
        for c in 0..patch.cols() {
            let xx = x0 + c;
            if xx < 0 || xx >= w {
                continue;
            }
            let a = *alpha.at_2d::<f32>(r, c)?;
            if a <= 0.0 {
                continue;
            }
            let s = *patch.at_2d::<Vec3b>(r, c)?;
            let d = out.at_2d_mut::<Vec3b>(yy, xx)?;
            for ch in 0..3 {
                d[ch] = (d[ch] as f32 * (1.0 - a) + s[ch] as f32 * a).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Ok(())
}

/// Fills an axis-aligned rectangle with sub-pixel edges (OpenCV's fractional `shift` bits).
fn fill_rect_subpixel(img: &mut Mat, x: f64, y: f64, w: f64, h: f64, color: Scalar) -> opencv::Result<()> {
    const SHIFT: i32 = 4;
    let s = (1 << SHIFT) as f64;
    let pts = core::Vector::<Point>::from_slice(&[
        Point::new((x * s).round() as i32, (y * s).round() as i32),
        Point::new(((x + w) * s).round() as i32, (y * s).round() as i32),
        Point::new(((x + w) * s).round() as i32, ((y + h) * s).round() as i32),
        Point::new((x * s).round() as i32, ((y + h) * s).round() as i32),
    ]);
    imgproc::fill_convex_poly(img, &pts, color, imgproc::LINE_AA, SHIFT)?;
    Ok(())
}

/// Widest panorama the synthetic camera may pan over, px (OpenCV's remap limit, SHRT_MAX).
const MAX_PANORAMA_PX: f64 = 32_000.0;

/// A wide textured scene: sky with clouds, a skyline of buildings and trees, a road, grass.
/// Random draws in this order: clouds, skyline, verge details, texture.
fn render_panorama(rng: &mut ChaCha8Rng, w: i32, h: i32, road_y: f64, vehicle_h: f64) -> opencv::Result<Mat> {
    let mut pano = Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::new(225.0, 190.0, 150.0, 0.0))?;
    let horizon = (road_y - 2.2 * vehicle_h).max(h as f64 * 0.3) as i32;
    draw_sky(&mut pano, w, horizon)?;
    draw_clouds(rng, &mut pano, w, horizon)?;
    draw_skyline(rng, &mut pano, w, horizon)?;
    let road_top = (road_y - 1.1 * vehicle_h) as i32;
    let road_bottom = (road_y + 0.9 * vehicle_h) as i32;
    draw_ground(&mut pano, w, h, horizon, road_top, road_bottom)?;
    draw_bushes(rng, &mut pano, w, h, horizon, road_top, road_bottom)?;
    add_texture(rng, pano)
}

/// Sky gradient down to the horizon, one row at a time.
fn draw_sky(pano: &mut Mat, w: i32, horizon: i32) -> opencv::Result<()> {
    for r in 0..horizon {
        let f = r as f64 / horizon.max(1) as f64;
        let c = Scalar::new(230.0 - 40.0 * f, 200.0 - 20.0 * f, 160.0 + 40.0 * f, 0.0);
        imgproc::line(pano, Point::new(0, r), Point::new(w - 1, r), c, 1, imgproc::LINE_8, 0)?;
    }
    Ok(())
}

/// Pale grey ellipses above the horizon, one per 60 px of width.
fn draw_clouds(rng: &mut ChaCha8Rng, pano: &mut Mat, w: i32, horizon: i32) -> opencv::Result<()> {
    for _ in 0..(w / 60) {
        let cx = rng.gen_range(0..w);
        let cy = rng.gen_range(0..horizon.max(1));
        let g = rng.gen_range(225.0..250.0);
        imgproc::ellipse(
            pano,
            Point::new(cx, cy),
            Size::new(rng.gen_range(15..50), rng.gen_range(5..14)),
            0.0,
            0.0,
            360.0,
            Scalar::new(g, g, g, 0.0),
            -1,
            imgproc::LINE_AA,
            0,
        )?;
    }
    Ok(())
}

/// Buildings side by side along the horizon, left to right, each with windows and sometimes a
/// tree at its right edge.
fn draw_skyline(rng: &mut ChaCha8Rng, pano: &mut Mat, w: i32, horizon: i32) -> opencv::Result<()> {
    let mut x = 0;
    while x < w {
        let bw = draw_building(rng, pano, x, horizon)?;
        x += bw + rng.gen_range(0..12);
    }
    Ok(())
}

/// One building at `x` standing on the horizon, its windows (some lit) and maybe a tree;
/// returns its width.
fn draw_building(rng: &mut ChaCha8Rng, pano: &mut Mat, x: i32, horizon: i32) -> opencv::Result<i32> {
    let bw = rng.gen_range(20..70);
    let bh = rng.gen_range(20..(horizon.max(30) as f64 * 0.9) as i32);
    let base = Scalar::new(rng.gen_range(60.0..200.0), rng.gen_range(60.0..200.0), rng.gen_range(60.0..200.0), 0.0);
    imgproc::rectangle(pano, Rect::new(x, horizon - bh, bw, bh), base, -1, imgproc::LINE_8, 0)?;
    let mut wy = horizon - bh + 4;
    while wy < horizon - 6 {
        let mut wx = x + 3;
        while wx < x + bw - 5 {
            if rng.gen_bool(0.7) {
                let lit = rng.gen_range(0.0..1.0) < 0.3;
                let c = if lit { Scalar::new(120.0, 220.0, 240.0, 0.0) } else { Scalar::new(50.0, 45.0, 40.0, 0.0) };
                imgproc::rectangle(pano, Rect::new(wx, wy, 3, 4), c, -1, imgproc::LINE_8, 0)?;
            }
            wx += 6;
        }
        wy += 8;
    }
    if rng.gen_bool(0.4) {
        let tr = rng.gen_range(6..16);
        imgproc::circle(
            pano,
            Point::new(x + bw, horizon - tr),
            tr,
            Scalar::new(40.0, rng.gen_range(90.0..140.0), 40.0, 0.0),
            -1,
            imgproc::LINE_AA,
            0,
        )?;
    }
    Ok(bw)
}

/// Verge, road and grass bands below the horizon, and the road's dashed edge line.
fn draw_ground(pano: &mut Mat, w: i32, h: i32, horizon: i32, road_top: i32, road_bottom: i32) -> opencv::Result<()> {
    for (y0, y1, colour) in [
        (horizon, road_top, Scalar::new(70.0, 130.0, 95.0, 0.0)),
        (road_top, road_bottom, Scalar::new(95.0, 95.0, 98.0, 0.0)),
        (road_bottom, h, Scalar::new(60.0, 140.0, 90.0, 0.0)),
    ] {
        imgproc::rectangle(pano, Rect::new(0, y0, w, y1 - y0), colour, -1, imgproc::LINE_8, 0)?;
    }
    let mut dx = 0;
    while dx < w {
        imgproc::rectangle(
            pano,
            Rect::new(dx, road_bottom - 3, 18, 2),
            Scalar::new(230.0, 230.0, 230.0, 0.0),
            -1,
            imgproc::LINE_8,
            0,
        )?;
        dx += 40;
    }
    Ok(())
}

/// Bushes and stones scattered over the verge and the grass, one per 8 px of width.
fn draw_bushes(
    rng: &mut ChaCha8Rng,
    pano: &mut Mat,
    w: i32,
    h: i32,
    horizon: i32,
    road_top: i32,
    road_bottom: i32,
) -> opencv::Result<()> {
    for _ in 0..(w / 8) {
        let cx = rng.gen_range(0..w);
        let in_grass = rng.gen_bool(0.5);
        let cy =
            if in_grass { rng.gen_range(road_bottom..h) } else { rng.gen_range(horizon..road_top.max(horizon + 1)) };
        let r = rng.gen_range(2..7);
        let c = Scalar::new(rng.gen_range(30.0..120.0), rng.gen_range(80.0..170.0), rng.gen_range(30.0..120.0), 0.0);
        imgproc::circle(pano, Point::new(cx, cy), r, c, -1, imgproc::LINE_AA, 0)?;
    }
    Ok(())
}

/// Fine fixed texture everywhere, so that every part of the scene has structure: Gaussian
/// noise on every byte, then a light blur.
fn add_texture(rng: &mut ChaCha8Rng, mut pano: Mat) -> opencv::Result<Mat> {
    let normal = Normal::new(0.0f32, 10.0).expect("finite");
    for v in pano.data_bytes_mut()? {
        *v = (*v as f32 + normal.sample(rng)).round().clamp(0.0, 255.0) as u8;
    }
    let mut blurred = Mat::default();
    imgproc::gaussian_blur(&pano, &mut blurred, Size::new(3, 3), 0.7, 0.7, core::BORDER_REFLECT)?;
    Ok(blurred)
}

/// A car seen from the side, yellow like the paper's target: BGR sprite and alpha (0…1).
/// The body colour is the only random draw.
fn render_vehicle(rng: &mut ChaCha8Rng, w: i32, h: i32) -> opencv::Result<(Mat, Vec<f32>)> {
    render_vehicle_in(rng, w, h, None)
}

/// [`render_vehicle`] with the body in `body` (BGR) instead of a random yellow.
fn render_vehicle_in(rng: &mut ChaCha8Rng, w: i32, h: i32, body: Option<Scalar>) -> opencv::Result<(Mat, Vec<f32>)> {
    let mut img = Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::new(0.0, 0.0, 0.0, 0.0))?;
    let mut mask = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0))?;
    let body = body.unwrap_or_else(|| {
        Scalar::new(rng.gen_range(20.0..50.0), rng.gen_range(190.0..220.0), rng.gen_range(225.0..250.0), 0.0)
    });
    let wheel_r = (h as f64 * 0.22).max(2.0) as i32;
    let body_top = (h as f64 * 0.38) as i32;
    draw_car_body(&mut img, &mut mask, body, body_top, h - wheel_r)?;
    draw_car_windows(&mut img, body_top)?;
    draw_car_trim(&mut img, body_top)?;
    draw_car_wheels(&mut img, &mut mask, wheel_r)?;
    let alpha: Vec<f32> = mask.data_bytes()?.iter().map(|&v| v as f32 / 255.0).collect();
    Ok((img, alpha))
}

/// The body (a box from `body_top` to `body_bottom`) and the cabin above it, in `body` colour
/// on the sprite and opaque on the mask.
fn draw_car_body(img: &mut Mat, mask: &mut Mat, body: Scalar, body_top: i32, body_bottom: i32) -> opencv::Result<()> {
    let (w, wf) = (img.cols(), img.cols() as f64);
    let cabin = [
        Point::new((wf * 0.22) as i32, body_top),
        Point::new((wf * 0.34) as i32, 0),
        Point::new((wf * 0.70) as i32, 0),
        Point::new((wf * 0.84) as i32, body_top),
    ];
    for (m, colour) in [(img, body), (mask, Scalar::all(255.0))] {
        imgproc::rectangle(m, Rect::new(0, body_top, w, body_bottom - body_top), colour, -1, imgproc::LINE_8, 0)?;
        imgproc::fill_convex_poly(m, &core::Vector::<Point>::from_slice(&cabin), colour, imgproc::LINE_8, 0)?;
    }
    Ok(())
}

/// The front and rear side windows in the cabin (sprite only: the mask stays opaque).
fn draw_car_windows(img: &mut Mat, body_top: i32) -> opencv::Result<()> {
    let (wf, hf) = (img.cols() as f64, img.rows() as f64);
    let win = Scalar::new(90.0, 60.0, 40.0, 0.0);
    let wy0 = (hf * 0.08) as i32;
    for (a, b, c, d) in [(0.28, 0.37, 0.51, 0.51), (0.55, 0.55, 0.68, 0.78)] {
        imgproc::fill_convex_poly(
            img,
            &core::Vector::<Point>::from_slice(&[
                Point::new((wf * a) as i32, body_top - 1),
                Point::new((wf * b) as i32, wy0),
                Point::new((wf * c) as i32, wy0),
                Point::new((wf * d) as i32, body_top - 1),
            ]),
            win,
            imgproc::LINE_8,
            0,
        )?;
    }
    Ok(())
}

/// The side stripe, the headlight at the front and the tail light at the back.
fn draw_car_trim(img: &mut Mat, body_top: i32) -> opencv::Result<()> {
    let (w, hf) = (img.cols(), img.rows() as f64);
    for (rect, colour) in [
        (Rect::new(2, (hf * 0.55) as i32, w - 4, (hf * 0.08).max(1.0) as i32), Scalar::new(30.0, 30.0, 160.0, 0.0)),
        (Rect::new(w - 3, body_top + 1, 3, 3), Scalar::new(200.0, 255.0, 255.0, 0.0)),
        (Rect::new(0, body_top + 1, 2, 3), Scalar::new(20.0, 20.0, 200.0, 0.0)),
    ] {
        imgproc::rectangle(img, rect, colour, -1, imgproc::LINE_8, 0)?;
    }
    Ok(())
}

/// Two wheels of radius `wheel_r` (tyre on the sprite and the mask, grey hub on the sprite).
fn draw_car_wheels(img: &mut Mat, mask: &mut Mat, wheel_r: i32) -> opencv::Result<()> {
    let (wf, h) = (img.cols() as f64, img.rows());
    for cx in [(wf * 0.2) as i32, (wf * 0.8) as i32] {
        for (m, colour) in [(&mut *img, Scalar::new(25.0, 25.0, 25.0, 0.0)), (&mut *mask, Scalar::all(255.0))] {
            imgproc::circle(m, Point::new(cx, h - wheel_r - 1), wheel_r, colour, -1, imgproc::LINE_AA, 0)?;
        }
        imgproc::circle(
            img,
            Point::new(cx, h - wheel_r - 1),
            (wheel_r / 2).max(1),
            Scalar::new(170.0, 170.0, 170.0, 0.0),
            -1,
            imgproc::LINE_AA,
            0,
        )?;
    }
    Ok(())
}
