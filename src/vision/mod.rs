//! Perception from pixels: what a real RGB-D camera gives (a colour image, a depth image, the
//! intrinsics and the pose) in, PDDL atoms out, through the scene's perception mapping.
//!
//! The reader segments by colour (the scene's [`Appearance`](crate::sim::appearance::Appearance)),
//! back-projects the labelled pixels with depth and intrinsics into table coordinates, and
//! measures platforms (top height and extent), cubes (top face, centre, the side facing up) and
//! black dots (which face carries one). It never sees the physics world: no object ids, no
//! segmentation buffer, no poses (`tests/architecture.rs` keeps this module away from
//! `sim::world`, `sim::perception`, `sim::render` and rapier).

pub mod compare;
pub mod kitchen;
pub mod look;
pub mod model;
pub mod noise;
pub mod problem;
pub mod reader;
pub mod segment;
pub mod vlm;

pub use compare::Comparison;
pub use model::SceneModel;
pub use noise::{add_noise, CameraNoise};
pub use reader::{
    perceive, perceive_with_odometry, read_frame, read_frame_with_odometry, CubeSeen, Perceived,
    PlatformSeen,
};

/// Errors of the pixel reader.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    #[error("image is {image_w}x{image_h} but the camera is {cam_w}x{cam_h}")]
    SizeMismatch { image_w: u32, image_h: u32, cam_w: u32, cam_h: u32 },
    #[error("depth image has {got} values, expected {expected}")]
    DepthSize { got: usize, expected: usize },
    #[error("scene {scene}: {message}")]
    Scene { scene: String, message: String },
    #[error("{reader} could not read the image: {message}")]
    Reader { reader: String, message: String },
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
}
