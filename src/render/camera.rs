use crate::geometry::{Ray, Vec3};
use crate::scene::CameraDesc;

/// A pinhole perspective camera, ready to generate rays.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    origin: Vec3,
    /// Direction through the top-left corner of the image plane (at unit distance).
    corner: Vec3,
    /// Image-plane vector spanning the full width.
    horizontal: Vec3,
    /// Image-plane vector spanning the full height, pointing down.
    vertical: Vec3,
}

impl Camera {
    /// A camera for an image of `width × height` pixels.
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Self {
        let forward = (desc.look_at - desc.position).normalize_or(Vec3::NEG_Z);
        // An up vector parallel to the view direction would leave the frame undefined; pick any perpendicular.
        let mut right = forward.cross(desc.up).normalize_or_zero();
        if right == Vec3::ZERO {
            right = forward.any_orthonormal_vector();
        }
        let up = right.cross(forward);
        let half_h = (desc.vfov_degrees.to_radians() * 0.5).tan();
        let half_w = half_h * width as f32 / height as f32;
        Self {
            origin: desc.position,
            corner: forward - right * half_w + up * half_h,
            horizontal: right * (2.0 * half_w),
            vertical: -up * (2.0 * half_h),
        }
    }

    /// The ray through image coordinates `(s, t)` in `[0, 1]²`, `(0, 0)` the top-left corner. The direction is
    /// normalised, so hit distances are in scene units.
    #[inline]
    pub fn ray(&self, s: f32, t: f32) -> Ray {
        Ray::new(self.origin, (self.corner + self.horizontal * s + self.vertical * t).normalize())
    }
}
