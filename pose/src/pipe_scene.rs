//! Seed 002's scene for renders with ground truth (issue 14, items 2 to 4): a stereo rig looking at a yellow pipe
//! under water, by day or by night.
//!
//! The rig: two 1292x964 cameras, `fx = fy = 1564`, 0.15 m apart along `x` ([`seed002_rig`]), pitched down 20
//! degrees ([`SEED002_PITCH`]). The pipe: a closed cylinder (radius 0.05 m, length 1.0 m, its axis level), a
//! sandy floor 0.3 m below its axis. Every pixel is a ray traced from the camera's centre through its model
//! (a table of the camera's unprojected pixels, interpolated for sub-samples); pixels whose neighbours see
//! another surface (the pipe's side, its caps, the floor, open water, an occluder) are sampled 4x4 times, so
//! edges are area-filtered and the ground truth stays exact.
//!
//! Light (`Lighting`): by day the sun from straight above plus ambient light; by night a lamp 0.2 m above the
//! left camera, pointing along its axis, falling off with the square of the distance. Water: every channel is
//! attenuated over the path, `L exp(-c d) + B (1 - exp(-c d))` (red the most, [`Water::seed002`]), `B` the veiling
//! light of backscatter; open water is `B`. Then noise (3 grey levels) and clamping to 0..255.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::imageio::GreyImage;
use rigcal::rng::Rng;

use crate::error::Result;

/// The rig's pitch below the horizon, radians (20 degrees).
pub const SEED002_PITCH: f64 = 20.0 * std::f64::consts::PI / 180.0;
/// The pipe's radius, metres.
pub const SEED002_RADIUS: f64 = 0.05;
/// The pipe's length, metres.
pub const SEED002_LENGTH: f64 = 1.0;
/// The floor's distance below the pipe's axis, metres.
pub const SEED002_FLOOR_BELOW: f64 = 0.3;

/// Seed 002's stereo rig: `(left, right, right_from_left)`, two 1292x964 pinhole cameras with `fx = fy = 1564`
/// and a mild radial distortion (so that lines are fitted through the model), 0.15 m apart along `x`.
pub fn seed002_rig() -> Result<(Camera, Camera, Isometry3<f64>)> {
    let params = vec![1564.0, 1564.0, 645.5, 481.5, -0.06, 0.02, 0.0, 0.0, 0.0];
    let left = Camera::new(ModelKind::PinholeRadtan5, params.clone(), 1292, 964)?;
    let right = Camera::new(ModelKind::PinholeRadtan5, params, 1292, 964)?;
    Ok((left, right, Isometry3::translation(-0.15, 0.0, 0.0)))
}

/// Seed 002's rig as the estimator takes it: the left camera (the rig frame) and the right one.
pub fn seed002_rig_cameras() -> Result<Vec<crate::pipe::RigCamera>> {
    let (left, right, right_from_left) = seed002_rig()?;
    Ok(vec![
        crate::pipe::RigCamera { camera: left, cam_from_rig: Isometry3::identity() },
        crate::pipe::RigCamera { camera: right, cam_from_rig: right_from_left },
    ])
}

/// Gravity ("down") in the frame of a camera pitched `pitch` radians below the horizon, not rolled.
pub fn down_in_pitched_cam(pitch: f64) -> Vector3<f64> {
    Vector3::new(0.0, pitch.cos(), pitch.sin())
}

/// The pipe frame of issue 14 and `docs/pose.md`: origin at the cylinder's centre, `y` along its axis, `z` the
/// component of `down` perpendicular to the axis (gravity, for a level pipe), `x = y x z`. `None` when the axis
/// is (nearly) along `down`: then `z` is the component of `fallback` perpendicular to the axis.
pub fn pipe_rotation(axis: &Vector3<f64>, down: &Vector3<f64>, fallback: &Vector3<f64>) -> Option<Rotation3<f64>> {
    let y = axis.try_normalize(1e-12)?;
    let z = (down - y * y.dot(down))
        .try_normalize(0.05)
        .or_else(|| (fallback - y * y.dot(fallback)).try_normalize(1e-6))?;
    let x = y.cross(&z);
    Some(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

/// Light of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lighting {
    /// The sun from straight above and ambient light.
    Day,
    /// A lamp 0.2 m above the left camera along its axis, a little ambient light.
    Night,
}

/// The water between the camera and what it sees, per channel (red, green, blue).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Water {
    /// Attenuation coefficients, 1/m.
    pub attenuation: [f64; 3],
    /// The veiling light of backscatter, 0..255.
    pub backscatter: [f64; 3],
}

