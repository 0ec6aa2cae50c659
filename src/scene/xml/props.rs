//! Typed access to the properties and nested objects of one resolved element, remembering which were used so
//! that anything left over can be reported (an unused property would otherwise be silently ignored, and the
//! render would differ from what the file asks for).

use super::resolve::{Node, Resolved};
use crate::geometry::Vec3;
use crate::scene::error::LoadError;
use crate::text::quote;
use glam::{Mat4, Vec3 as V3, Vec4};
use std::collections::HashMap;

/// Tags of property elements.
pub const PROPERTY_TAGS: &[&str] =
    &["float", "integer", "boolean", "string", "rgb", "spectrum", "point", "vector", "transform"];

/// Tags of nested objects.
pub const OBJECT_TAGS: &[&str] = &[
    "integrator",
    "sensor",
    "film",
    "sampler",
    "rfilter",
    "shape",
    "bsdf",
    "emitter",
    "texture",
    "medium",
    "phase",
    "volume",
];

/// A nested object: the object's node (the target, for a `<ref>`) and the node where it appears.
#[derive(Clone, Copy, Debug)]
pub struct Obj {
    /// The object.
    pub node: usize,
    /// Where it is used (the `<ref>` or the object itself).
    pub at: usize,
}

/// The properties and nested objects of one element.
pub struct Props<'r> {
    r: &'r Resolved,
    owner: usize,
    props: Vec<(String, usize)>,
    used: Vec<bool>,
    objects: Vec<Obj>,
    obj_used: Vec<bool>,
}

fn numbers(s: &str) -> impl Iterator<Item = &str> {
    s.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty())
}

/// Parses a finite float.
pub fn parse_f32(s: &str) -> Option<f32> {
    let v: f32 = s.trim().parse().ok()?;
    v.is_finite().then_some(v)
}

impl<'r> Props<'r> {
    /// Collects the children of node `owner`. Duplicate property names and properties without a name are errors.
    pub fn new(r: &'r Resolved, owner: usize) -> Result<Self, LoadError> {
        let mut props: Vec<(String, usize)> = Vec::new();
        // Names seen so far, so that finding a repeated one stays O(1) on an element with many properties.
        let mut seen: HashMap<&str, usize> = HashMap::new();
        let mut objects = Vec::new();
        for &c in &r.node(owner).children {
            let n = r.node(c);
            if PROPERTY_TAGS.contains(&n.tag.as_str()) {
                let Some(name) = n.attr("name") else {
                    return Err(n.error(format!("<{}> needs a name attribute", n.tag)));
                };
                if let Some(&prev) = seen.get(name) {
                    let at = r.node(prev).location.clone();
                    return Err(n.error(format!("property {} is given twice (first at {at})", quote(name))));
                }
                seen.insert(name, c);
                props.push((name.to_string(), c));
            } else if n.tag == "ref" {
                objects.push(Obj { node: n.target.unwrap_or(c), at: c });
            } else if OBJECT_TAGS.contains(&n.tag.as_str()) {
                objects.push(Obj { node: c, at: c });
            } else if matches!(n.tag.as_str(), "translate" | "rotate" | "scale" | "matrix" | "lookat") {
                return Err(n.error(format!("<{}> must be inside a <transform>", n.tag)));
            }
            // Anything else was reported by the resolver (an error, or a warning under --lenient).
        }
        let (np, no) = (props.len(), objects.len());
        Ok(Self { r, owner, props, used: vec![false; np], objects, obj_used: vec![false; no] })
    }

