//! The standard ray sets of a scene, as the Embree comparison kit defines them for its files
//! (`../shared/peers/embree/prepare.py`), so that other libraries can be measured on raylab's rays:
//!
//! - **primary**: one ray per pixel through its centre, row-major from the top-left; `tmin` 0, `tmax` +inf (or
//!   the camera's far plane). For a mesh the camera is the kit's: a 40° vertical field of view looking down −Z
//!   at the bounding box's centre, the box's front face filling the frame with a 5% margin; for a scene, its own
//!   camera.
//! - **diffuse** and **shadow**: as many rays as pixels, from the primary hits: ray `j` starts on the primary
//!   ray of hit pixel `hits[⌊j · nhits / N⌋]` (hits in pixel order) at 0.999 × its hit distance. Diffuse rays go
//!   in directions uniform on the sphere (about half into the surface); shadow rays towards the light, with
//!   `tmax` the distance to it. The light is the scene's first point light, else the kit's: eye +
//!   (0.5, 1.0, 0.3) × the length of the bounding box's diagonal.
//!
//! The kit's arithmetic is followed (double precision, stored as `f32`), so for a mesh raylab's primary rays
//! are the kit's own to the last bit or so. The diffuse directions come from raylab's random numbers (the kit
//! uses numpy's), one independent stream per ray, so a set is the same whatever the thread count.

use super::rayfile::RayRecord;
use crate::geometry::{Aabb, Vec3};
use crate::render::{Camera, Rng};
use crate::scene::CameraDesc;
use glam::DVec3;

/// The kit's image size.
pub const KIT_SIZE: (u32, u32) = (640, 480);

/// The kit's vertical field of view, degrees.
pub const KIT_FOV_DEGREES: f64 = 40.0;

/// The kit's light: eye + this × |bounding box diagonal|.
pub const LIGHT_OFFSET: [f64; 3] = [0.5, 1.0, 0.3];

/// Where secondary rays start along their primary ray, as a fraction of its hit distance.
pub const ORIGIN_FRACTION: f64 = 0.999;

/// The ray sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RayKind {
    /// Camera rays through pixel centres.
    Primary,
    /// Rays from primary hits towards the light, `tmax` the distance to it.
    Shadow,
    /// Rays from primary hits in directions uniform on the sphere.
    Diffuse,
}

impl RayKind {
    /// All three, in table order.
    pub const ALL: [RayKind; 3] = [RayKind::Primary, RayKind::Shadow, RayKind::Diffuse];

    /// `"primary"`, `"shadow"` or `"diffuse"`.
    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Shadow => "shadow",
            RayKind::Diffuse => "diffuse",
        }
    }

    /// Whether the set is traced with the any-hit query (shadow rays), rather than the closest hit.
    pub fn any_hit(self) -> bool {
        self == RayKind::Shadow
    }
}

/// The camera of a view.
#[derive(Clone, Copy, Debug)]
pub enum ViewCamera {
    /// The kit's camera, framing the view's bounds.
    Kit,
    /// A scene's camera.
    Scene(CameraDesc),
}

/// What the ray sets of a scene are made from: camera, image size, light and bounds.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// Image width (primary rays per row).
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The camera.
    pub camera: ViewCamera,
    /// The light of the shadow rays, or `None` for the kit's rule.
    pub light: Option<Vec3>,
    /// Bounds of the scene (for a mesh: of all its vertices, referenced or not).
    pub bounds: Aabb,
    /// Seed of the diffuse directions.
    pub seed: u64,
}

