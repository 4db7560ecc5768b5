//! Cameras as scene data, and what a real RGB-D camera hands its reader: a colour image, a
//! depth image, the intrinsics and the pose.
//!
//! Frames follow ROS's optical convention: x right, y down, z forward (the viewing direction).
//! A pixel `(u, v)` (column, row, pixel centres at integers) sees the ray through
//! `((u − cx)/fx, (v − cy)/fy, 1)`. Depth is the distance along z in metres; 0 means no return.

use super::SimError;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics (pixels).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// The point in the camera frame seen at pixel `(u, v)` with depth `z`.
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> Point3<f64> {
        Point3::new((u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z)
    }

    /// The pixel `(u, v)` a camera-frame point projects to (None behind the camera).
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        (p.z > 1e-9).then(|| (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The same camera with the image scaled by `factor` (for size-capped uploads).
    pub fn scaled(&self, factor: f64) -> Intrinsics {
        Intrinsics {
            width: ((self.width as f64 * factor).round() as u32).max(1),
            height: ((self.height as f64 * factor).round() as u32).max(1),
            fx: self.fx * factor,
            fy: self.fy * factor,
            cx: (self.cx + 0.5) * factor - 0.5,
            cy: (self.cy + 0.5) * factor - 0.5,
        }
    }
}

/// What a camera is fixed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mount {
    /// Fixed in the world frame.
    World,
    /// On the Panda's hand (`panda_hand`), moving with it.
    Hand,
}

/// A camera in a scene file (`[[cameras]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraSpec {
    /// Name; also the ROS topic part (`/camera/NAME/...`) and the frame `camera_NAME_optical`.
    pub name: String,
    pub mount: Mount,
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Optical centre in the mount's frame (m).
    pub position: [f64; 3],
    /// A point the optical axis passes through, in the mount's frame.
    pub look_at: [f64; 3],
    /// The direction that appears "up" in the image, in the mount's frame.
    pub up: [f64; 3],
    /// Nearest distance rendered (m).
    #[serde(default = "default_near")]
    pub near: f64,
    /// Farthest distance with a depth return (m).
    #[serde(default = "default_far")]
    pub far: f64,
}

fn default_near() -> f64 {
    0.02
}

fn default_far() -> f64 {
    6.0
}

impl CameraSpec {
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        }
    }

    /// Pose of the optical frame in the mount's frame.
    pub fn pose_in_mount(&self) -> Result<Isometry3<f64>, SimError> {
        let bad = |message: &str| SimError::Data {
            what: format!("camera {}", self.name),
            message: message.to_string(),
        };
        let eye = Vector3::from(self.position);
        let z = Vector3::from(self.look_at) - eye;
        if z.norm() < 1e-9 {
            return Err(bad("look_at equals position"));
        }
        let z = z.normalize();
        let x = z.cross(&Vector3::from(self.up));
        if x.norm() < 1e-9 {
            return Err(bad("up is parallel to the viewing direction"));
        }
        let x = x.normalize();
        let y = z.cross(&x);
        let rot = Rotation3::from_basis_unchecked(&[x, y, z]);
        Ok(Isometry3::from_parts(
            Translation3::from(eye),
            UnitQuaternion::from_rotation_matrix(&rot),
        ))
    }

    /// Checks the numbers.
    pub fn check(&self) -> Result<(), SimError> {
        let bad =
            |message: String| SimError::Data { what: format!("camera {}", self.name), message };
        if self.width == 0 || self.height == 0 || self.width > 8192 || self.height > 8192 {
            return Err(bad(format!(
                "image size {}x{} is not in 1..=8192",
                self.width, self.height
            )));
        }
        if !(self.fx > 0.0 && self.fy > 0.0 && self.fx.is_finite() && self.fy.is_finite()) {
            return Err(bad("fx and fy must be positive".into()));
        }
        if !(self.near > 0.0 && self.far > self.near) {
            return Err(bad("needs 0 < near < far".into()));
        }
        self.pose_in_mount().map(|_| ())
    }
}

/// A camera at one moment: intrinsics and pose in the world (world ← optical frame).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraView {
    pub name: String,
    pub intrinsics: Intrinsics,
    pub pose: Isometry3<f64>,
}

/// One RGB-D frame.
#[derive(Clone, Debug)]
pub struct RgbdFrame {
    pub rgb: image::RgbImage,
    /// Row-major depth (m along the optical axis), 0 where nothing was hit.
    pub depth: Vec<f32>,
}

impl RgbdFrame {
    pub fn width(&self) -> u32 {
        self.rgb.width()
    }

    pub fn height(&self) -> u32 {
        self.rgb.height()
    }

    /// Depth at pixel `(u, v)` (0 = none).
    pub fn depth_at(&self, u: u32, v: u32) -> f32 {
        self.depth.get((v * self.rgb.width() + u) as usize).copied().unwrap_or(0.0)
    }

    /// The depth image as 16-bit millimetres (0 = none), as ROS's `16UC1`.
    pub fn depth_mm(&self) -> image::ImageBuffer<image::Luma<u16>, Vec<u16>> {
        let data = self.depth.iter().map(|&d| (d * 1000.0).round().clamp(0.0, 65535.0) as u16);
        image::ImageBuffer::from_raw(self.rgb.width(), self.rgb.height(), data.collect())
            .unwrap_or_else(|| image::ImageBuffer::new(self.rgb.width(), self.rgb.height()))
    }
}

/// PNG bytes of an RGB image.
pub fn png_bytes(img: &image::RgbImage) -> Result<Vec<u8>, SimError> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| SimError::Data { what: "PNG".into(), message: e.to_string() })?;
    Ok(out.into_inner())
}

/// The cameras of a scene that names none: an overview of the table from the front right, and
/// one on the hand looking along the fingers.
pub fn default_cameras() -> Vec<CameraSpec> {
    vec![
        CameraSpec {
            name: "overview".into(),
            mount: Mount::World,
            width: 640,
            height: 480,
            fx: 560.0,
            fy: 560.0,
            cx: 319.5,
            cy: 239.5,
            position: [1.1, -0.55, 0.85],
            look_at: [0.45, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            near: default_near(),
            far: default_far(),
        },
        CameraSpec {
            name: "hand".into(),
            mount: Mount::Hand,
            width: 640,
            height: 480,
            fx: 380.0,
            fy: 380.0,
            cx: 319.5,
            cy: 239.5,
            position: [0.065, 0.0, 0.03],
            look_at: [0.065, 0.0, 1.0],
            up: [1.0, 0.0, 0.0],
            near: default_near(),
            far: default_far(),
        },
    ]
}