    /// The owner node.
    pub fn owner(&self) -> &'r Node {
        self.r.node(self.owner)
    }

    fn take(&mut self, name: &str) -> Option<&'r Node> {
        let i = self.props.iter().position(|(p, _)| p == name)?;
        self.used[i] = true;
        Some(self.r.node(self.props[i].1))
    }

    /// The element of property `name`, marked used (for value kinds parsed elsewhere).
    pub fn take_node(&mut self, name: &str) -> Option<&'r Node> {
        self.take(name)
    }

    /// The nested object (or `<ref>`) with attribute `name="..."`, marked used: a texture given for a
    /// parameter.
    pub fn object_named(&mut self, name: &str) -> Option<Obj> {
        let i = self.objects.iter().position(|o| self.r.node(o.at).attr("name") == Some(name))?;
        self.obj_used[i] = true;
        Some(self.objects[i])
    }

    /// The resolved tree these properties belong to.
    pub fn resolved(&self) -> &'r Resolved {
        self.r
    }

    /// True when a property `name` is given (does not mark it used).
    pub fn has(&self, name: &str) -> bool {
        self.props.iter().any(|(p, _)| p == name)
    }

    /// The element tag of property `name`, if given (does not mark it used).
    pub fn tag_of(&self, name: &str) -> Option<&'r str> {
        let (_, n) = self.props.iter().find(|(p, _)| p == name)?;
        Some(self.r.node(*n).tag.as_str())
    }

    fn value(n: &Node) -> Result<&str, LoadError> {
        n.attr("value").ok_or_else(|| n.error(format!("<{}> needs a value attribute", n.tag)))
    }

    fn wrong_type(n: &Node, name: &str, want: &str) -> LoadError {
        n.error(format!("property '{name}' must be {want}, found <{}>", n.tag))
    }

    /// A `float` (an `integer` is accepted too).
    pub fn float(&mut self, name: &str) -> Result<Option<f32>, LoadError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "float" && n.tag != "integer" {
            return Err(Self::wrong_type(n, name, "a <float>"));
        }
        let v = Self::value(n)?;
        parse_f32(v).map(Some).ok_or_else(|| n.error(format!("{} is not a finite number", quote(v))))
    }

    /// An `integer`.
    pub fn int(&mut self, name: &str) -> Result<Option<i64>, LoadError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "integer" {
            return Err(Self::wrong_type(n, name, "an <integer>"));
        }
        let v = Self::value(n)?;
        v.trim().parse().map(Some).map_err(|_| n.error(format!("{} is not an integer", quote(v))))
    }

    /// A `boolean`.
    pub fn bool(&mut self, name: &str) -> Result<Option<bool>, LoadError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "boolean" {
            return Err(Self::wrong_type(n, name, "a <boolean>"));
        }
        let v = Self::value(n)?;
        match v.trim().to_ascii_lowercase().as_str() {
            "true" => Ok(Some(true)),
            "false" => Ok(Some(false)),
            _ => Err(n.error(format!("{} is not a boolean (true or false)", quote(v)))),
        }
    }

    /// A `string`, with the node (for locating errors about its value).
    pub fn string(&mut self, name: &str) -> Result<Option<(String, &'r Node)>, LoadError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "string" {
            return Err(Self::wrong_type(n, name, "a <string>"));
        }
        Ok(Some((Self::value(n)?.to_string(), n)))
    }

    /// A colour: `rgb` (one or three numbers), `spectrum` (a single value), or a `float`. Wavelength-sampled
    /// spectra and textures are reported through `unsupported` (the caller's default is then used).
    pub fn color(
        &mut self,
        name: &str,
        unsupported: &mut dyn FnMut(LoadError) -> Result<(), LoadError>,
    ) -> Result<Option<Vec3>, LoadError> {
        if let Some(i) = self.objects.iter().position(|o| self.r.node(o.at).attr("name") == Some(name)) {
            self.obj_used[i] = true;
            let o = self.r.node(self.objects[i].node);
            let ty = o.attr("type").unwrap_or("?");
            unsupported(self.r.node(self.objects[i].at).error(format!(
                "'{name}' is given by a <{} type=\"{ty}\">; only constant colours are supported",
                o.tag
            )))?;
            return Ok(None);
        }
        let Some(n) = self.take(name) else { return Ok(None) };
        match n.tag.as_str() {
            "float" | "integer" => {
                let v = Self::value(n)?;
                let x = parse_f32(v).ok_or_else(|| n.error(format!("{} is not a finite number", quote(v))))?;
                Ok(Some(Vec3::splat(x)))
            }
            "rgb" => {
                let v = Self::value(n)?;
                let xs: Vec<Option<f32>> = numbers(v).map(parse_f32).collect();
                match xs[..] {
                    [Some(x)] => Ok(Some(Vec3::splat(x))),
                    [Some(r), Some(g), Some(b)] => Ok(Some(Vec3::new(r, g, b))),
                    _ => Err(n.error(format!("bad rgb value {}: expected one or three finite numbers", quote(v)))),
                }
            }
            "spectrum" => {
                if n.attr("filename").is_some() {
                    unsupported(n.error("spectra from files are not supported"))?;
                    return Ok(None);
                }
                let v = Self::value(n)?;
                if let Some(x) = parse_f32(v) {
                    return Ok(Some(Vec3::splat(x)));
                }
                // "wavelength:value, ..." pairs: raylab is an RGB renderer.
                let vals: Option<Vec<f32>> =
                    v.split(',').map(|p| p.split_once(':').and_then(|(_, x)| parse_f32(x))).collect();
                match vals {
                    Some(vals) if !vals.is_empty() => {
                        unsupported(n.error(format!(
                            "spectrum '{name}' is sampled by wavelength; only a single value is supported \
                             (lenient: using the mean)"
                        )))?;
                        Ok(Some(Vec3::splat(vals.iter().sum::<f32>() / vals.len() as f32)))
                    }
                    _ => Err(n.error(format!(
                        "bad spectrum value {}: expected a number (or wavelength:value pairs)",
                        quote(v)
                    ))),
                }
            }
            _ => Err(Self::wrong_type(n, name, "a colour (<rgb>, <spectrum> or <float>)")),
        }
    }

    /// A `point` or `vector` (`value="x, y, z"` or attributes `x`, `y`, `z`, missing ones 0).
    pub fn vec3(&mut self, name: &str, tag: &str) -> Result<Option<Vec3>, LoadError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != tag {
            return Err(Self::wrong_type(n, name, &format!("a <{tag}>")));
        }
        xyz(n, 0.0).map(Some)
    }

    /// A `transform`.
    pub fn transform(&mut self, name: &str) -> Result<Option<Mat4>, LoadError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "transform" {
            return Err(Self::wrong_type(n, name, "a <transform>"));
        }
        transform(self.r, n).map(Some)
    }

    /// The nested objects with tag `tag`, marked used.
    pub fn objects(&mut self, tag: &str) -> Vec<Obj> {
        let mut out = Vec::new();
        for (i, o) in self.objects.iter().enumerate() {
            if self.r.node(o.node).tag == tag {
                self.obj_used[i] = true;
                out.push(*o);
            }
        }
        out
    }

    /// Everything not used, as errors (to be reported as errors or, under `--lenient`, warnings).
    pub fn leftovers(&self) -> Vec<LoadError> {
        let owner = self.owner();
        let what = match owner.attr("type") {
            Some(t) => format!("<{} type=\"{t}\">", owner.tag),
            None => format!("<{}>", owner.tag),
        };
        let mut out = Vec::new();
        for (i, (name, n)) in self.props.iter().enumerate() {
            if !self.used[i] {
                let n = self.r.node(*n);
                out.push(n.error(format!("unsupported or unused property {} (<{}>) in {what}", quote(name), n.tag)));
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            if !self.obj_used[i] {
                let n = self.r.node(o.node);
                let at = self.r.node(o.at);
                let ty = n.attr("type").map(|t| format!(" type=\"{t}\"")).unwrap_or_default();
                out.push(at.error(format!("unsupported or unused <{}{ty}> in {what}", n.tag)));
            }
        }
        out
    }
}

