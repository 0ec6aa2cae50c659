//! Stage 2: resolve what makes a scene file more than a tree. `<default>` and `$name` substitution (a `-D
//! name=value` from the command line wins over the file's default), `<include>` (spliced in place, each file's
//! relative names still resolved against the main scene's folder, as Mitsuba does), `<path>` (folders searched
//! for files named later), and `id`/`<ref>` (checked to point at a declared object; forward references are
//! allowed, as in Mitsuba's cbox-rgb.xml). The result is an arena of nodes with final attribute values, each
//! ref linked to its target, ready for building.

use super::parse::{Attr, Element, parse_file};
use crate::scene::Defines;
use crate::scene::error::{LoadError, Location, Position};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Deepest chain of includes accepted.
pub const MAX_INCLUDE_DEPTH: usize = 16;

/// A resolved element.
#[derive(Clone, Debug)]
pub struct Node {
    /// Tag name.
    pub tag: String,
    /// Attributes, `$name` substituted.
    pub attrs: Vec<Attr>,
    /// Child nodes, as arena indices (includes spliced in, `<default>` and `<path>` removed).
    pub children: Vec<usize>,
    /// Where the element is.
    pub location: Location,
    /// Index into [`Resolved::search`]: the folders to look for files named by this node.
    pub search: usize,
    /// For a `<ref>`: the node it refers to.
    pub target: Option<usize>,
}

impl Node {
    /// The attribute `name`'s value.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|a| a.name == name).map(|a| a.value.as_str())
    }

    /// The location of attribute `name`, or of the element.
    pub fn attr_location(&self, name: &str) -> Location {
        match self.attrs.iter().find(|a| a.name == name) {
            Some(a) => Location { file: self.location.file.clone(), position: Position::LineCol(a.line, a.col) },
            None => self.location.clone(),
        }
    }

    /// An error at this node.
    pub fn error(&self, msg: impl Into<String>) -> LoadError {
        LoadError { location: Some(self.location.clone()), message: msg.into() }
    }
}

/// A resolved scene.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// All nodes; `root` is the `<scene>`.
    pub nodes: Vec<Node>,
    /// The root.
    pub root: usize,
    /// Declared ids.
    pub ids: HashMap<String, usize>,
    /// Search-folder lists, most specific first.
    pub search: Vec<Vec<PathBuf>>,
    /// Problems that `--lenient` turned into warnings.
    pub warnings: Vec<LoadError>,
}

impl Resolved {
    /// Node `i`.
    pub fn node(&self, i: usize) -> &Node {
        &self.nodes[i]
    }

    /// Finds file `name` referred to by node `i`: an absolute path as is, else the first folder of the node's
    /// search list holding it.
    pub fn find_file(&self, i: usize, name: &str) -> Option<PathBuf> {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.exists().then(|| p.to_path_buf());
        }
        self.search[self.nodes[i].search].iter().map(|d| d.join(p)).find(|c| c.is_file())
    }

    /// The folders searched for files named by node `i`.
    pub fn search_folders(&self, i: usize) -> &[PathBuf] {
        &self.search[self.nodes[i].search]
    }
}

/// The attributes each element may have; anything else is an error.
fn allowed_attrs(tag: &str) -> Option<&'static [&'static str]> {
    Some(match tag {
        "scene" => &["version"],
        "default" => &["name", "value"],
        "path" => &["value"],
        "include" => &["filename"],
        "ref" => &["id", "name"],
        "integrator" | "sensor" | "film" | "sampler" | "rfilter" | "shape" | "bsdf" | "emitter" | "texture"
        | "medium" | "phase" | "volume" => &["type", "id", "name"],
        "float" | "integer" | "boolean" | "string" | "rgb" => &["name", "value"],
        "spectrum" => &["name", "value", "filename"],
        "point" | "vector" => &["name", "value", "x", "y", "z"],
        "transform" => &["name"],
        "translate" => &["x", "y", "z", "value"],
        "rotate" => &["x", "y", "z", "angle", "value"],
        "scale" => &["x", "y", "z", "value"],
        "matrix" => &["value"],
        "lookat" => &["origin", "target", "up"],
        _ => return None,
    })
}

struct Resolver<'a> {
    params: HashMap<String, String>,
    used_params: HashSet<String>,
    cli: &'a Defines,
    lenient: bool,
    out: Resolved,
    include_stack: Vec<PathBuf>,
    main_dir: PathBuf,
    /// Folders given by `<path>` so far, newest first.
    paths: Vec<PathBuf>,
    /// Search list for (file folder, current paths), memoised.
    search_ids: HashMap<Vec<PathBuf>, usize>,
    /// Folders searched after the scene's own (`--models`, the fetch cache).
    extra: Vec<PathBuf>,
}

