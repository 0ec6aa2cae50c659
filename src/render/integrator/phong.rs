//! The shading model of the report: Whitted-style ray tracing (Whitted 1980) with Phong local shading
//! (Phong 1975) — ambient, plus for each light a Lambert diffuse term `ρ (n·l)` and a specular term
//! `k_s (n·l) (r·v)^m` scaled by the light's irradiance — shadow rays, and recursive mirror reflection and
//! Fresnel-weighted refraction up to the maximum depth (the report's eqs. 6–9).

use super::{Integrator, RayCounters, SampleGroup, TracedRay};
use crate::accel::{Hit, RayQuery};
use crate::geometry::{Ray, Sphere, Vec3};
use crate::render::{Rng, Sampler};
use crate::scene::phong::{PhongKind, PhongLight, PhongMaterial};
use crate::scene::{RenderScene, SurfacePoint};
use std::f32::consts::PI;
use std::mem::MaybeUninit;

/// The report's integrator: Phong shading with shadows, reflection and refraction.
#[derive(Clone, Copy, Debug)]
pub struct PhongIntegrator {
    /// Maximum depth: 1 traces camera rays only.
    pub max_depth: u32,
    /// Shadow rays per spherical area light.
    pub light_samples: u32,
}

/// Mirror reflection of direction `d` about normal `n`.
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - n * (2.0 * d.dot(n))
}

/// Refraction of unit direction `d` through a surface with unit normal `n` (facing against `d`), with
/// `eta = n_incident / n_transmitted`, by Snell's law; `None` on total internal reflection.
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -n.dot(d);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return None;
    }
    Some(d * eta + n * (eta * cos_i - (1.0 - sin2_t).sqrt()))
}

/// Unpolarised Fresnel reflectance of a dielectric interface (the exact equations, as in pbrt's
/// `FrDielectric`), for incidence cosine `cos_i` and `eta = n_incident / n_transmitted`; 1 past the critical
/// angle.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Branches of the ray tree whose weight (the product of reflectances and Fresnel factors above them) falls
/// below this are not traced: their contribution is far below what any output can show.
const MIN_BRANCH_WEIGHT: f32 = 1e-6;

/// The most reflection and refraction rays one camera ray may spawn. A glass sphere in a mirror box grows the
/// ray tree by about 1.5 per level, so without a budget a deep `--max-depth` would run for days; at the
/// default depth (5, at most 2⁵ branches) the budget is never reached.
const RAY_TREE_BUDGET: u32 = 4096;

/// The state of one camera ray's tree: the random stream and the branches left.
struct Tree<'a> {
    rng: &'a mut Rng,
    budget: u32,
}

impl Tree<'_> {
    /// Whether a branch of weight `w` is traced; if so it takes one ray of the budget.
    #[inline]
    fn spend(&mut self, w: f32) -> bool {
        let go = w >= MIN_BRANCH_WEIGHT && self.budget > 0;
        self.budget -= u32::from(go);
        go
    }
}

impl Integrator for PhongIntegrator {
    /// The report's camera rays have no far clip: the renderer traces them on `(0, ∞)`.
    fn radiance_traced(&self, scene: &RenderScene, camera: &TracedRay, s: &mut Sampler, c: &mut RayCounters) -> Vec3 {
        let mut tree = Tree { rng: s.rng(), budget: RAY_TREE_BUDGET };
        self.shade(scene, &camera.ray, camera.hit, 1, 1.0, &mut tree, c)
    }