/// Three numbers from `value` or from attributes `x`, `y`, `z` (missing ones `default`).
pub fn xyz(n: &Node, default: f32) -> Result<Vec3, LoadError> {
    if let Some(v) = n.attr("value") {
        if n.attr("x").is_some() || n.attr("y").is_some() || n.attr("z").is_some() {
            return Err(n.error(format!("<{}> takes either value or x, y, z, not both", n.tag)));
        }
        let xs: Vec<Option<f32>> = numbers(v).map(parse_f32).collect();
        return match xs[..] {
            [Some(x), Some(y), Some(z)] => Ok(Vec3::new(x, y, z)),
            _ => Err(n.error(format!("bad value {}: expected three finite numbers", quote(v)))),
        };
    }
    let mut out = [default; 3];
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        if let Some(v) = n.attr(c) {
            out[k] = parse_f32(v).ok_or_else(|| n.error(format!("bad {c} {}: expected a finite number", quote(v))))?;
        }
    }
    Ok(Vec3::from_array(out))
}

fn three(n: &Node, attr: &str) -> Result<Option<V3>, LoadError> {
    let Some(v) = n.attr(attr) else { return Ok(None) };
    let xs: Vec<Option<f32>> = numbers(v).map(parse_f32).collect();
    match xs[..] {
        [Some(x), Some(y), Some(z)] => Ok(Some(V3::new(x, y, z))),
        _ => Err(n.error(format!("bad {attr} {}: expected three finite numbers", quote(v)))),
    }
}

