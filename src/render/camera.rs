use crate::geometry::{Ray, Vec3};
use crate::scene::CameraDesc;

/// A pinhole perspective camera, ready to generate rays (Mitsuba's `perspective` sensor without lens).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    origin: Vec3,
    /// Direction through the top-left corner of the image plane (at unit distance).
    corner: Vec3,
    /// Image-plane vector spanning the full width.
    horizontal: Vec3,
    /// Image-plane vector spanning the full height, pointing down.
    vertical: Vec3,
    /// Unit view direction.
    forward: Vec3,
    near_clip: f32,
    far_clip: f32,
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
        if desc.mirrored {
            right = -right;
        }
        let half_h = (desc.vfov_degrees.to_radians() * 0.5).tan();
        let half_w = half_h * width as f32 / height as f32;
        Self {
            origin: desc.position,
            corner: forward - right * half_w + up * half_h,
            horizontal: right * (2.0 * half_w),
            vertical: -up * (2.0 * half_h),
            forward,
            near_clip: desc.near_clip,
            far_clip: desc.far_clip,
        }
    }

    /// The ray through image coordinates `(s, t)` in `[0, 1]²`, `(0, 0)` the top-left corner. The direction is
    /// normalised, so hit distances are in scene units.
    #[inline]
    pub fn ray(&self, s: f32, t: f32) -> Ray {
        Ray::new(self.origin, self.direction(s, t))
    }

    /// The unit direction of [`Camera::ray`].
    #[inline]
    fn direction(&self, s: f32, t: f32) -> Vec3 {
        (self.corner + self.horizontal * s + self.vertical * t).normalize()
    }

    /// The ray through `(s, t)` clipped to the near and far planes as Mitsuba's perspective sensor does: the
    /// origin moved forward to the near plane, and the largest `t` at which the far plane is reached.
    #[inline]
    pub fn clipped_ray(&self, s: f32, t: f32) -> (Ray, f32) {
        let dir = self.direction(s, t);
        if self.near_clip == 0.0 && self.far_clip == f32::INFINITY {
            return (Ray::new(self.origin, dir), f32::INFINITY);
        }
        // The ray's constants (reciprocals, shear) are made once, for the moved origin.
        let inv_z = 1.0 / dir.dot(self.forward);
        let (near_t, far_t) = (self.near_clip * inv_z, self.far_clip * inv_z);
        (Ray::new(self.origin + dir * near_t, dir), far_t - near_t)
    }
}