impl Water {
    /// Coastal water: red attenuated most (0.45/m), green 0.12/m, blue 0.09/m; a blue-green veiling light.
    pub fn seed002(lighting: Lighting) -> Self {
        let backscatter = match lighting {
            Lighting::Day => [25.0, 95.0, 110.0],
            Lighting::Night => [4.0, 14.0, 18.0],
        };
        Water { attenuation: [0.45, 0.12, 0.09], backscatter }
    }
}

/// What a scene holds besides the cameras: the pipe, the floor, light, water, occluders.
#[derive(Clone, Debug, PartialEq)]
pub struct PipeScene {
    /// The pipe's radius, metres.
    pub radius: f64,
    /// Its length, metres.
    pub length: f64,
    /// The pipe in the left camera's frame (the pipe frame of [`pipe_rotation`]).
    pub left_from_pipe: Isometry3<f64>,
    /// Gravity in the left camera's frame (unit).
    pub down: Vector3<f64>,
    /// The floor's distance below the pipe's axis along gravity, metres.
    pub floor_below: f64,
    /// Light.
    pub lighting: Lighting,
    /// Water.
    pub water: Water,
    /// The pipe's colour (reflectances, red, green, blue).
    pub pipe_colour: [f64; 3],
    /// Spheres in the left camera's frame (centre, radius) that hide what is behind them (the arm), grey.
    pub occluders: Vec<(Vector3<f64>, f64)>,
    /// Noise sigma, grey levels.
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl PipeScene {
    /// Seed 002's pipe (yellow, radius 0.05 m, length 1 m, the floor 0.3 m below) at `left_from_pipe`, gravity
    /// `down` in the left camera's frame, noise 3.
    pub fn seed002(left_from_pipe: Isometry3<f64>, down: Vector3<f64>, lighting: Lighting, seed: u64) -> Self {
        PipeScene {
            radius: SEED002_RADIUS,
            length: SEED002_LENGTH,
            left_from_pipe,
            down: down.normalize(),
            floor_below: SEED002_FLOOR_BELOW,
            lighting,
            water: Water::seed002(lighting),
            pipe_colour: [0.95, 0.78, 0.08],
            occluders: vec![],
            noise: 3.0,
            seed,
        }
    }

    /// The pipe's end centres in the left camera's frame (`-y` end, `+y` end).
    pub fn ends(&self) -> [Vector3<f64>; 2] {
        let h = self.length / 2.0;
        [
            (self.left_from_pipe * Point3::new(0.0, -h, 0.0)).coords,
            (self.left_from_pipe * Point3::new(0.0, h, 0.0)).coords,
        ]
    }
}

/// A camera's unprojected pixel centres (unit rays, its frame), computed once and shared by its renders.
pub struct RayTable {
    camera: Camera,
    rays: Vec<[f32; 3]>,
}

impl RayTable {
    /// Unprojects every pixel centre of `camera` (central). A pixel with no ray gets a zero one (it sees nothing).
    pub fn new(camera: &Camera) -> Self {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let mut rays = vec![[0f32; 3]; w * h];
        for v in 0..h {
            for u in 0..w {
                if let Some(r) = camera.unproject(&Vector2::new(u as f64, v as f64)) {
                    let d = r.direction;
                    rays[v * w + u] = [d.x as f32, d.y as f32, d.z as f32];
                }
            }
        }
        RayTable { camera: camera.clone(), rays }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The ray through the (fractional) pixel `(u, v)`: bilinear between the table's rays, normalised.
    fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        let (w, h) = (self.camera.width as usize, self.camera.height as usize);
        let (u, v) = (u.clamp(0.0, (w - 1) as f64), v.clamp(0.0, (h - 1) as f64));
        let (u0, v0) = ((u.floor() as usize).min(w - 2), (v.floor() as usize).min(h - 2));
        let (fu, fv) = (u - u0 as f64, v - v0 as f64);
        let at = |x: usize, y: usize| {
            let r = self.rays[y * w + x];
            Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64)
        };
        let d = at(u0, v0) * ((1.0 - fu) * (1.0 - fv))
            + at(u0 + 1, v0) * (fu * (1.0 - fv))
            + at(u0, v0 + 1) * ((1.0 - fu) * fv)
            + at(u0 + 1, v0 + 1) * (fu * fv);
        d.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)
    }
}