/// Mitsuba's `lookat`: the camera-to-world matrix whose columns are left = up × dir, up' = dir × left, dir and
/// the origin.
pub fn look_at(origin: V3, target: V3, up: V3) -> Option<Mat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(Mat4::from_cols(left.extend(0.0), new_up.extend(0.0), dir.extend(0.0), origin.extend(1.0)))
}

/// Composes the operations of a `<transform>` in document order (each applied after the previous ones).
pub fn transform(r: &Resolved, t: &Node) -> Result<Mat4, LoadError> {
    let mut m = Mat4::IDENTITY;
    for &c in &t.children {
        let n = r.node(c);
        let op = match n.tag.as_str() {
            "translate" => Mat4::from_translation(xyz(n, 0.0)?.into()),
            "scale" => {
                let s = match n.attr("value").map(|v| numbers(v).map(parse_f32).collect::<Vec<_>>()) {
                    Some(xs) => match xs[..] {
                        [Some(s)] => V3::splat(s),
                        [Some(x), Some(y), Some(z)] => V3::new(x, y, z),
                        _ => return Err(n.error("bad scale value: expected one or three finite numbers")),
                    },
                    None => xyz(n, 1.0)?.into(),
                };
                Mat4::from_scale(s)
            }
            "rotate" => {
                let Some(angle) = n.attr("angle") else { return Err(n.error("<rotate> needs an angle")) };
                let angle = parse_f32(angle)
                    .ok_or_else(|| n.error(format!("bad angle {}: expected degrees, a finite number", quote(angle))))?;
                let axis: V3 = xyz(n, 0.0)?.into();
                let Some(axis) = axis.try_normalize() else {
                    return Err(n.error("<rotate> needs a non-zero axis (x, y, z)"));
                };
                Mat4::from_axis_angle(axis, angle.to_radians())
            }
            "matrix" => {
                let Some(v) = n.attr("value") else { return Err(n.error("<matrix> needs a value")) };
                let xs: Option<Vec<f32>> = numbers(v).map(parse_f32).collect();
                match xs.as_deref() {
                    // Row-major in the file; glam is column-major.
                    Some(a) if a.len() == 16 => Mat4::from_cols_slice(a).transpose(),
                    Some(a) if a.len() == 9 => {
                        let row = |i: usize| Vec4::new(a[3 * i], a[3 * i + 1], a[3 * i + 2], 0.0);
                        Mat4::from_cols(row(0), row(1), row(2), Vec4::W).transpose()
                    }
                    _ => return Err(n.error("bad matrix: expected 16 (or 9) finite numbers, row by row")),
                }
            }
            "lookat" => {
                let origin = three(n, "origin")?.ok_or_else(|| n.error("<lookat> needs an origin"))?;
                let target = three(n, "target")?.ok_or_else(|| n.error("<lookat> needs a target"))?;
                // Mitsuba's parser: without `up`, or with a zero one, the first tangent of its coordinate system
                // (Duff et al. 2017) around the view direction.
                let up = match three(n, "up")? {
                    Some(up) if up != V3::ZERO => up,
                    _ => {
                        let dir = (target - origin).normalize_or_zero();
                        V3::from(crate::light::coordinate_system(dir.into()).0)
                    }
                };
                look_at(origin, target, up)
                    .ok_or_else(|| n.error("<lookat> with origin = target, or up parallel to the view direction"))?
            }
            other => return Err(n.error(format!("unexpected <{other}> in a <transform>"))),
        };
        m = op * m;
    }
    if !m.is_finite() {
        return Err(t.error("the transform is not finite"));
    }
    Ok(m)
}