    /// The camera hits' shadow rays to the point lights go to the structure together, one light at a time
    /// across the group (rays from neighbouring points towards one light: packets for the BVHs); the rest of
    /// each sample is shaded as [`Integrator::radiance_traced`] shades it, with the same answers, so the image
    /// is the same.
    fn radiance_group(&self, scene: &RenderScene, group: SampleGroup, c: &mut RayCounters) {
        let lights = &scene.phong.point_lights;
        let n = group.cameras.len();
        if lights.is_empty() || !(2..=GROUP).contains(&n) || lights.len() > GROUPED_LIGHTS {
            return super::shade_each(self, scene, group, c);
        }
        let SampleGroup { cameras, hits, samplers, out } = group;
        // The first hits' surfaces and materials, and the shadow rays their direct lighting asks about.
        let mut first = [None; GROUP];
        let mut queries = [const { MaybeUninit::<RayQuery>::uninit() }; GROUP_SHADOWS];
        let mut query_of = [usize::MAX; GROUP_SHADOWS];
        let mut count = 0;
        for (i, (camera, hit)) in cameras.iter().zip(hits).enumerate() {
            let Some(hit) = hit else { continue };
            let sp = scene.geometry.surface(&camera.ray, hit);
            let m = self.material(scene, &sp);
            first[i] = Some((sp, m));
        }
        for (j, light) in lights.iter().enumerate() {
            for (i, f) in first[..n].iter().enumerate() {
                let Some((sp, m)) = f else { continue };
                let Some((specular, _)) = direct_lobe(m) else { continue };
                if !casts_shadow_rays(m.color, specular) {
                    continue;
                }
                if faces_light(sp, light).is_some() {
                    let ray = point_shadow_ray(sp, sp.spawn_origin(true), light);
                    queries[count].write(RayQuery { ray, t_min: 0.0, t_max: 1.0 });
                    query_of[i * lights.len() + j] = count;
                    count += 1;
                }
            }
        }
        // SAFETY: the first `count` queries were written above; `MaybeUninit<T>` has `T`'s layout.
        let queries = unsafe { std::slice::from_raw_parts(queries.as_ptr().cast::<RayQuery>(), count) };
        let mut blocked = [false; GROUP_SHADOWS];
        scene.accel.any_hits(&scene.geometry, queries, &mut blocked[..count], &mut c.traversal);
        for (i, ((camera, sampler), o)) in cameras.iter().zip(samplers.iter_mut()).zip(out.iter_mut()).enumerate() {
            let mut tree = Tree { rng: sampler.rng(), budget: RAY_TREE_BUDGET };
            let Some((sp, m)) = first[i] else {
                *o = scene.background;
                continue;
            };
            // This sample's answers, by light (read only for the lights its direct lighting queried).
            let mut shadows = [false; GROUPED_LIGHTS];
            for (b, &q) in shadows.iter_mut().zip(&query_of[i * lights.len()..(i + 1) * lights.len()]) {
                *b = q < count && blocked[q];
            }
            *o = self.shade_at(scene, &camera.ray, &sp, &m, 1, 1.0, &mut tree, c, Some(&shadows[..lights.len()]));
        }
    }

    fn report_pattern(&self) -> bool {
        true
    }
}

impl PhongIntegrator {
    /// The Phong material of a hit: the scene material as seen on a sphere (emission L/π) or a triangle.
    #[inline]
    fn material(&self, scene: &RenderScene, sp: &SurfacePoint) -> PhongMaterial {
        let view = &scene.phong;
        if (sp.primitive as usize) < scene.geometry.spheres.len() {
            view.sphere_materials[sp.material as usize]
        } else {
            view.mesh_materials[sp.material as usize]
        }
    }

    /// Radiance along `ray` at recursion `depth`, for a branch of weight `weight` in the ray tree.
    fn trace(
        &self,
        scene: &RenderScene,
        ray: &Ray,
        depth: u32,
        weight: f32,
        tree: &mut Tree,
        c: &mut RayCounters,
    ) -> Vec3 {
        let hit = scene.accel.closest_hit(&scene.geometry, ray, 0.0, f32::INFINITY, &mut c.traversal);
        self.shade(scene, ray, hit, depth, weight, tree, c)
    }

    /// Radiance along `ray`, whose closest hit is `hit`, at recursion `depth` (see [`PhongIntegrator::trace`]).
    #[allow(clippy::too_many_arguments)]
    fn shade(
        &self,
        scene: &RenderScene,
        ray: &Ray,
        hit: Option<Hit>,
        depth: u32,
        weight: f32,
        tree: &mut Tree,
        c: &mut RayCounters,
    ) -> Vec3 {
        let Some(hit) = hit else {
            return scene.background;
        };
        let sp = scene.geometry.surface(ray, &hit);
        let m = self.material(scene, &sp);
        self.shade_at(scene, ray, &sp, &m, depth, weight, tree, c, None)
    }