/// What a ray meets.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Surface {
    Water,
    Floor,
    Side,
    Cap,
    Occluder,
}

/// The scene in one camera's frame.
struct Local {
    pipe_from_cam: Isometry3<f64>,
    cam_from_pipe_rot: UnitQuaternion<f64>,
    down: Vector3<f64>,
    floor_offset: f64,
    lamp: Vector3<f64>,
    lamp_axis: Vector3<f64>,
    occluders: Vec<(Vector3<f64>, f64)>,
}

fn local(scene: &PipeScene, cam_from_left: &Isometry3<f64>) -> Local {
    let cam_from_pipe = cam_from_left * scene.left_from_pipe;
    let down = cam_from_left.rotation * scene.down;
    let centre = cam_from_pipe.translation.vector;
    Local {
        pipe_from_cam: cam_from_pipe.inverse(),
        cam_from_pipe_rot: cam_from_pipe.rotation,
        down,
        floor_offset: down.dot(&centre) + scene.floor_below,
        lamp: cam_from_left * Point3::new(0.0, -0.2, 0.0).coords,
        lamp_axis: cam_from_left.rotation * Vector3::z(),
        occluders: scene.occluders.iter().map(|(c, r)| ((cam_from_left * Point3::from(*c)).coords, *r)).collect(),
    }
}

/// The nearest hit of the ray `s d` (s > 0): distance, surface, normal in the camera frame, floor point.
fn trace(scene: &PipeScene, l: &Local, d: &Vector3<f64>) -> (f64, Surface, Vector3<f64>) {
    let mut best = (f64::INFINITY, Surface::Water, Vector3::zeros());
    // The pipe, in its frame.
    let o = l.pipe_from_cam.translation.vector;
    let u = l.pipe_from_cam.rotation * d;
    let (r, h) = (scene.radius, scene.length / 2.0);
    let a = u.x * u.x + u.z * u.z;
    if a > 1e-15 {
        let b = o.x * u.x + o.z * u.z;
        let c = o.x * o.x + o.z * o.z - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let s = (-b - disc.sqrt()) / a;
            if s > 0.0 && (o.y + s * u.y).abs() <= h {
                let p = o + u * s;
                best = (s, Surface::Side, l.cam_from_pipe_rot * Vector3::new(p.x, 0.0, p.z) / r);
            }
        }
    }
    if u.y.abs() > 1e-15 {
        for end in [-h, h] {
            let s = (end - o.y) / u.y;
            if s > 0.0 && s < best.0 {
                let p = o + u * s;
                if p.x * p.x + p.z * p.z <= r * r {
                    best = (s, Surface::Cap, l.cam_from_pipe_rot * Vector3::new(0.0, end.signum(), 0.0));
                }
            }
        }
    }
    let dd = l.down.dot(d);
    if dd > 1e-9 {
        let s = l.floor_offset / dd;
        if s > 0.0 && s < best.0 {
            best = (s, Surface::Floor, -l.down);
        }
    }
    for (c, rad) in &l.occluders {
        let b = d.dot(c);
        let disc = b * b - (c.norm_squared() - rad * rad);
        if disc >= 0.0 {
            let s = b - disc.sqrt();
            if s > 0.0 && s < best.0 {
                best = (s, Surface::Occluder, (d * s - c) / *rad);
            }
        }
    }
    best
}