fn dvec(v: Vec3) -> DVec3 {
    DVec3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

fn fvec(v: DVec3) -> glam::Vec3 {
    glam::Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

impl View {
    /// The kit's view of a mesh with these bounds, at the kit's size and seed 1.
    pub fn kit(bounds: Aabb) -> Self {
        View { width: KIT_SIZE.0, height: KIT_SIZE.1, camera: ViewCamera::Kit, light: None, bounds, seed: 1 }
    }

    /// Number of primary rays.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The kit camera's eye and `tan(fov / 2)`.
    fn kit_eye(&self) -> (DVec3, f64) {
        let (lo, hi) = (dvec(self.bounds.min), dvec(self.bounds.max));
        let (c, h) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
        let t = (KIT_FOV_DEGREES.to_radians() / 2.0).tan();
        let aspect = f64::from(self.width) / f64::from(self.height);
        let d = h.z + 1.05 * h.y.max(h.x / aspect) / t;
        (c + DVec3::new(0.0, 0.0, d), t)
    }

    /// The eye position.
    pub fn eye(&self) -> DVec3 {
        match self.camera {
            ViewCamera::Kit => self.kit_eye().0,
            ViewCamera::Scene(desc) => dvec(desc.position),
        }
    }

    /// The light of the shadow rays: the view's, else eye + [`LIGHT_OFFSET`] × |bounds diagonal|.
    pub fn light(&self) -> DVec3 {
        match self.light {
            Some(l) => dvec(l),
            None => {
                let diag = (dvec(self.bounds.max) - dvec(self.bounds.min)).length();
                self.eye() + DVec3::from_array(LIGHT_OFFSET) * diag
            }
        }
    }

    /// The primary rays, row-major from the top-left pixel.
    pub fn primary_rays(&self) -> Vec<RayRecord> {
        let (w, h) = (self.width, self.height);
        let mut rays = Vec::with_capacity(self.pixels());
        match self.camera {
            ViewCamera::Kit => {
                let (eye, t) = self.kit_eye();
                let aspect = f64::from(w) / f64::from(h);
                let origin = fvec(eye);
                for y in 0..h {
                    let py = (1.0 - (f64::from(y) + 0.5) / f64::from(h) * 2.0) * t;
                    for x in 0..w {
                        let px = ((f64::from(x) + 0.5) / f64::from(w) * 2.0 - 1.0) * t * aspect;
                        let d = DVec3::new(px, py, -1.0);
                        rays.push(RayRecord { origin, t_min: 0.0, dir: fvec(d / d.length()), t_max: f32::INFINITY });
                    }
                }
            }
            ViewCamera::Scene(desc) => {
                let cam = Camera::new(&desc, w, h);
                for y in 0..h {
                    for x in 0..w {
                        let s = (x as f32 + 0.5) / w as f32;
                        let t = (y as f32 + 0.5) / h as f32;
                        let (ray, t_max) = cam.clipped_ray(s, t);
                        rays.push(RayRecord {
                            origin: ray.origin.into(),
                            t_min: 0.0,
                            dir: ray.dir.into(),
                            t_max: t_max.max(0.0),
                        });
                    }
                }
            }
        }
        rays
    }

    /// The shadow or diffuse rays from the primary rays `primary` and their closest-hit distances `t`
    /// (`+inf` for a miss), `count` of them; `None` when no primary ray hits. Primary `kind` returns the
    /// primary rays themselves.
    pub fn secondary_rays(
        &self,
        kind: RayKind,
        primary: &[RayRecord],
        t: &[f32],
        count: usize,
    ) -> Option<Vec<RayRecord>> {
        if kind == RayKind::Primary {
            return Some(primary.to_vec());
        }
        let hits: Vec<usize> = (0..primary.len().min(t.len())).filter(|&i| t[i].is_finite()).collect();
        if hits.is_empty() {
            return None;
        }
        let light = self.light();
        let n = count as u128;
        let rays = (0..count)
            .map(|j| {
                let k = hits[(j as u128 * hits.len() as u128 / n) as usize];
                let p = &primary[k];
                let o = dvec(p.origin.into()) + dvec(p.dir.into()) * (ORIGIN_FRACTION * f64::from(t[k]));
                let origin = fvec(o);
                match kind {
                    RayKind::Diffuse => {
                        let mut rng = Rng::for_sample(j as u64, 0, self.seed);
                        let (u, v) = (f64::from(rng.next_f32()), f64::from(rng.next_f32()));
                        let z = 1.0 - 2.0 * u;
                        let r = (1.0 - z * z).max(0.0).sqrt();
                        let phi = 2.0 * std::f64::consts::PI * v;
                        let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
                        RayRecord { origin, t_min: 0.0, dir: fvec(d / d.length()), t_max: f32::INFINITY }
                    }
                    _ => {
                        let to_light = light - dvec(origin.into());
                        let dist = to_light.length();
                        RayRecord { origin, t_min: 0.0, dir: fvec(to_light / dist), t_max: dist as f32 }
                    }
                }
            })
            .collect();
        Some(rays)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kit_camera_frames_the_box() {
        let b = Aabb { min: Vec3::new(-1.0, -0.5, -0.2), max: Vec3::new(1.0, 0.5, 0.2) };
        let v = View { width: 64, height: 48, ..View::kit(b) };
        let rays = v.primary_rays();
        assert_eq!(rays.len(), 64 * 48);
        // The extreme rays through the corners of the frame pass just outside the box's front face (5% margin
        // on the limiting axis, here x).
        let eye = v.eye();
        let front = eye.z - 0.2;
        let r = rays[0];
        let reach = r.dir.x as f64 / -r.dir.z as f64 * front;
        assert!(reach < -1.0 && reach > -1.05, "{reach}");
        for r in &rays {
            assert!((r.dir.length() - 1.0).abs() < 1e-6 && r.t_min == 0.0 && r.t_max == f32::INFINITY);
        }
        let l = v.light();
        let diag = (2.0f64 * 2.0 + 1.0 + 0.4 * 0.4f64).sqrt();
        assert!((l - eye - DVec3::new(0.5, 1.0, 0.3) * diag).length() < 1e-6);
    }
}