    /// [`PhongIntegrator::shade`] at the surface point `sp` of material `m`; `shadows`, when given, answers the
    /// point lights' shadow rays (blocked or not, by light) instead of tracing them.
    #[allow(clippy::too_many_arguments)]
    fn shade_at(
        &self,
        scene: &RenderScene,
        ray: &Ray,
        sp: &SurfacePoint,
        m: &PhongMaterial,
        depth: u32,
        weight: f32,
        tree: &mut Tree,
        c: &mut RayCounters,
        shadows: Option<&[bool]>,
    ) -> Vec3 {
        let d = ray.dir.normalize();
        let v = -d;
        let deeper = depth < self.max_depth;
        let mut color = m.emission;
        if let Some((specular, shininess)) = direct_lobe(m) {
            color += self.direct(scene, sp, v, m.color, specular, shininess, tree.rng, c, shadows);
        }
        match m.kind {
            PhongKind::Diffuse | PhongKind::Glossy { .. } => {}
            PhongKind::Reflective { reflectance } => {
                let w = weight * reflectance.max_element();
                if deeper && w > 0.0 && tree.spend(w) {
                    c.reflection += 1;
                    let r = sp.leaving_ray(sp.spawn_origin(true), reflect(d, sp.shading_normal));
                    color += reflectance * self.trace(scene, &r, depth + 1, w, tree, c);
                }
            }
            PhongKind::Refractive { ior } => {
                if deeper {
                    let n = sp.shading_normal;
                    let eta = if sp.front_face { 1.0 / ior } else { ior };
                    let fresnel = fresnel_dielectric(-n.dot(d), eta);
                    if fresnel > 0.0 && tree.spend(weight * fresnel) {
                        c.reflection += 1;
                        let r = sp.leaving_ray(sp.spawn_origin(true), reflect(d, n));
                        color += self.trace(scene, &r, depth + 1, weight * fresnel, tree, c) * fresnel;
                    }
                    let wt = weight * (1.0 - fresnel) * m.color.max_element();
                    if let Some(t) = refract(d, n, eta).filter(|_| fresnel < 1.0 && tree.spend(wt)) {
                        c.refraction += 1;
                        let r = Ray::new(sp.spawn_origin(false), t);
                        color += m.color * self.trace(scene, &r, depth + 1, wt, tree, c) * (1.0 - fresnel);
                    }
                }
            }
        }
        color
    }

    /// Ambient plus direct light from every point light and area light, with shadow rays.
    #[allow(clippy::too_many_arguments)]
    fn direct(
        &self,
        scene: &RenderScene,
        sp: &SurfacePoint,
        v: Vec3,
        albedo: Vec3,
        specular: f32,
        shininess: f32,
        rng: &mut Rng,
        c: &mut RayCounters,
        shadows: Option<&[bool]>,
    ) -> Vec3 {
        let mut sum = scene.phong.ambient * albedo;
        if !casts_shadow_rays(albedo, specular) {
            return sum;
        }
        let n = sp.shading_normal;
        let origin = sp.spawn_origin(true);
        // Phong's BRDF-like factor for a light direction `l`, already multiplied by n·l.
        let phong = |l: Vec3, n_dot_l: f32| -> Vec3 {
            let mut f = albedo * n_dot_l;
            if specular > 0.0 {
                let r = reflect(-l, n);
                f += Vec3::splat(specular * n_dot_l * r.dot(v).max(0.0).powf(shininess));
            }
            f
        };
        for (j, light) in scene.phong.point_lights.iter().enumerate() {
            let Some(to) = faces_light(sp, light) else { continue };
            c.shadow += 1;
            let blocked = match shadows {
                Some(answers) => answers[j],
                None => {
                    let ray = point_shadow_ray(sp, origin, light);
                    scene.accel.any_hit(&scene.geometry, &ray, 0.0, 1.0, &mut c.traversal)
                }
            };
            if blocked {
                continue;
            }
            let d2 = to.length_squared();
            let l = to / d2.sqrt();
            let n_dot_l = n.dot(l).max(0.0);
            // The report's eq. 1: irradiance I / (4 π d²).
            sum += light.intensity / (4.0 * PI * d2) * phong(l, n_dot_l);
        }
        for (sphere, emission) in &scene.phong.area_lights {
            sum += *emission * self.area_light(scene, sphere, sp, origin, &phong, rng, c);
        }
        sum
    }

    /// Estimates `∫ f(l) dω` over the solid angle of a spherical light, with `light_samples` shadow rays
    /// stratified over the cone of directions it subtends (uniform cone sampling, as pbrt's `Sphere::Sample`).
    #[allow(clippy::too_many_arguments)]
    fn area_light(
        &self,
        scene: &RenderScene,
        sphere: &Sphere,
        sp: &SurfacePoint,
        origin: Vec3,
        phong: &dyn Fn(Vec3, f32) -> Vec3,
        rng: &mut Rng,
        c: &mut RayCounters,
    ) -> Vec3 {
        let to_center = sphere.center - origin;
        let dist2 = to_center.length_squared();
        let r2 = sphere.radius * sphere.radius;
        if dist2 <= r2 * (1.0 + 1e-3) {
            return Vec3::ZERO; // on or inside the light
        }
        let sin2_max = r2 / dist2;
        let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
        let w = to_center / dist2.sqrt();
        let (tx, ty) = w.any_orthonormal_pair();
        let n = sp.shading_normal;
        let count = self.light_samples;
        let mut acc = Vec3::ZERO;
        // The shadow rays go to the structure together (one origin, directions within the light's cone: a
        // packet for the BVHs), and their contributions are summed in sample order as they pass.
        let blank = RayQuery { ray: Ray::new(origin, w), t_min: 0.0, t_max: 0.0 };
        let mut queries = [blank; SHADOW_GROUP];
        let mut lit = [(Vec3::ZERO, 0.0f32); SHADOW_GROUP];
        let mut blocked = [false; SHADOW_GROUP];
        let mut pending = 0;
        for k in 0..count {
            let (u1, u2) = crate::render::stratified_offset(k, count, rng.next_f32(), rng.next_f32());
            let cos_t = 1.0 - u1 * (1.0 - cos_max);
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let (s, co) = (2.0 * PI * u2).sin_cos();
            let l = tx * (sin_t * co) + ty * (sin_t * s) + w * cos_t;
            let n_dot_l = n.dot(l);
            if n_dot_l <= 0.0 || sp.normal.dot(l) <= 0.0 {
                continue;
            }
            let ray = sp.leaving_ray(origin, l);
            let Some(t_light) = sphere.intersect(&ray, 0.0, f32::INFINITY) else {
                continue;
            };
            c.shadow += 1;
            // Stop just short of the light itself, which is part of the scene.
            queries[pending] = RayQuery { ray, t_min: 0.0, t_max: t_light * (1.0 - 1e-4) };
            lit[pending] = (l, n_dot_l);
            pending += 1;
            if pending == SHADOW_GROUP {
                add_unblocked(&mut acc, scene, &queries, &lit, &mut blocked, phong, c);
                pending = 0;
            }
        }
        add_unblocked(&mut acc, scene, &queries[..pending], &lit[..pending], &mut blocked[..pending], phong, c);
        let solid_angle = 2.0 * PI * (1.0 - cos_max);
        acc * (solid_angle / count as f32)
    }
}