/// The sand's reflectance factor at a floor point (a smooth deterministic texture).
fn sand(p: &Vector3<f64>) -> f64 {
    0.82 + 0.08 * (7.3 * p.x + 2.0 * (3.1 * p.z).sin()).sin() + 0.06 * (17.0 * p.z + 5.0 * p.x).sin()
}

/// The radiance (0..255 before water) of the hit and the colour seen.
fn shade(scene: &PipeScene, l: &Local, d: &Vector3<f64>) -> ([f64; 3], Surface) {
    let (s, surf, n) = trace(scene, l, d);
    let p = d * s;
    let albedo = match surf {
        Surface::Side | Surface::Cap => scene.pipe_colour,
        Surface::Floor => {
            let k = sand(&p);
            [0.55 * k, 0.52 * k, 0.42 * k]
        }
        Surface::Occluder => [0.25, 0.25, 0.27],
        Surface::Water => return (scene.water.backscatter, surf),
    };
    let irradiance = match scene.lighting {
        Lighting::Day => 70.0 + 230.0 * (-l.down).dot(&n).max(0.0),
        Lighting::Night => {
            let to_lamp = l.lamp - p;
            let dist2 = to_lamp.norm_squared().max(1e-6);
            let dir = to_lamp / dist2.sqrt();
            let cone = (-dir).dot(&l.lamp_axis).max(0.0).powi(3);
            6.0 + 700.0 * cone * n.dot(&dir).max(0.0) / dist2
        }
    };
    let mut out = [0.0; 3];
    for k in 0..3 {
        let t = (-scene.water.attenuation[k] * s).exp();
        out[k] = albedo[k] * irradiance * t + scene.water.backscatter[k] * (1.0 - t);
    }
    (out, surf)
}

/// Renders the scene through one camera (`cam_from_left`: the identity for the left camera, `right_from_left`
/// for the right one): three planes (red, green, blue), 0..255 after noise.
pub fn render(table: &RayTable, cam_from_left: &Isometry3<f64>, scene: &PipeScene) -> [GreyImage; 3] {
    render_with_mask(table, cam_from_left, scene).0
}

/// [`render`], and the pixels whose centre sees an occluder (the arm's mask, as the paper projects the arm's
/// model; pixels next to them too, so that the mask covers the occluder's blended edge).
pub fn render_with_mask(
    table: &RayTable,
    cam_from_left: &Isometry3<f64>,
    scene: &PipeScene,
) -> ([GreyImage; 3], Vec<bool>) {
    let cam = table.camera();
    let (w, h) = (cam.width as usize, cam.height as usize);
    let l = local(scene, cam_from_left);
    let mut planes = [GreyImage::new(w, h, 0.0), GreyImage::new(w, h, 0.0), GreyImage::new(w, h, 0.0)];
    let mut surf = vec![Surface::Water; w * h];
    for (k, r) in table.rays.iter().enumerate() {
        let d = Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64);
        if d.norm_squared() == 0.0 {
            continue;
        }
        let (c, s) = shade(scene, &l, &d);
        surf[k] = s;
        for (p, v) in planes.iter_mut().zip(c) {
            p.data[k] = v as f32;
        }
    }
    // Area-filter the pixels on a boundary between surfaces.
    const N: usize = 4;
    for v in 0..h {
        for u in 0..w {
            let k = v * w + u;
            let s = surf[k];
            let edge = (u > 0 && surf[k - 1] != s)
                || (u + 1 < w && surf[k + 1] != s)
                || (v > 0 && surf[k - w] != s)
                || (v + 1 < h && surf[k + w] != s);
            if !edge {
                continue;
            }
            let mut acc = [0.0; 3];
            for j in 0..N {
                for i in 0..N {
                    let su = u as f64 - 0.5 + (i as f64 + 0.5) / N as f64;
                    let sv = v as f64 - 0.5 + (j as f64 + 0.5) / N as f64;
                    let d = table.ray(su, sv);
                    let (c, _) = shade(scene, &l, &d);
                    for (a, c) in acc.iter_mut().zip(c) {
                        *a += c;
                    }
                }
            }
            for (p, a) in planes.iter_mut().zip(acc) {
                p.data[k] = (a / (N * N) as f64) as f32;
            }
        }
    }
    let mut rng = Rng::new(scene.seed ^ 0x9e37_79b9_7f4a_7c15 ^ cam_from_left.translation.vector.x.to_bits());
    for p in planes.iter_mut() {
        for v in p.data.iter_mut() {
            *v = ((*v as f64 + scene.noise * rng.normal()).clamp(0.0, 255.0)) as f32;
        }
    }
    let mut mask = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let near = |x: usize, y: usize| surf[y * w + x] == Surface::Occluder;
            mask[v * w + u] = near(u, v)
                || (u > 0 && near(u - 1, v))
                || (u + 1 < w && near(u + 1, v))
                || (v > 0 && near(u, v - 1))
                || (v + 1 < h && near(u, v + 1));
        }
    }
    (planes, mask)
}

