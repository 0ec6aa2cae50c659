use crate::bsdf::square_to_uniform_disk_concentric;
use crate::geometry::{Ray, Vec3};
use crate::scene::{CameraDesc, Projection};
use glam::Vec2;

/// A camera, ready to generate rays: Mitsuba's `perspective` sensor (a pinhole), its `thinlens` when the
/// aperture is above 0, or its `orthographic`.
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
    /// The lens plane's axes (unit, perpendicular to `forward`), scaled by the aperture's radius: zero for a
    /// pinhole.
    lens_x: Vec3,
    lens_y: Vec3,
    focus_distance: f32,
    /// An orthographic camera's rays, which replace the perspective ones.
    orthographic: Option<Orthographic>,
}

/// Parallel rays from a rectangle on the near plane.
#[derive(Clone, Copy, Debug)]
struct Orthographic {
    /// The origin of the ray through the image's top-left corner.
    corner: Vec3,
    /// From the left edge to the right one.
    horizontal: Vec3,
    /// From the top edge to the bottom one.
    vertical: Vec3,
    /// Unit direction of every ray.
    dir: Vec3,
    /// Where the far plane is reached.
    t_max: f32,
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
        let (lens_x, lens_y) = (right * desc.aperture_radius, up * desc.aperture_radius);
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
            lens_x,
            lens_y,
            focus_distance: desc.focus_distance,
            orthographic: match desc.projection {
                Projection::Perspective => None,
                Projection::Orthographic { x, y, z } => {
                    // Mitsuba's sample-to-camera map: x = 1 − 2s, y = (1 − 2t) / aspect, on the plane z = near.
                    let y = y * (height as f32 / width as f32);
                    Some(Orthographic {
                        corner: desc.position + x + y + z * desc.near_clip,
                        horizontal: -2.0 * x,
                        vertical: -2.0 * y,
                        dir: z.normalize_or(Vec3::Z),
                        t_max: desc.far_clip - desc.near_clip,
                    })
                }
            },
        }
    }

    /// Whether the camera has a lens (an aperture above 0), so that its rays need a lens sample.
    #[inline]
    pub fn has_lens(&self) -> bool {
        self.lens_x != Vec3::ZERO
    }

    /// The ray through image coordinates `(s, t)` in `[0, 1]²`, `(0, 0)` the top-left corner. The direction is
    /// normalised, so hit distances are in scene units.
    #[inline]
    pub fn ray(&self, s: f32, t: f32) -> Ray {
        if let Some(o) = &self.orthographic {
            return Ray::new(o.corner + o.horizontal * s + o.vertical * t, o.dir);
        }
        Ray::new(self.origin, self.direction(s, t))
    }

    /// The unit direction of [`Camera::ray`].
    #[inline]
    fn direction(&self, s: f32, t: f32) -> Vec3 {
        (self.corner + self.horizontal * s + self.vertical * t).normalize()
    }

    /// The ray through `(s, t)` clipped to the near and far planes as Mitsuba's perspective sensor does: the
    /// origin moved forward to the near plane, and the largest `t` at which the far plane is reached (for an
    /// orthographic camera, its ray from the near plane and `far_clip − near_clip`, as Mitsuba's).
    #[inline]
    pub fn clipped_ray(&self, s: f32, t: f32) -> (Ray, f32) {
        if let Some(o) = &self.orthographic {
            return (self.ray(s, t), o.t_max);
        }
        let dir = self.direction(s, t);
        if self.near_clip == 0.0 && self.far_clip == f32::INFINITY {
            return (Ray::new(self.origin, dir), f32::INFINITY);
        }
        // The ray's constants (reciprocals, shear) are made once, for the moved origin.
        let inv_z = 1.0 / dir.dot(self.forward);
        let (near_t, far_t) = (self.near_clip * inv_z, self.far_clip * inv_z);
        (Ray::new(self.origin + dir * near_t, dir), far_t - near_t)
    }

    /// True for a pinhole: perspective, without an aperture (the camera [`Camera::connect`] can join).
    #[inline]
    pub fn is_pinhole(&self) -> bool {
        self.orthographic.is_none() && !self.has_lens()
    }

    /// Where the pinhole camera sees point `p`, for joining a light path to it (Mitsuba's perspective
    /// `sample_direction`): the image coordinates `(s, t)` in `[0, 1]²` and the importance the camera sends
    /// towards `p`, `1 / (A · cos³θ · d²)` (A the image's area on the plane at unit distance, θ the angle from
    /// the view axis, d the distance; the camera's cosine is included, as in Mitsuba, so a surface's own cosine
    /// is all that remains). `None` outside the image, before the near or beyond the far clip plane, and for
    /// cameras that are not pinholes.
    #[inline]
    pub fn connect(&self, p: Vec3) -> Option<(Vec2, f32)> {
        let d = p - self.origin;
        let z = d.dot(self.forward);
        if !(z >= self.near_clip && z <= self.far_clip) {
            return None;
        }
        let dist2 = d.length_squared();
        self.connect_direction(d / dist2.sqrt()).map(|(st, importance)| (st, importance / dist2))
    }

    /// [`Camera::connect`] for a point infinitely far in unit direction `dir` (clip planes aside): the
    /// importance towards it without the distance's `1 / d²`, which a density over directions cancels.
    #[inline]
    pub fn connect_direction(&self, dir: Vec3) -> Option<(Vec2, f32)> {
        if !self.is_pinhole() {
            return None;
        }
        let cos = dir.dot(self.forward);
        if cos.is_nan() || cos <= 0.0 {
            return None;
        }
        let q = dir / cos - self.corner;
        let (h2, v2) = (self.horizontal.length_squared(), self.vertical.length_squared());
        let st = Vec2::new(q.dot(self.horizontal) / h2, q.dot(self.vertical) / v2);
        if !((0.0..=1.0).contains(&st.x) && (0.0..=1.0).contains(&st.y)) {
            return None;
        }
        let area = (h2 * v2).sqrt();
        Some((st, 1.0 / (area * cos * cos * cos)))
    }

    /// The camera's position (a pinhole's).
    #[inline]
    pub fn position(&self) -> Vec3 {
        self.origin
    }

    /// The ray through `(s, t)` from the point of the lens that `lens` (in `[0, 1)²`) picks, as Mitsuba's
    /// `thinlens` sensor makes it: the pinhole ray's point on the plane in focus (at `focus_distance` along the
    /// view axis), seen from a point uniformly distributed over the aperture (Shirley and Chiu's concentric
    /// map), clipped to the near and far planes like [`Camera::clipped_ray`]. Without a lens, that ray.
    #[inline]
    pub fn lens_ray(&self, s: f32, t: f32, lens: Vec2) -> (Ray, f32) {
        if !self.has_lens() {
            return self.clipped_ray(s, t);
        }
        let pinhole = self.direction(s, t);
        let focus = pinhole * (self.focus_distance / pinhole.dot(self.forward));
        let disk = square_to_uniform_disk_concentric(lens);
        let on_lens = self.lens_x * disk.x + self.lens_y * disk.y;
        let dir = (focus - on_lens).normalize();
        let inv_z = 1.0 / dir.dot(self.forward);
        let (near_t, far_t) = (self.near_clip * inv_z, self.far_clip * inv_z);
        (Ray::new(self.origin + on_lens + dir * near_t, dir), far_t - near_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc(aperture_radius: f32) -> CameraDesc {
        CameraDesc {
            near_clip: 0.01,
            far_clip: 1e4,
            aperture_radius,
            focus_distance: 3.0,
            ..CameraDesc::looking_at(Vec3::new(0.5, 1.0, 4.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y, 40.0)
        }
    }

    #[test]
    fn lens_rays_meet_on_the_plane_in_focus_and_start_on_the_aperture() {
        let d = desc(0.25);
        let cam = Camera::new(&d, 64, 48);
        let forward = (d.look_at - d.position).normalize();
        for (s, t) in [(0.5, 0.5), (0.1, 0.9), (0.93, 0.07)] {
            let (pinhole, _) = cam.clipped_ray(s, t);
            let focus_t = (3.0 - pinhole.origin.dot(forward) + d.position.dot(forward)) / pinhole.dir.dot(forward);
            let focus = pinhole.origin + pinhole.dir * focus_t;
            for k in 0..50 {
                let lens = Vec2::new((k as f32 * 0.618).fract(), (k as f32 * 0.377 + 0.1).fract());
                let (ray, t_max) = cam.lens_ray(s, t, lens);
                // Back along the ray to the lens plane: within the aperture.
                let back = (ray.origin - d.position).dot(forward) / ray.dir.dot(forward);
                let on_lens = ray.origin - ray.dir * back - d.position;
                assert!(on_lens.dot(forward).abs() < 1e-5 && on_lens.length() <= 0.25 + 1e-5, "{on_lens}");
                // Forward to the plane in focus: the pinhole ray's point there.
                let to_focus = (d.position.dot(forward) + 3.0 - ray.origin.dot(forward)) / ray.dir.dot(forward);
                let p = ray.origin + ray.dir * to_focus;
                assert!((p - focus).length() < 1e-4, "{p} against {focus}");
                // The near plane and the far plane as the pinhole's clip them.
                assert!(((ray.origin - d.position).dot(forward) - 0.01).abs() < 1e-5);
                let far = ray.origin + ray.dir * t_max;
                assert!(((far - d.position).dot(forward) - 1e4).abs() < 1.0);
            }
        }
    }

    #[test]
    fn orthographic_rays_are_parallel_and_cover_the_scaled_view() {
        // Mitsuba's look_at frame from (0, 0, 5) towards −z with +y up: camera x is the world's −x (the image's
        // left), y is +y, z is −z; a scale of 2 on x and y doubles the view.
        let d = CameraDesc {
            near_clip: 1.0,
            far_clip: 100.0,
            projection: Projection::Orthographic { x: Vec3::NEG_X * 2.0, y: Vec3::Y * 2.0, z: Vec3::NEG_Z },
            ..CameraDesc::looking_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0)
        };
        let cam = Camera::new(&d, 200, 100);
        let (top_left, t_max) = cam.clipped_ray(0.0, 0.0);
        assert_eq!((top_left.origin, top_left.dir, t_max), (Vec3::new(-2.0, 1.0, 4.0), Vec3::NEG_Z, 99.0));
        let (bottom_right, _) = cam.clipped_ray(1.0, 1.0);
        assert_eq!(bottom_right.origin, Vec3::new(2.0, -1.0, 4.0));
        let (centre, _) = cam.lens_ray(0.5, 0.5, Vec2::new(0.3, 0.8));
        assert_eq!((centre.origin, centre.dir), (Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z));
        assert_eq!(d.origin_extremes(2.0).len(), 4);
    }

    #[test]
    fn without_an_aperture_lens_rays_are_the_pinholes_bit_for_bit() {
        let cam = Camera::new(&desc(0.0), 64, 48);
        assert!(!cam.has_lens());
        let (a, ta) = cam.lens_ray(0.3, 0.6, Vec2::new(0.9, 0.2));
        let (b, tb) = cam.clipped_ray(0.3, 0.6);
        assert_eq!((a.origin, a.dir, ta.to_bits()), (b.origin, b.dir, tb.to_bits()));
    }
}