/// Resolves the parsed main scene file `root` (read from `path`) with the command-line definitions `defines`
/// and any extra folders to search last (`--models`, the fetch cache).
pub fn resolve(
    root: &Element,
    path: &Path,
    defines: &Defines,
    extra_folders: &[PathBuf],
    lenient: bool,
) -> Result<Resolved, LoadError> {
    let main_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut r = Resolver {
        params: defines.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
        used_params: HashSet::new(),
        cli: defines,
        lenient,
        out: Resolved { nodes: Vec::new(), root: 0, ids: HashMap::new(), search: Vec::new(), warnings: Vec::new() },
        include_stack: vec![canonical(path)],
        main_dir,
        paths: Vec::new(),
        search_ids: HashMap::new(),
        extra: extra_folders.to_vec(),
    };
    if root.tag != "scene" {
        return Err(err(root, format!("the root element must be <scene>, found <{}>", root.tag)));
    }
    check_version(root)?;
    let root_idx = r.push_node(root, &root.attrs, None);
    let children = r.children_of_scene(root, path)?;
    r.out.nodes[root_idx].children = children;
    r.out.root = root_idx;
    r.link_refs()?;
    for (name, _) in r.cli.iter() {
        if !r.used_params.contains(name) {
            let e = LoadError::general(format!(
                "-D {name}=...: the scene has no parameter '{name}' (no <default name=\"{name}\"> and no ${name})"
            ));
            r.unsupported(e)?;
        }
    }
    Ok(r.out)
}

fn canonical(p: &Path) -> PathBuf {
    p.canonicalize().unwrap_or_else(|_| p.to_path_buf())
}

fn err(e: &Element, msg: impl Into<String>) -> LoadError {
    LoadError { location: Some(e.location()), message: msg.into() }
}

fn attr_err(e: &Element, a: &Attr, msg: impl Into<String>) -> LoadError {
    LoadError::at(&e.file, Position::LineCol(a.line, a.col), msg)
}

/// Mitsuba 2 and 3 scenes share the names raylab reads; 0.x scenes use older ones (`toWorld`, `sampleCount`).
fn check_version(e: &Element) -> Result<(), LoadError> {
    let Some(v) = e.attr("version") else {
        return Err(err(e, "<scene> needs a version attribute, e.g. version=\"3.0.0\""));
    };
    let major = v.value.split('.').next().and_then(|m| m.trim().parse::<u32>().ok());
    match major {
        Some(2 | 3) => Ok(()),
        Some(0 | 1) => Err(attr_err(
            e,
            v,
            format!("scene version {} uses Mitsuba 0.x names; only versions 2.x and 3.x are supported", v.value),
        )),
        _ => Err(attr_err(e, v, format!("unsupported scene version '{}' (expected 2.x or 3.x)", v.value))),
    }
}