/// The left camera's frame `left_from_pipe` of a level pipe whose centre is `range` metres from the left camera
/// in the direction of the pixel-free angles `(azimuth, elevation)` off its axis (radians), its axis turned by
/// `yaw` radians about gravity from the camera's `x` axis; the rig pitched `pitch` below the horizon.
pub fn level_pipe(range: f64, azimuth: f64, elevation: f64, yaw: f64, pitch: f64) -> Isometry3<f64> {
    let down = down_in_pitched_cam(pitch);
    let forward = Vector3::new(0.0, -pitch.sin(), pitch.cos());
    let axis = Vector3::x() * yaw.cos() + forward * yaw.sin();
    let dir = Vector3::new(azimuth.tan(), elevation.tan(), 1.0).normalize();
    let centre = dir * range;
    let rot = pipe_rotation(&axis, &down, &Vector3::z()).unwrap_or_else(Rotation3::identity);
    Isometry3::from_parts(Translation3::from(centre), UnitQuaternion::from_rotation_matrix(&rot))
}

/// One frame of an approach sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceFrame {
    /// The pipe in the left camera's frame.
    pub left_from_pipe: Isometry3<f64>,
    /// The vehicle's motion since the previous frame, `cam_now_from_cam_before` (the identity for the first).
    pub motion: Isometry3<f64>,
    /// Whether the arm hides the pipe's ends in this frame.
    pub ends_hidden: bool,
}

/// An approach from 3 m to 0.8 m in `frames` frames (issue 14, item 3): the rig pitched down 20 degrees, its
/// axis on a point of the pipe 0.25 m from its centre towards one end (that end stays in view to the last
/// frame), with a slow sway (azimuth and elevation within 1 degree, heading within 2 degrees); `along_axis`:
/// the pipe seen along its axis (its heading 80 degrees from the camera's `x`), else across (10 degrees). The
/// arm hides the ends in a random `hidden_fraction` of the frames.
pub fn approach(frames: usize, along_axis: bool, hidden_fraction: f64, seed: u64) -> Vec<SequenceFrame> {
    let mut rng = Rng::new(seed);
    let yaw0 = if along_axis { 80f64 } else { 10.0 }.to_radians();
    // The aim point: towards the near end when seen along the axis.
    let aim = Vector3::new(0.0, if along_axis { -0.25 } else { 0.25 }, 0.0);
    let mut out: Vec<SequenceFrame> = Vec::with_capacity(frames);
    for k in 0..frames {
        let f = if frames > 1 { k as f64 / (frames - 1) as f64 } else { 0.0 };
        let range = 3.0 - 2.2 * f;
        let kf = k as f64;
        let az = 1f64.to_radians() * (0.1 * kf).sin();
        let el = 1f64.to_radians() * (0.07 * kf).sin();
        let yaw = yaw0 + 2f64.to_radians() * (0.05 * kf).sin();
        let level = level_pipe(range, az, el, yaw, SEED002_PITCH);
        // Move the pipe so that the aim point, not the centre, is where `level_pipe` put the centre.
        let shift = level.rotation * aim;
        let left_from_pipe =
            Isometry3::from_parts(Translation3::from(level.translation.vector - shift), level.rotation);
        let motion = match out.last() {
            Some(prev) => left_from_pipe * prev.left_from_pipe.inverse(),
            None => Isometry3::identity(),
        };
        out.push(SequenceFrame { left_from_pipe, motion, ends_hidden: rng.next_f64() < hidden_fraction });
    }
    out
}

