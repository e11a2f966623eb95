//! Image loading with checks: any supported format and bit depth to a grey `f32` image on the 8-bit scale.
//!
//! PNG, JPEG, GIF, BMP and TIFF; grey or colour; 8 or 16 bit. Colour is converted with Rec. 601 luma weights;
//! 16-bit values are divided by 257 so that every image is on the 0..255 scale. Images larger than
//! [`MAX_PIXELS`] (or a side above [`MAX_SIDE`]) are refused before decoding, so a corrupt or hostile header
//! cannot make us allocate gigabytes.
//!
//! [`load_rgb_planes`] keeps the colour as three planes on the same scale.
//!
//! [`load_grey_any`] keeps the bytes of an 8-bit grey file as a [`GreyImage8`] (for the `u8` remap of
//! [`crate::rectify`]) and converts every other kind as [`load_grey`] does.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageReader};

use crate::error::{Error, Result};

/// Largest image side accepted, in pixels.
pub const MAX_SIDE: u32 = 20_000;
/// Largest image accepted, in pixels.
pub const MAX_PIXELS: u64 = 100_000_000;
/// Extensions of the files a folder scan picks up (lower case).
pub const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "gif", "bmp", "tif", "tiff"];

/// A grey image, row-major, values on the 0..255 scale.
#[derive(Clone, Debug, PartialEq)]
pub struct GreyImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major values.
    pub data: Vec<f32>,
}

impl GreyImage {
    /// An image filled with one value.
    pub fn new(width: usize, height: usize, value: f32) -> Self {
        Self { width, height, data: vec![value; width * height] }
    }
    /// The value at column `x`, row `y` (no bounds check beyond the slice's).
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }
    /// The value at `(x, y)` with coordinates clamped to the image.
    #[inline]
    pub fn at_clamped(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.width + x]
    }
    /// Bilinear interpolation at a pixel coordinate (pixel centres at integers), clamped at the borders.
    #[inline]
    pub fn bilinear(&self, u: f64, v: f64) -> f64 {
        let x0 = u.floor();
        let y0 = v.floor();
        let fx = u - x0;
        let fy = v - y0;
        let (x0, y0) = (x0 as isize, y0 as isize);
        let (a, b, c, d) = if x0 >= 0 && y0 >= 0 && x0 + 1 < self.width as isize && y0 + 1 < self.height as isize {
            // Inside: the four pixels without clamping.
            let i = y0 as usize * self.width + x0 as usize;
            let (r0, r1) = (&self.data[i..i + 2], &self.data[i + self.width..i + self.width + 2]);
            (r0[0], r0[1], r1[0], r1[1])
        } else {
            (
                self.at_clamped(x0, y0),
                self.at_clamped(x0 + 1, y0),
                self.at_clamped(x0, y0 + 1),
                self.at_clamped(x0 + 1, y0 + 1),
            )
        };
        let (a, b, c, d) = (a as f64, b as f64, c as f64, d as f64);
        (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy
    }
}

/// An 8-bit grey image, row-major: the pixels of an 8-bit grey file as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct GreyImage8 {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major values.
    pub data: Vec<u8>,
}

impl GreyImage8 {
    /// An image filled with one value.
    pub fn new(width: usize, height: usize, value: u8) -> Self {
        Self { width, height, data: vec![value; width * height] }
    }
    /// The value at column `x`, row `y` (no bounds check beyond the slice's).
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.data[y * self.width + x]
    }
    /// The same image on the `f32` 0..255 scale (exact).
    pub fn to_f32(&self) -> GreyImage {
        GreyImage { width: self.width, height: self.height, data: self.data.iter().map(|&v| v as f32).collect() }
    }
    /// An `f32` image's values rounded (half away from zero) and clamped to 0..255, as [`save_grey_png`] writes
    /// them (NaN gives 0).
    pub fn from_f32(img: &GreyImage) -> Self {
        Self { width: img.width, height: img.height, data: img.data.iter().map(|&v| to_u8(v)).collect() }
    }
}