impl Resolver<'_> {
    fn unsupported(&mut self, e: LoadError) -> Result<(), LoadError> {
        if self.lenient {
            self.out.warnings.push(e);
            Ok(())
        } else {
            Err(e)
        }
    }

    /// Replaces each `$name` in `s` by its parameter value.
    fn substitute(&mut self, e: &Element, a: &Attr) -> Result<String, LoadError> {
        let s = &a.value;
        if !s.contains('$') {
            return Ok(s.clone());
        }
        let mut out = String::with_capacity(s.len());
        let mut rest = s.as_str();
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let len = after.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(after.len());
            let name = &after[..len];
            if name.is_empty() {
                return Err(attr_err(e, a, format!("'$' not followed by a parameter name in '{s}'")));
            }
            let Some(v) = self.params.get(name) else {
                return Err(attr_err(
                    e,
                    a,
                    format!(
                        "undefined parameter ${name} (declare <default name=\"{name}\" value=\"...\"/> or pass -D {name}=...)"
                    ),
                ));
            };
            self.used_params.insert(name.to_string());
            out.push_str(v);
            rest = &after[len..];
        }
        out.push_str(rest);
        Ok(out)
    }

    fn search_list(&mut self, file_dir: &Path) -> usize {
        let mut list: Vec<PathBuf> = self.paths.clone();
        for d in [file_dir.to_path_buf(), self.main_dir.clone()].into_iter().chain(self.extra.iter().cloned()) {
            if !list.contains(&d) {
                list.push(d);
            }
        }
        if let Some(&i) = self.search_ids.get(&list) {
            return i;
        }
        self.out.search.push(list.clone());
        let i = self.out.search.len() - 1;
        self.search_ids.insert(list, i);
        i
    }

    fn push_node(&mut self, e: &Element, attrs: &[Attr], search: Option<usize>) -> usize {
        let search = search.unwrap_or_else(|| {
            let dir = e.file.parent().map(Path::to_path_buf).unwrap_or_default();
            self.search_list(&dir)
        });
        self.out.nodes.push(Node {
            tag: e.tag.clone(),
            attrs: attrs.to_vec(),
            children: Vec::new(),
            location: e.location(),
            search,
            target: None,
        });
        self.out.nodes.len() - 1
    }

    /// The children of a `<scene>` element (the main one or an included one), with defaults, paths and
    /// includes handled.
    fn children_of_scene(&mut self, scene: &Element, file: &Path) -> Result<Vec<usize>, LoadError> {
        let file_dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut out = Vec::new();
        for c in &scene.children {
            match c.tag.as_str() {
                "default" => {
                    self.check_attrs(c)?;
                    let (Some(name), Some(value)) = (c.attr("name"), c.attr("value")) else {
                        return Err(err(c, "<default> needs name and value"));
                    };
                    let value_str = self.substitute(c, value)?;
                    let n = name.value.trim();
                    if n.is_empty() || !n.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_') {
                        return Err(attr_err(c, name, format!("bad parameter name '{}'", name.value)));
                    }
                    if self.cli.get_str(n).is_some() {
                        self.used_params.insert(n.to_string());
                    }
                    self.params.entry(n.to_string()).or_insert(value_str);
                }
                "path" => {
                    self.check_attrs(c)?;
                    let Some(v) = c.attr("value") else { return Err(err(c, "<path> needs a value")) };
                    let v = self.substitute(c, v)?;
                    let dir = file_dir.join(v);
                    if !dir.is_dir() {
                        let e = err(c, format!("<path> folder '{}' does not exist", dir.display()));
                        self.unsupported(e)?;
                    }
                    self.paths.insert(0, dir);
                }
                "include" => {
                    self.check_attrs(c)?;
                    let Some(a) = c.attr("filename") else { return Err(err(c, "<include> needs a filename")) };
                    let name = self.substitute(c, a)?;
                    let search = self.search_list(&file_dir);
                    let found = {
                        let p = Path::new(&name);
                        if p.is_absolute() {
                            p.is_file().then(|| p.to_path_buf())
                        } else {
                            self.out.search[search].iter().map(|d| d.join(p)).find(|c| c.is_file())
                        }
                    };
                    let Some(inc_path) = found else {
                        return Err(attr_err(c, a, format!("included file '{name}' not found")));
                    };
                    let canon = canonical(&inc_path);
                    if self.include_stack.contains(&canon) {
                        return Err(attr_err(c, a, format!("'{name}' includes itself (directly or indirectly)")));
                    }
                    if self.include_stack.len() >= MAX_INCLUDE_DEPTH {
                        return Err(attr_err(c, a, format!("includes are nested more than {MAX_INCLUDE_DEPTH} deep")));
                    }
                    let inc = parse_file(&inc_path)?;
                    if inc.tag != "scene" {
                        return Err(err(&inc, format!("an included file's root must be <scene>, found <{}>", inc.tag)));
                    }
                    check_version(&inc)?;
                    self.include_stack.push(canon);
                    let kids = self.children_of_scene(&inc, &inc_path)?;
                    self.include_stack.pop();
                    out.extend(kids);
                }
                _ => out.push(self.element(c)?),
            }
        }
        Ok(out)
    }

    fn check_attrs(&mut self, e: &Element) -> Result<bool, LoadError> {
        let Some(allowed) = allowed_attrs(&e.tag) else {
            let msg = format!("unsupported element <{}>", e.tag);
            self.unsupported(err(e, msg))?;
            return Ok(false);
        };
        for a in &e.attrs {
            if !allowed.contains(&a.name.as_str()) {
                let msg = format!("unexpected attribute '{}' on <{}>", a.name, e.tag);
                return Err(attr_err(e, a, msg));
            }
        }
        Ok(true)
    }

    /// Any element below the scene level.
    fn element(&mut self, e: &Element) -> Result<usize, LoadError> {
        if matches!(e.tag.as_str(), "default" | "path" | "include" | "scene") {
            return Err(err(e, format!("<{}> is only allowed directly inside <scene>", e.tag)));
        }
        let known = self.check_attrs(e)?;
        let mut attrs = Vec::with_capacity(e.attrs.len());
        for a in &e.attrs {
            attrs.push(Attr { value: self.substitute(e, a)?, ..a.clone() });
        }
        let idx = self.push_node(e, &attrs, None);
        if !known {
            // Lenient: keep the node (the builder skips it) without looking inside.
            return Ok(idx);
        }
        if let Some(id) = self.out.nodes[idx].attr("id").map(str::to_string)
            && e.tag != "ref"
        {
            if let Some(&prev) = self.out.ids.get(&id) {
                let at = self.out.nodes[prev].location.clone();
                return Err(err(e, format!("duplicate id '{id}' (first declared at {at})")));
            }
            self.out.ids.insert(id, idx);
        }
        let mut kids = Vec::with_capacity(e.children.len());
        for c in &e.children {
            kids.push(self.element(c)?);
        }
        self.out.nodes[idx].children = kids;
        Ok(idx)
    }

    fn link_refs(&mut self) -> Result<(), LoadError> {
        for i in 0..self.out.nodes.len() {
            if self.out.nodes[i].tag != "ref" {
                continue;
            }
            let n = &self.out.nodes[i];
            let Some(id) = n.attr("id") else { return Err(n.error("<ref> needs an id")) };
            let Some(&t) = self.out.ids.get(id) else {
                return Err(LoadError {
                    location: Some(n.attr_location("id")),
                    message: format!("reference to unknown id '{id}'"),
                });
            };
            if !n.children.is_empty() {
                return Err(n.error("<ref> cannot have children"));
            }
            self.out.nodes[i].target = Some(t);
        }
        Ok(())
    }
}