/// The arm over both ends of the pipe: a sphere of radius `0.12 m` on each end's centre.
pub fn arm_over_ends(scene: &PipeScene) -> Vec<(Vector3<f64>, f64)> {
    scene.ends().iter().map(|e| (*e, 0.12)).collect()
}

/// What [`run_sequence`] measured on a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceStats {
    /// Frames.
    pub frames: usize,
    /// The first frame with a pose (the lock).
    pub locked_at: Option<usize>,
    /// Frames after the lock without a pose.
    pub missing_after_lock: usize,
    /// Per frame after the lock: axis error (degrees) and centre error (metres).
    pub errors: Vec<(f64, f64)>,
    /// The largest change of the reported pose between consecutive frames (the previous one carried by the
    /// vehicle's motion): metres and degrees.
    pub max_jump: (f64, f64),
    /// The frame of the largest positional jump.
    pub max_jump_at: usize,
    /// Frames whose measurement gave the axis only.
    pub axis_only: usize,
    /// Frames with the ends hidden that did not say "axis only" (a false end).
    pub hidden_not_axis_only: usize,
    /// Lines corrupted.
    pub corrupted: usize,
    /// Median time per stereo pair, milliseconds (the estimator's, renders excluded).
    pub median_ms: f64,
}

impl SequenceStats {
    /// The fraction of frames after the lock within `axis_deg` and `centre_m`.
    pub fn within(&self, axis_deg: f64, centre_m: f64) -> f64 {
        let n = self.errors.iter().filter(|(a, c)| *a <= axis_deg && *c <= centre_m).count();
        n as f64 / self.errors.len().max(1) as f64
    }
}