/// Shadow rays traced together ([`crate::accel::Accelerator::any_hits`]): one spherical light's samples at a
/// shading point, which share their origin.
const SHADOW_GROUP: usize = 16;

/// Adds to `acc`, in order, `phong(l, n·l)` for the light samples `lit` whose shadow rays `queries` nothing
/// blocks.
#[allow(clippy::too_many_arguments)]
fn add_unblocked(
    acc: &mut Vec3,
    scene: &RenderScene,
    queries: &[RayQuery],
    lit: &[(Vec3, f32)],
    blocked: &mut [bool],
    phong: &dyn Fn(Vec3, f32) -> Vec3,
    c: &mut RayCounters,
) {
    if queries.is_empty() {
        return;
    }
    scene.accel.any_hits(&scene.geometry, queries, blocked, &mut c.traversal);
    for (&(l, n_dot_l), _) in lit.iter().zip(blocked.iter()).filter(|(_, b)| !**b) {
        *acc += phong(l, n_dot_l);
    }
}

/// Samples per group in [`PhongIntegrator::radiance_group`]: the renderer's camera groups.
const GROUP: usize = crate::render::renderer::CAMERA_GROUP;
/// Point lights whose shadow rays [`PhongIntegrator::radiance_group`] traces by group (with more it shades the
/// samples one by one), and the shadow rays of a group at most.
const GROUPED_LIGHTS: usize = 4;
const GROUP_SHADOWS: usize = GROUPED_LIGHTS * GROUP;

/// The specular weight and shininess of the direct lighting a material takes: none for refractive surfaces,
/// which the report lights only through their reflection and refraction rays.
#[inline]
fn direct_lobe(m: &PhongMaterial) -> Option<(f32, f32)> {
    match m.kind {
        PhongKind::Diffuse | PhongKind::Reflective { .. } => Some((0.0, 1.0)),
        PhongKind::Glossy { specular, shininess } => Some((specular, shininess)),
        PhongKind::Refractive { .. } => None,
    }
}

/// Whether a surface of diffuse albedo `albedo` and specular weight `specular` reflects direct light at all
/// (a black, non-specular one takes only the ambient term, and traces no shadow rays).
#[inline]
fn casts_shadow_rays(albedo: Vec3, specular: f32) -> bool {
    !(albedo.max_element() <= 0.0 && specular <= 0.0)
}

/// The unnormalised direction from the surface point `sp` to a point light in front of it, or `None` if the
/// light is behind the surface. Shading uses the surface point; the shadow ray starts from the offset origin
/// ([`point_shadow_ray`]).
#[inline]
fn faces_light(sp: &SurfacePoint, light: &PhongLight) -> Option<Vec3> {
    let to = light.position - sp.position;
    // Facing tests on the unnormalised direction (same sign), so the square root and division wait until the
    // light is known to be visible.
    if sp.shading_normal.dot(to) <= 0.0 || sp.normal.dot(to) <= 0.0 { None } else { Some(to) }
}

/// The shadow ray from `sp`, leaving from `origin` (its offset point), to a point light: to the light at t = 1,
/// unnormalised, since occlusion needs no distances and the ray tests accept any direction length.
#[inline]
fn point_shadow_ray(sp: &SurfacePoint, origin: Vec3, light: &PhongLight) -> Ray {
    sp.leaving_ray(origin, light.position - origin)
}