/// A value rounded half away from zero and clamped to 0..255 (NaN gives 0): `round(v).clamp(0, 255)`, computed as
/// `floor(c) + (frac(c) >= 0.5)` of the clamped `c` (exact: `c - floor(c)` is), without `f32::round`, which the
/// x86-64 baseline calls from libm for every pixel.
#[inline]
fn to_u8(v: f32) -> u8 {
    // `max` drops NaN (`clamp` would keep it).
    #[allow(clippy::manual_clamp)]
    let c = v.max(0.0).min(255.0);
    // SAFETY: c is finite and in [0, 255] (clamped above), so it converts exactly (a plain `as` saturates, which
    // does not vectorise).
    let t: i32 = unsafe { c.to_int_unchecked() };
    (t + i32::from(c - t as f32 >= 0.5)) as u8
}

/// A grey image as [`load_grey_any`] reads it.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyGrey {
    /// An 8-bit grey file's pixels, as stored.
    U8(GreyImage8),
    /// Any other file (colour, 16-bit, ...), converted as [`load_grey`] does.
    F32(GreyImage),
}

/// Reads an image file into a grey image, with a clear error naming the file.
pub fn load_grey(path: &Path) -> Result<GreyImage> {
    Ok(to_grey(&decode(path)?))
}

/// Reads an image file into its red, green and blue planes on the 0..255 scale (a grey file gives three equal
/// planes), with the checks and errors of [`load_grey`]. For estimators that segment by colour (seed 003's LEDs).
pub fn load_rgb_planes(path: &Path) -> Result<[GreyImage; 3]> {
    let img = decode(path)?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let rgb = img.to_rgb32f();
    let mut planes = [0usize, 1, 2].map(|_| GreyImage { width, height, data: Vec::with_capacity(width * height) });
    for p in rgb.pixels() {
        for (plane, v) in planes.iter_mut().zip(p.0) {
            plane.data.push(255.0 * v);
        }
    }
    Ok(planes)
}

/// Reads an image file, keeping an 8-bit grey file's bytes ([`AnyGrey::U8`]); every other kind is converted as
/// [`load_grey`] does ([`AnyGrey::F32`]). Same checks and errors as [`load_grey`].
pub fn load_grey_any(path: &Path) -> Result<AnyGrey> {
    Ok(match decode(path)? {
        DynamicImage::ImageLuma8(g) => {
            let (width, height) = (g.width() as usize, g.height() as usize);
            AnyGrey::U8(GreyImage8 { width, height, data: g.into_raw() })
        }
        other => AnyGrey::F32(to_grey(&other)),
    })
}

