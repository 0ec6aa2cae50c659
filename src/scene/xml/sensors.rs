//! Stage 3, the sensor with its film and sampler: Mitsuba 3's `perspective`, `thinlens` and `orthographic`
//! sensors, `hdrfilm` with its reconstruction filter, and the sampler plugins (their parameters and defaults are
//! Mitsuba's; what raylab makes of them is in [`crate::scene::sensor`]).

use super::build::{Builder, DEFAULT_FILM};
use super::props::{Obj, Props};
use super::resolve::Node;
use super::{FieldOfView, FovAxis};
use crate::scene::error::LoadError;
use crate::scene::{CameraDesc, FilterDesc, Projection, SamplerKind};
use glam::{Mat4, Vec3 as V3};

impl Builder<'_> {
    pub(super) fn sensor(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if !matches!(ty, "perspective" | "thinlens" | "orthographic") {
            return self.unsupported(node.error(format!(
                "unsupported sensor type {ty} (perspective, thinlens and orthographic are supported)",
                ty = crate::text::quote(ty)
            )));
        }
        let mut p = Props::new(self.r, o.node)?;
        let to_world = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let near_clip = p.float("near_clip")?.unwrap_or(1e-2);
        let far_clip = p.float("far_clip")?.unwrap_or(1e4);
        if !(near_clip >= 0.0 && far_clip > near_clip) {
            return Err(node.error(format!("need 0 <= near_clip < far_clip, got {near_clip} and {far_clip}")));
        }
        // Every Mitsuba sensor reads it (the far plane by default); only a thin lens uses it.
        let focus_distance = p.float("focus_distance")?.unwrap_or(far_clip);
        let ortho = ty == "orthographic";
        let (spec, aperture_radius) = if ortho {
            (None, 0.0)
        } else {
            let spec = self.field_of_view(&mut p, node)?;
            (Some(spec), if ty == "thinlens" { thin_lens_aperture(&mut p, node, focus_distance)? } else { 0.0 })
        };
        self.scene.camera_medium = self.medium_named(&mut p, "medium")?;
        let films = p.objects("film");
        if let Some(f) = self.at_most_one(films, "<film>")? {
            self.film(f)?;
        }
        let samplers = p.objects("sampler");
        if let Some(s) = self.at_most_one(samplers, "<sampler>")? {
            self.sampler(s)?;
        } else {
            self.scene.settings.samples_per_pixel = 4;
        }
        self.finish(&p)?;

        // Mitsuba's thinlens refuses a to_world that scales (the aperture would be scaled with it); an
        // orthographic sensor's scale is the size of what it sees.
        let axes = glam::Mat3::from_mat4(to_world);
        if ty == "thinlens"
            && [axes.x_axis, axes.y_axis, axes.z_axis].iter().any(|c| (c.length_squared() - 1.0).abs() > 1e-3)
        {
            return Err(node.error("a thinlens sensor's to_world must not scale"));
        }
        let position = to_world.transform_point3(V3::ZERO);
        let dir = to_world.transform_vector3(V3::Z).try_normalize();
        let up = to_world.transform_vector3(V3::Y).try_normalize();
        // An orthographic view also needs its x and y axes to span a rectangle.
        let flat = ortho && axes.x_axis.cross(axes.y_axis).length_squared() == 0.0;
        let (Some(dir), Some(up), false) = (dir, up, flat) else {
            return Err(node.error("the sensor's to_world is degenerate"));
        };
        self.scene.camera = CameraDesc {
            position: position.into(),
            look_at: (position + dir).into(),
            up: up.into(),
            vfov_degrees: spec.map_or(self.scene.camera.vfov_degrees, |s| s.vertical(self.film.0, self.film.1)),
            near_clip,
            far_clip,
            // Mitsuba's camera space has +x to the image's left; a mirroring to_world (a negative scale, as
            // scenes exported from other tools often have) turns it to the right.
            mirrored: to_world.determinant() < 0.0,
            aperture_radius,
            focus_distance,
            projection: if ortho {
                Projection::Orthographic { x: axes.x_axis.into(), y: axes.y_axis.into(), z: axes.z_axis.into() }
            } else {
                Projection::Perspective
            },
        };
        self.fov = spec;
        self.has_sensor = true;
        Ok(())
    }

    /// A perspective sensor's (or a projector's) field of view: `fov` along `fov_axis`, or `focal_length` (35 mm
    /// film equivalent, Mitsuba's default 50 mm), and the principal point (only the centre is supported).
    pub(super) fn field_of_view(&mut self, p: &mut Props, node: &Node) -> Result<FieldOfView, LoadError> {
        let fov = p.float("fov")?;
        let axis = p.string("fov_axis")?;
        let focal = p.string("focal_length")?;
        for name in ["principal_point_offset_x", "principal_point_offset_y"] {
            if let Some(v) = p.float(name)?
                && v != 0.0
            {
                self.unsupported(node.error(format!("{name} other than 0 is not supported")))?;
            }
        }
        match (fov, focal) {
            (Some(_), Some((_, n))) => Err(n.error("give either fov or focal_length, not both")),
            (Some(deg), None) => {
                let axis = match axis {
                    None => FovAxis::X,
                    Some((a, n)) => match a.to_ascii_lowercase().as_str() {
                        "x" => FovAxis::X,
                        "y" => FovAxis::Y,
                        "diagonal" => FovAxis::Diagonal,
                        "smaller" => FovAxis::Smaller,
                        "larger" => FovAxis::Larger,
                        _ => {
                            return Err(n.error(format!(
                                "bad fov_axis {a} (x, y, diagonal, smaller, larger)",
                                a = crate::text::quote(&a)
                            )));
                        }
                    },
                };
                if !(deg > 0.0 && deg < 180.0) {
                    return Err(node.error(format!("fov {deg} must be between 0 and 180 degrees")));
                }
                Ok(FieldOfView { degrees: deg, axis })
            }
            (None, focal) => {
                if let Some((_, n)) = axis {
                    return Err(n.error("fov_axis without fov"));
                }
                let (s, n) = focal.unwrap_or_else(|| ("50mm".into(), node));
                let f = parse_mm(&s)
                    .ok_or_else(|| n.error(format!("bad focal_length {s} (e.g. 50mm)", s = crate::text::quote(&s))))?;
                // Mitsuba: the diagonal of 35 mm film (36 × 24 mm).
                let diag = (36f32 * 36.0 + 24.0 * 24.0).sqrt();
                Ok(FieldOfView { degrees: 2.0 * (diag / (2.0 * f)).atan().to_degrees(), axis: FovAxis::Diagonal })
            }
        }
    }

    fn film(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        if ty != "hdrfilm" {
            return self.unsupported(
                node.error(format!("unsupported film type {ty} (only hdrfilm)", ty = crate::text::quote(ty))),
            );
        }
        let mut p = Props::new(self.r, o.node)?;
        let mut size = |name: &str, default: u32| -> Result<u32, LoadError> {
            match p.int(name)? {
                None => Ok(default),
                Some(v) if (1..=1 << 20).contains(&v) => Ok(v as u32),
                Some(v) => Err(node.error(format!("film {name} {v} must be between 1 and 1048576"))),
            }
        };
        self.film = (size("width", DEFAULT_FILM.0)?, size("height", DEFAULT_FILM.1)?);
        // Mitsuba's crop window: offsets default to 0 and sizes to the rest of the film.
        let (w, h) = self.film;
        let mut crop_value = |name: &str, min: u32, default: u32, max: u32| -> Result<u32, LoadError> {
            match p.int(name)? {
                None => Ok(default),
                Some(v) if (i64::from(min)..=i64::from(max)).contains(&v) => Ok(v as u32),
                Some(v) => Err(node.error(format!("film {name} {v} must be between {min} and {max}"))),
            }
        };
        let crop_x = crop_value("crop_offset_x", 0, 0, w - 1)?;
        let crop_y = crop_value("crop_offset_y", 0, 0, h - 1)?;
        let crop_w = crop_value("crop_width", 1, w - crop_x, w - crop_x)?;
        let crop_h = crop_value("crop_height", 1, h - crop_y, h - crop_y)?;
        let crop = crate::settings::Crop { x: crop_x, y: crop_y, width: crop_w, height: crop_h };
        self.scene.settings.crop = crop.unless_whole(w, h);
        // How Mitsuba would store its image; raylab's output format is chosen by the output file's extension.
        for name in ["pixel_format", "component_format", "file_format"] {
            p.string(name)?;
        }
        for name in ["banner", "sample_border"] {
            p.bool(name)?;
        }
        self.scene.filter = FilterDesc::Gaussian { stddev: 0.5 };
        let filters = p.objects("rfilter");
        if let Some(f) = self.at_most_one(filters, "<rfilter>")? {
            let fty = self.node_type(f.node)?;
            let fnode = self.r.node(f.node);
            let mut fp = Props::new(self.r, f.node)?;
            self.scene.filter = match fty {
                "box" => FilterDesc::Box,
                "tent" => {
                    let radius = fp.float("radius")?.unwrap_or(1.0);
                    if !(radius > 0.0 && radius <= 16.0) {
                        return Err(fnode.error(format!("tent radius {radius} must be in (0, 16]")));
                    }
                    FilterDesc::Tent { radius }
                }
                "gaussian" => {
                    let stddev = fp.float("stddev")?.unwrap_or(0.5);
                    if !(stddev > 0.0 && stddev <= 4.0) {
                        return Err(fnode.error(format!("gaussian stddev {stddev} must be in (0, 4]")));
                    }
                    FilterDesc::Gaussian { stddev }
                }
                "mitchell" => {
                    // Mitsuba's code reads `B` and `C` (its documentation's table says `A` and `B`).
                    let mut param = |name: &str| -> Result<f32, LoadError> {
                        let v = fp.float(name)?.unwrap_or(1.0 / 3.0);
                        if !v.is_finite() {
                            return Err(fnode.error(format!("mitchell {name} {v} must be finite")));
                        }
                        Ok(v)
                    };
                    let b = param("B")?;
                    FilterDesc::Mitchell { b, c: param("C")? }
                }
                "catmullrom" => FilterDesc::CatmullRom,
                "lanczos" => {
                    let lobes = fp.int("lobes")?.unwrap_or(3);
                    if !(1..=16).contains(&lobes) {
                        return Err(fnode.error(format!("lanczos lobes {lobes} must be between 1 and 16")));
                    }
                    FilterDesc::Lanczos { lobes: lobes as u32 }
                }
                _ => {
                    let e = self.r.node(f.at).error(format!(
                        "unsupported reconstruction filter {fty} (box, tent, gaussian, mitchell, catmullrom, lanczos; \
                         lenient: gaussian)",
                        fty = crate::text::quote(fty)
                    ));
                    self.unsupported(e)?;
                    FilterDesc::Gaussian { stddev: 0.5 }
                }
            };
            self.finish(&fp)?;
        }
        self.finish(&p)
    }

    fn sampler(&mut self, o: Obj) -> Result<(), LoadError> {
        let ty = self.node_type(o.node)?;
        let node = self.r.node(o.node);
        let mut p = Props::new(self.r, o.node)?;
        self.scene.sampler = match ty {
            "independent" => SamplerKind::Independent,
            "stratified" => SamplerKind::Stratified,
            "multijitter" => SamplerKind::Multijitter,
            "ldsampler" => SamplerKind::LowDiscrepancy,
            "orthogonal" => {
                let strength = p.int("strength")?.unwrap_or(2);
                if strength != 2 {
                    let e = node.error(format!("orthogonal strength {strength} is not supported (2; lenient: 2)"));
                    self.unsupported(e)?;
                }
                SamplerKind::Orthogonal
            }
            _ => {
                self.unsupported(node.error(format!("unsupported sampler type {ty}", ty = crate::text::quote(ty))))?;
                SamplerKind::Independent
            }
        };
        let n = p.int("sample_count")?.unwrap_or(4);
        if !(1..=1 << 16).contains(&n) {
            return Err(node.error(format!("sample_count {n} must be between 1 and 65536")));
        }
        self.scene.settings.samples_per_pixel = n as u32;
        if let Some(s) = p.int("seed")? {
            self.scene.settings.seed = s as u64;
        }
        if ty != "independent" {
            // Jitter within strata, as Mitsuba's default; turning it off is not supported.
            if p.bool("jitter")? == Some(false) {
                self.unsupported(node.error("jitter=false is not supported"))?;
            }
        }
        self.finish(&p)
    }
}

/// A thin lens's aperture radius, which Mitsuba requires (a zero radius it takes as a pinhole, with a warning),
/// and the check of its focus distance.
fn thin_lens_aperture(p: &mut Props, node: &Node, focus_distance: f32) -> Result<f32, LoadError> {
    let radius = match p.float("aperture_radius")? {
        None => return Err(node.error("a thinlens sensor needs aperture_radius")),
        Some(r) if r >= 0.0 && r.is_finite() => r,
        Some(r) => return Err(node.error(format!("aperture_radius {r} must be a finite number >= 0"))),
    };
    if radius > 0.0 && !(focus_distance > 0.0 && focus_distance.is_finite()) {
        return Err(node.error(format!("focus_distance {focus_distance} must be a finite number > 0")));
    }
    Ok(radius)
}

fn parse_mm(s: &str) -> Option<f32> {
    let v: f32 = s.trim().trim_end_matches("mm").trim().parse().ok()?;
    (v > 0.0 && v.is_finite()).then_some(v)
}
