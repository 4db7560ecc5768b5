//! Camera noise (`--camera-noise`): a 3×3 Gaussian blur of the colour image, then Gaussian
//! pixel noise on each channel and Gaussian depth noise growing with distance, all drawn from
//! a seeded ChaCha8 stream so a noisy run is repeatable.

use crate::sim::camera::RgbdFrame;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Noise levels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CameraNoise {
    /// Standard deviation of the pixel noise (sRGB units).
    pub pixel_sigma: f32,
    /// Depth noise: σ = `depth_sigma` + `depth_sigma_per_m2` · z² (m), after Kinect-style sensors.
    pub depth_sigma: f32,
    pub depth_sigma_per_m2: f32,
    /// Whether to blur before adding noise.
    pub blur: bool,
}

impl Default for CameraNoise {
    /// The `--camera-noise` levels: σ 6 per channel, 1.5 mm + 1.5 mm/m² depth, blur on.
    fn default() -> Self {
        CameraNoise {
            pixel_sigma: 6.0,
            depth_sigma: 0.0015,
            depth_sigma_per_m2: 0.0015,
            blur: true,
        }
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f32 {
    // Box-Muller.
    let u1: f32 = rng.gen_range(f32::EPSILON..1.0);
    let u2: f32 = rng.gen_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// A noisy copy of `frame`.
pub fn add_noise(frame: &RgbdFrame, noise: &CameraNoise, seed: u64) -> RgbdFrame {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x006e_6f69_7365);
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let src = frame.rgb.as_raw();
    let mut out = src.clone();
    if noise.blur && w >= 3 && h >= 3 {
        const K: [[u32; 3]; 3] = [[1, 2, 1], [2, 4, 2], [1, 2, 1]];
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                for ch in 0..3 {
                    let mut acc = 0u32;
                    for (dy, row) in K.iter().enumerate() {
                        for (dx, k) in row.iter().enumerate() {
                            acc += k * src[((y + dy - 1) * w + (x + dx - 1)) * 3 + ch] as u32;
                        }
                    }
                    out[(y * w + x) * 3 + ch] = ((acc + 8) / 16) as u8;
                }
            }
        }
    }
    if noise.pixel_sigma > 0.0 {
        for v in out.iter_mut() {
            *v = (*v as f32 + noise.pixel_sigma * gauss(&mut rng)).round().clamp(0.0, 255.0) as u8;
        }
    }
    let depth = frame
        .depth
        .iter()
        .map(|&d| {
            if d > 0.0 {
                (d + (noise.depth_sigma + noise.depth_sigma_per_m2 * d * d) * gauss(&mut rng))
                    .max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let rgb =
        image::RgbImage::from_raw(w as u32, h as u32, out).unwrap_or_else(|| frame.rgb.clone());
    RgbdFrame { rgb, depth }
}
