//! The in-memory upgrade Mitsuba 3 applies to scene files of versions before 2.0.0 (Mitsuba 0.x, the format
//! of most older gallery scenes and of Bitterli's original Mitsuba exports): property names from camelCase to
//! snake_case (`toWorld` → `to_world`, `intIOR` → `int_ior`; `<default>` names are left alone), `<lookAt>` →
//! `<lookat>`, ids beginning with `_` (reserved in Mitsuba 3) renamed `ID_x__UPGR`, a diffuse BSDF's
//! `diffuse_reflectance` → `reflectance`, and the texture offsets and scales `uoffset`, `voffset`, `uscale`,
//! `vscale` folded into a `to_uv` transform. Whatever else differs in a 0.x scene (plugins Mitsuba 3 dropped)
//! is then reported like any other unsupported input.

use super::parse::{Attr, Element};

/// Mitsuba's renaming: an underscore wherever a lower-case letter meets an upper-case one, and the run of
/// upper-case letters that follows made lower-case.
pub fn snake_case(name: &str) -> String {
    let chars: Vec<char> = name.chars().collect();
    let mut out = String::with_capacity(name.len() + 4);
    let mut i = 0;
    while i < chars.len() {
        out.push(chars[i]);
        if chars[i].is_ascii_lowercase() && chars.get(i + 1).is_some_and(|c| c.is_ascii_uppercase()) {
            out.push('_');
            i += 1;
            while let Some(c) = chars.get(i).filter(|c| c.is_ascii_uppercase()) {
                out.push(c.to_ascii_lowercase());
                i += 1;
            }
            continue;
        }
        i += 1;
    }
    out
}

/// Upgrades the tree of a file of version before 2.0.0, in place (iteratively: the tree may be deep).
pub fn upgrade(root: &mut Element) {
    let mut stack: Vec<&mut Element> = vec![root];
    while let Some(e) = stack.pop() {
        if e.tag == "lookAt" {
            e.tag = "lookat".into();
        }
        let is_diffuse = e.tag == "bsdf" && e.attr("type").is_some_and(|a| a.value == "diffuse");
        for a in &mut e.attrs {
            if a.name == "id" && a.value.starts_with('_') {
                a.value = format!("ID{}__UPGR", a.value);
            }
        }
        for c in &mut e.children {
            if c.tag == "default" {
                continue;
            }
            if let Some(a) = c.attrs.iter_mut().find(|a| a.name == "name") {
                a.value = snake_case(&a.value);
                if is_diffuse && a.value == "diffuse_reflectance" {
                    a.value = "reflectance".into();
                }
            }
        }
        fold_uv_transform(e);
        stack.extend(e.children.iter_mut());
    }
}

/// Replaces `<float name="uoffset|voffset|uscale|vscale">` children by a `to_uv` transform: the offset
/// applied first, then the scale, as Mitsuba's upgrade writes it.
fn fold_uv_transform(e: &mut Element) {
    let is_uv = |c: &Element| {
        c.tag == "float"
            && c.attr("name").is_some_and(|a| matches!(a.value.as_str(), "uoffset" | "voffset" | "uscale" | "vscale"))
    };
    if !e.children.iter().any(is_uv) {
        return;
    }
    let (mut offset, mut scale) = ([None, None], [None, None]);
    let (line, col) = (e.line, e.col);
    let mut kept = Vec::with_capacity(e.children.len());
    for c in std::mem::take(&mut e.children) {
        if !is_uv(&c) {
            kept.push(c);
            continue;
        }
        let value = c.attr("value").map(|a| a.value.clone()).unwrap_or_default();
        match c.attr("name").map(|a| a.value.as_str()) {
            Some("uoffset") => offset[0] = Some(value),
            Some("voffset") => offset[1] = Some(value),
            Some("uscale") => scale[0] = Some(value),
            _ => scale[1] = Some(value),
        }
    }
    e.children = kept;
    let attr = |name: &str, value: String| Attr { name: name.into(), value, line, col };
    let child = |tag: &str, attrs: Vec<Attr>| Element {
        tag: tag.into(),
        attrs,
        children: Vec::new(),
        file: e.file.clone(),
        line,
        col,
    };
    let xy = |v: [Option<String>; 2], default: &str| -> Vec<Attr> {
        let [x, y] = v;
        vec![attr("x", x.unwrap_or_else(|| default.into())), attr("y", y.unwrap_or_else(|| default.into()))]
    };
    let mut transform = child("transform", vec![attr("name", "to_uv".into())]);
    if offset.iter().any(Option::is_some) {
        transform.children.push(child("translate", xy(offset, "0")));
    }
    if scale.iter().any(Option::is_some) {
        transform.children.push(child("scale", xy(scale, "1")));
    }
    e.children.push(transform);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_snake_case_as_in_mitsuba() {
        for (from, to) in [
            ("toWorld", "to_world"),
            ("intIOR", "int_ior"),
            ("sampleCount", "sample_count"),
            ("maxDepth", "max_depth"),
            ("specularReflectance", "specular_reflectance"),
            ("filename", "filename"),
            ("fovAxis", "fov_axis"),
        ] {
            assert_eq!(snake_case(from), to);
        }
    }
}