/// Decodes an image file after the checks of [`load_grey`].
fn decode(path: &Path) -> Result<DynamicImage> {
    let err = |reason: String| Error::Image { path: path.to_path_buf(), reason };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len == 0 {
        return Err(err("empty file (0 bytes)".into()));
    }
    let reader =
        ImageReader::new(BufReader::new(file)).with_guessed_format().map_err(|e| err(format!("cannot read: {e}")))?;
    let Some(format) = reader.format() else {
        return Err(err("not an image in a supported format (PNG, JPEG, GIF, BMP, TIFF)".into()));
    };
    // The header alone first: refuse absurd sizes before anything is allocated.
    let (w, h) = reader.into_dimensions().map_err(|e| err(format!("cannot read the image header: {e}")))?;
    if w == 0 || h == 0 {
        return Err(err(format!("image has no pixels ({w}x{h})")));
    }
    if w > MAX_SIDE || h > MAX_SIDE || (w as u64) * (h as u64) > MAX_PIXELS {
        return Err(err(format!(
            "image header claims {w}x{h} pixels, more than the limit of {MAX_SIDE} per side and {MAX_PIXELS} in all"
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if format == image::ImageFormat::Jpeg && !jpeg_is_complete(&bytes) {
        return Err(err("truncated JPEG: the image data ends before its end marker".into()));
    }
    let mut reader = ImageReader::with_format(std::io::Cursor::new(&bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(MAX_PIXELS * 8);
    reader.limits(limits);
    reader.decode().map_err(|e| err(format!("cannot decode: {e}")))
}

/// Whether a JPEG stream reaches its end-of-image marker after the main image's scan data. Decoders fill a
/// truncated JPEG with grey silently; a detector would then work on half an image.
pub fn jpeg_is_complete(bytes: &[u8]) -> bool {
    // Walk the marker segments from the start-of-image marker, skipping each segment by its length (so embedded
    // thumbnails in APPn segments are skipped whole), up to the first start-of-scan.
    if bytes.len() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8 {
        return false;
    }
    let mut i = 2;
    let mut in_scan = false;
    while i + 1 < bytes.len() {
        if !in_scan {
            if bytes[i] != 0xFF {
                return false;
            }
            let marker = bytes[i + 1];
            match marker {
                0xFF => i += 1, // fill byte
                0xD9 => return true,
                0x01 | 0xD0..=0xD7 => i += 2,
                _ => {
                    if i + 3 >= bytes.len() {
                        return false;
                    }
                    let len = u16::from_be_bytes([bytes[i + 2], bytes[i + 3]]) as usize;
                    i += 2 + len;
                    if marker == 0xDA {
                        in_scan = true;
                    }
                }
            }
        } else {
            // Entropy-coded data: 0xFF 0x00 is a stuffed byte, 0xFF 0xD0..D7 a restart marker; any other marker
            // ends the scan (another segment, or the end of the image).
            if bytes[i] == 0xFF {
                let m = bytes[i + 1];
                if m == 0x00 || (0xD0..=0xD7).contains(&m) || m == 0xFF {
                    i += if m == 0xFF { 1 } else { 2 };
                } else {
                    in_scan = false;
                }
            } else {
                i += 1;
            }
        }
    }
    false
}

/// Converts a decoded image of any colour type to grey on the 0..255 scale.
pub fn to_grey(img: &DynamicImage) -> GreyImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let data: Vec<f32> = match img {
        DynamicImage::ImageLuma8(g) => g.as_raw().iter().map(|&v| v as f32).collect(),
        DynamicImage::ImageLuma16(g) => g.as_raw().iter().map(|&v| v as f32 / 257.0).collect(),
        DynamicImage::ImageLumaA8(_) | DynamicImage::ImageRgb8(_) | DynamicImage::ImageRgba8(_) => {
            let rgb = img.to_rgb8();
            rgb.pixels().map(|p| luma(p.0[0] as f32, p.0[1] as f32, p.0[2] as f32)).collect()
        }
        _ => {
            let rgb = img.to_rgb32f();
            rgb.pixels().map(|p| 255.0 * luma(p.0[0], p.0[1], p.0[2])).collect()
        }
    };
    GreyImage { width: w, height: h, data }
}

#[inline]
fn luma(r: f32, g: f32, b: f32) -> f32 {
    0.299 * r + 0.587 * g + 0.114 * b
}

/// The image files named by the arguments: files as given, folders scanned (not recursively) for files with an
/// image extension, sorted by name. An empty folder is an error naming it.
pub fn collect_image_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for input in inputs {
        let meta = std::fs::metadata(input).map_err(|e| Error::io(input, e))?;
        if meta.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|e| Error::io(input, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && has_image_extension(p))
                .collect();
            if found.is_empty() {
                return Err(Error::NoInput {
                    path: input.clone(),
                    reason: format!("folder holds no image files ({})", IMAGE_EXTENSIONS.join(", ")),
                });
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(input.clone());
        }
    }
    Ok(out)
}

/// Whether the path has one of [`IMAGE_EXTENSIONS`] (any case).
pub fn has_image_extension(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .map(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        .unwrap_or(false)
}

/// Writes a grey image as an 8-bit PNG, atomically (values rounded and clamped to 0..255).
pub fn save_grey_png(path: &Path, img: &GreyImage) -> Result<()> {
    let bytes: Vec<u8> = img.data.iter().map(|&v| to_u8(v)).collect();
    save_png8(path, img.width, img.height, &bytes)
}

/// Writes an 8-bit grey image as a PNG, atomically.
pub fn save_grey8_png(path: &Path, img: &GreyImage8) -> Result<()> {
    save_png8(path, img.width, img.height, &img.data)
}

/// Writes three planes (red, green, blue, of one size) as an 8-bit RGB PNG, atomically (values rounded and
/// clamped to 0..255).
pub fn save_rgb_png(path: &Path, planes: &[GreyImage; 3]) -> Result<()> {
    let (w, h) = (planes[0].width, planes[0].height);
    if planes.iter().any(|p| p.width != w || p.height != h || p.data.len() != w * h) {
        return Err(Error::Image { path: path.to_path_buf(), reason: "the three planes differ in size".into() });
    }
    let mut bytes = Vec::with_capacity(3 * w * h);
    for i in 0..w * h {
        bytes.extend(planes.iter().map(|p| to_u8(p.data[i])));
    }
    encode_png(path, w, h, &bytes, image::ExtendedColorType::Rgb8, 3)
}

fn save_png8(path: &Path, width: usize, height: usize, bytes: &[u8]) -> Result<()> {
    encode_png(path, width, height, bytes, image::ExtendedColorType::L8, 1)
}

fn encode_png(
    path: &Path,
    width: usize,
    height: usize,
    bytes: &[u8],
    colour: image::ExtendedColorType,
    channels: usize,
) -> Result<()> {
    use image::ImageEncoder;
    let err = |reason: String| Error::Image { path: path.to_path_buf(), reason };
    let (w, h) = (u32::try_from(width), u32::try_from(height));
    let (Ok(w), Ok(h)) = (w, h) else { return Err(err("image too large to write".into())) };
    if width.checked_mul(height).and_then(|n| n.checked_mul(channels)) != Some(bytes.len()) {
        return Err(err("pixel count does not match the size".into()));
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(bytes, w, h, colour)
        .map_err(|e| err(format!("cannot encode PNG: {e}")))?;
    crate::fsutil::write_atomic(path, &png)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three planes written as an RGB PNG read back as the same planes (rounded), and as grey by Rec. 601.
    #[test]
    fn rgb_planes_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rgb.png");
        let plane = |f: fn(usize) -> f32| GreyImage { width: 3, height: 2, data: (0..6).map(f).collect() };
        let planes = [plane(|i| 10.0 * i as f32), plane(|i| 200.0 - 7.4 * i as f32), plane(|i| (i * i) as f32)];
        save_rgb_png(&path, &planes).unwrap();
        let back = load_rgb_planes(&path).unwrap();
        for (a, b) in planes.iter().zip(&back) {
            for (x, y) in a.data.iter().zip(&b.data) {
                assert!((x.round() - y).abs() < 1e-3, "{x} vs {y}");
            }
        }
        let grey = load_grey(&path).unwrap();
        let want = 0.299 * back[0].data[4] + 0.587 * back[1].data[4] + 0.114 * back[2].data[4];
        assert!((grey.data[4] - want).abs() < 1e-3);
        let odd = [plane(|_| 0.0), plane(|_| 0.0), GreyImage::new(2, 2, 0.0)];
        assert!(save_rgb_png(&dir.path().join("odd.png"), &odd).is_err());
    }

    #[test]
    fn to_u8_is_round_then_clamp() {
        let mut rng = crate::rng::Rng::new(3);
        let specials = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.5,
            -0.49999997,
            0.0,
            0.49999997,
            0.5,
            1.5,
            2.5,
            254.49998,
            254.5,
            254.50002,
            255.0,
            255.49998,
            255.5,
            300.0,
            -1e30,
            1e30,
        ];
        let randoms = (0..100_000).map(|_| rng.uniform(-10.0, 270.0) as f32);
        let halves = (0..600).map(|i| i as f32 * 0.5 - 20.0);
        for v in specials.into_iter().chain(randoms).chain(halves) {
            let want = if v.is_nan() { 0 } else { v.round().clamp(0.0, 255.0) as u8 };
            assert_eq!(to_u8(v), want, "{v}");
        }
    }
}