/// Renders `frames` by `lighting` through seed 002's rig and runs the tracking estimator at 10 Hz over them
/// (with the vehicle's motion when `use_motion`), the arm's mask given in the frames whose ends it hides; a
/// `corrupt` fraction of the detected contour lines is replaced by wrong ones (turned 3 to 15 degrees about
/// the pipe's middle or moved 15 to 60 pixels) before the trackers see them.
pub fn run_sequence(
    frames: &[SequenceFrame],
    lighting: Lighting,
    corrupt: f64,
    use_motion: bool,
    seed: u64,
) -> Result<SequenceStats> {
    use crate::pipe::{axis_angle, detect, PipeOptions};
    use crate::pipe_track::{PipeEstimator, TrackOptions};
    let rig = seed002_rig_cameras()?;
    let right_from_left = rig[1].cam_from_rig;
    let tables = [RayTable::new(&rig[0].camera), RayTable::new(&rig[1].camera)];
    let down = down_in_pitched_cam(SEED002_PITCH);
    let opts = PipeOptions::default();
    let mut est =
        PipeEstimator::new(rig.clone(), SEED002_RADIUS, SEED002_LENGTH, down, opts, Some(TrackOptions::seed002(10.0)));
    let mut rng = Rng::new(seed ^ 0x5eed);
    let mut stats = SequenceStats {
        frames: frames.len(),
        locked_at: None,
        missing_after_lock: 0,
        errors: vec![],
        max_jump: (0.0, 0.0),
        max_jump_at: 0,
        axis_only: 0,
        hidden_not_axis_only: 0,
        corrupted: 0,
        median_ms: 0.0,
    };
    let mut ms = vec![];
    let mut last: Option<Isometry3<f64>> = None;
    for (k, fr) in frames.iter().enumerate() {
        let mut scene = PipeScene::seed002(fr.left_from_pipe, down, lighting, seed * 1000 + k as u64);
        if fr.ends_hidden {
            scene.occluders = arm_over_ends(&scene);
        }
        let (l, lm) = render_with_mask(&tables[0], &Isometry3::identity(), &scene);
        let (r, rm) = render_with_mask(&tables[1], &right_from_left, &scene);
        let t0 = std::time::Instant::now();
        let hidden = [fr.ends_hidden.then_some(lm.as_slice()), fr.ends_hidden.then_some(rm.as_slice())];
        let mut views: Vec<_> =
            [(&l, 0), (&r, 1)].iter().map(|(img, i)| detect(&rig[*i].camera, img, hidden[*i], &opts)).collect();
        let spent = t0.elapsed();
        for v in views.iter_mut() {
            let centre = v.centre_ray.map(|d| Vector2::new(d.x / d.z, d.y / d.z));
            if let (Some(b), Some(q)) = (v.borders.as_mut(), centre) {
                for line in b.iter_mut() {
                    if rng.next_f64() >= corrupt {
                        continue;
                    }
                    stats.corrupted += 1;
                    let sign = if rng.next_f64() < 0.5 { -1.0 } else { 1.0 };
                    if rng.next_f64() < 0.5 {
                        // Turned about the line's point nearest the pipe's middle.
                        let n2 = Vector2::new(line.n.x, line.n.y);
                        let foot = q - n2 * (n2.dot(&q) + line.n.z);
                        let ang = sign * rng.uniform(3.0, 15.0).to_radians();
                        let m = Rotation3::from_axis_angle(&Vector3::z_axis(), ang);
                        let n3 = m * Vector3::new(n2.x, n2.y, 0.0);
                        line.n = Vector3::new(n3.x, n3.y, -(n3.x * foot.x + n3.y * foot.y));
                    } else {
                        line.n.z += sign * rng.uniform(15.0, 60.0) / 1564.0;
                    }
                }
            }
        }
        let f = est.frame_from_views(views, use_motion.then_some(&fr.motion), std::time::Instant::now() - spent);
        ms.push(f.ms);
        if f.axis_only {
            stats.axis_only += 1;
        }
        if fr.ends_hidden && f.found && !f.axis_only {
            stats.hidden_not_axis_only += 1;
        }
        match (f.cam_from_pipe, stats.locked_at) {
            (Some(p), _) => {
                if stats.locked_at.is_none() {
                    stats.locked_at = Some(k);
                }
                let a = axis_angle(&(p.rotation * Vector3::y()), &(fr.left_from_pipe.rotation * Vector3::y()));
                let c = (p.translation.vector - fr.left_from_pipe.translation.vector).norm();
                stats.errors.push((a.to_degrees(), c));
                if let Some(prev) = last {
                    // The reported pose against the previous one carried by the vehicle's motion.
                    let moved = fr.motion * prev;
                    let dj = (p.translation.vector - moved.translation.vector).norm();
                    let da = axis_angle(&(p.rotation * Vector3::y()), &(moved.rotation * Vector3::y())).to_degrees();
                    if dj > stats.max_jump.0 {
                        stats.max_jump_at = k;
                    }
                    stats.max_jump = (stats.max_jump.0.max(dj), stats.max_jump.1.max(da));
                }
                last = Some(p);
            }
            (None, Some(_)) => stats.missing_after_lock += 1,
            (None, None) => {}
        }
    }
    ms.sort_by(f64::total_cmp);
    stats.median_ms = ms.get(ms.len() / 2).copied().unwrap_or(0.0);
    Ok(stats)
}

/// The true contour lines of the pipe's side seen from a camera at `cam_from_pipe` (normalised coordinates,
/// `n . (x, y, 1) = 0`, the pipe on the positive side): the planes through the camera's centre tangent to the
/// infinite cylinder. `None` when the centre is inside the cylinder or on its axis's line.
pub fn contour_lines(cam_from_pipe: &Isometry3<f64>, radius: f64) -> Option<[Vector3<f64>; 2]> {
    let c = cam_from_pipe.translation.vector;
    let d = cam_from_pipe.rotation * Vector3::y();
    let cp = c - d * d.dot(&c);
    let dist = cp.norm();
    if !(dist > radius) {
        return None;
    }
    let e = cp / dist;
    let s = (1.0 - radius * radius / (dist * dist)).sqrt();
    let lines = [1.0, -1.0].map(|sign| {
        let n = e * (radius / dist) + d.cross(&e) * (sign * s);
        n / (n.x * n.x + n.y * n.y).sqrt()
    });
    Some(lines)
}
