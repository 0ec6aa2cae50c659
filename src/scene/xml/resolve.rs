//! Stage 2: resolve what makes a scene file more than a tree. `<default>` and `$name` substitution (a `-D
//! name=value` from the command line wins over the file's default), `<include>` (spliced in place, each file's
//! relative names still resolved against the main scene's folder, as Mitsuba does), `<path>` (folders searched
//! for files named later), and `id`/`<ref>` (checked to point at a declared object; forward references are
//! allowed, as in Mitsuba's cbox-rgb.xml). The result is an arena of nodes with final attribute values, each
//! ref linked to its target, ready for building.
//!
//! A scene file is untrusted input, so everything that could make it grow is bounded, each bound an error
//! that names it: substituted values ([`MAX_VALUE_BYTES`] each, [`MAX_EXPANDED_BYTES`] in all, so `<default>`s
//! doubling one another cannot explode), includes ([`MAX_INCLUDE_DEPTH`] deep, [`MAX_INCLUDES`] in all,
//! [`SCENE_FILE_LIMIT`] bytes read in all, so files including each other several times cannot fan out),
//! `<path>` folders ([`MAX_PATHS`]) and nodes ([`MAX_NODES`]). References must not form a cycle, through any
//! kind of element, and the tree they unfold to is bounded in depth ([`MAX_DEPTH`]) and size
//! ([`MAX_UNFOLDED`]), so the builder, which follows them recursively, always ends.

use super::parse::{Attr, Element, MAX_DEPTH, parse_str};
use crate::scene::Defines;
use crate::scene::error::{LoadError, Location, Position, SCENE_FILE_LIMIT, line_col, read_file_limited};
use crate::text::quote;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Deepest chain of includes accepted.
pub const MAX_INCLUDE_DEPTH: usize = 16;

/// Most `<include>`s resolved for one scene, counting a file included twice twice.
pub const MAX_INCLUDES: usize = 1024;

/// Longest attribute or `<default>` value after `$name` substitution: 1 MiB.
pub const MAX_VALUE_BYTES: usize = 1 << 20;

/// Most bytes produced by `$name` substitution over the whole scene: 64 MiB.
pub const MAX_EXPANDED_BYTES: usize = 64 << 20;

/// Most `<path>` folders in one scene.
pub const MAX_PATHS: usize = 64;

/// Most resolved nodes (elements, includes spliced in).
pub const MAX_NODES: usize = 1 << 20;

/// Most warnings kept under `--lenient`; the rest are counted in one last warning.
pub const MAX_WARNINGS: usize = 1000;

/// Most elements the tree unfolds to when every `<ref>` is replaced by what it refers to.
pub const MAX_UNFOLDED: u64 = 1 << 24;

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
    /// The included scene files read, in order (the main file is the caller's).
    pub files: Vec<PathBuf>,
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
        "alias" => &["id", "as"],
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
    /// The search list last used for the files of each folder, and the number of `<path>`s it was made with.
    search_of_dir: HashMap<PathBuf, (usize, usize)>,
    /// Folders searched after the scene's own (`--models`, the fetch cache).
    extra: Vec<PathBuf>,
    /// `<include>`s resolved so far.
    includes: usize,
    /// Bytes of included files read so far.
    included_bytes: u64,
    /// Bytes produced by substitution so far.
    expanded: usize,
    /// Warnings past [`MAX_WARNINGS`], counted only.
    dropped_warnings: usize,
    /// `<alias id="A" as="B"/>`s: (A, B, where), applied once every id is known.
    aliases: Vec<(String, String, Location)>,
}

/// Resolves the parsed main scene file `root` (read from `path`) with the command-line definitions `defines`
/// and any extra folders to search last (`--models`, the fetch cache).
pub fn resolve(
    root: Element,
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
        out: Resolved {
            nodes: Vec::new(),
            root: 0,
            ids: HashMap::new(),
            search: Vec::new(),
            warnings: Vec::new(),
            files: Vec::new(),
        },
        include_stack: vec![canonical(path)],
        main_dir,
        paths: Vec::new(),
        search_ids: HashMap::new(),
        search_of_dir: HashMap::new(),
        extra: extra_folders.to_vec(),
        includes: 0,
        included_bytes: 0,
        expanded: 0,
        dropped_warnings: 0,
        aliases: Vec::new(),
    };
    if root.tag != "scene" {
        return Err(err(&root, format!("the root element must be <scene>, found <{}>", root.tag)));
    }
    let mut root = root;
    check_version(&mut root, &mut r.out.warnings)?;
    let attrs = std::mem::take(&mut root.attrs);
    let root_idx = r.push_node(&mut root, attrs)?;
    let children = r.children_of_scene(root, path)?;
    r.out.nodes[root_idx].children = children;
    r.out.root = root_idx;
    r.apply_aliases()?;
    r.link_refs()?;
    check_reference_graph(&r.out)?;
    for (name, _) in r.cli.iter() {
        if !r.used_params.contains(name) {
            let e = LoadError::general(format!(
                "-D {name}=...: the scene has no parameter '{name}' (no <default name=\"{name}\"> and no ${name})"
            ));
            r.unsupported(e)?;
        }
    }
    if r.dropped_warnings > 0 {
        let n = r.dropped_warnings;
        r.out.warnings.push(LoadError::file(path, format!("{n} more warnings like the ones above (not shown)")));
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

/// Checks the file's version; a file before 2.0.0 (Mitsuba 0.x names) is upgraded in memory as Mitsuba 3 does
/// ([`super::upgrade`]), with a note.
fn check_version(e: &mut Element, notes: &mut Vec<LoadError>) -> Result<(), LoadError> {
    let Some(v) = e.attr("version") else {
        return Err(err(e, "<scene> needs a version attribute, e.g. version=\"3.0.0\""));
    };
    let major = v.value.split('.').next().and_then(|m| m.trim().parse::<u32>().ok());
    match major {
        Some(2 | 3) => Ok(()),
        Some(0 | 1) => {
            notes.push(attr_err(
                e,
                v,
                format!(
                    "scene version {}: Mitsuba 0.x names upgraded in memory as Mitsuba 3 does (toWorld → to_world, ...)",
                    quote(&v.value)
                ),
            ));
            super::upgrade::upgrade(e);
            Ok(())
        }
        _ => Err(attr_err(e, v, format!("unsupported scene version {} (expected 0.x to 3.x)", quote(&v.value)))),
    }
}

/// Checks that following children and references from any node never leads back to it (a cycle would make
/// the builder recurse without end), and that the tree it unfolds to stays within [`MAX_DEPTH`] levels and
/// [`MAX_UNFOLDED`] elements. One iterative depth-first pass, so a hostile graph cannot overflow the stack here
/// either.
fn check_reference_graph(r: &Resolved) -> Result<(), LoadError> {
    let n = r.nodes.len();
    let successors = |v: usize| -> &[usize] {
        let node = &r.nodes[v];
        if node.tag == "ref" { node.target.as_slice() } else { &node.children }
    };
    // 0: not visited; 1: on the current path; 2: done.
    let mut state = vec![0u8; n];
    let mut height = vec![0u32; n];
    let mut size = vec![0u64; n];
    let mut path: Vec<(usize, usize)> = Vec::new();
    for start in 0..n {
        if state[start] != 0 {
            continue;
        }
        state[start] = 1;
        path.push((start, 0));
        while let Some(top) = path.last_mut() {
            let (v, k) = *top;
            if let Some(&w) = successors(v).get(k) {
                top.1 += 1;
                match state[w] {
                    0 => {
                        state[w] = 1;
                        path.push((w, 0));
                    }
                    1 => return Err(cycle_error(r, &path, w)),
                    _ => {}
                }
                continue;
            }
            let kids = successors(v);
            height[v] = 1 + kids.iter().map(|&w| height[w]).max().unwrap_or(0);
            size[v] = kids.iter().fold(1u64, |acc, &w| acc.saturating_add(size[w]));
            let node = &r.nodes[v];
            if height[v] as usize > MAX_DEPTH + 1 {
                return Err(
                    node.error(format!("objects nest more than {MAX_DEPTH} levels deep once references are followed"))
                );
            }
            if size[v] > MAX_UNFOLDED {
                return Err(node.error(format!(
                    "references unfold this element into more than {MAX_UNFOLDED} elements (objects referring \
                     to objects that refer to others several times each)"
                )));
            }
            state[v] = 2;
            path.pop();
        }
    }
    Ok(())
}

/// The error for a cycle: the path from `w` to the top of `path` leads back to `w`.
fn cycle_error(r: &Resolved, path: &[(usize, usize)], w: usize) -> LoadError {
    let from = path.iter().position(|&(v, _)| v == w).unwrap_or(0);
    let cycle: Vec<usize> = path[from..].iter().map(|&(v, _)| v).collect();
    // The references along the cycle, by the ids they name.
    let ids: Vec<String> =
        cycle.iter().filter(|&&v| r.nodes[v].tag == "ref").filter_map(|&v| r.nodes[v].attr("id")).map(quote).collect();
    let last_ref = cycle.iter().rev().find(|&&v| r.nodes[v].tag == "ref").copied().unwrap_or(w);
    let target = &r.nodes[w];
    let what = match target.attr("id") {
        Some(id) => format!("<{} id={}> ({})", target.tag, quote(id), target.location),
        None => format!("<{}> ({})", target.tag, target.location),
    };
    let through = if ids.len() > 1 { format!(" through the ids {}", ids.join(" → ")) } else { String::new() };
    r.nodes[last_ref].error(format!(
        "reference cycle: this <ref> leads back to {what}, which contains it{through}; an object cannot contain \
         itself"
    ))
}

impl Resolver<'_> {
    fn unsupported(&mut self, e: LoadError) -> Result<(), LoadError> {
        if !self.lenient {
            return Err(e);
        }
        // A file of a million unknown elements should not make a million warnings.
        if self.out.warnings.len() < MAX_WARNINGS {
            self.out.warnings.push(e);
        } else {
            self.dropped_warnings += 1;
        }
        Ok(())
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
                return Err(attr_err(e, a, format!("'$' not followed by a parameter name in {}", quote(s))));
            }
            let Some(v) = self.params.get(name) else {
                let name = crate::text::shorten(name);
                return Err(attr_err(
                    e,
                    a,
                    format!(
                        "undefined parameter ${name} (declare <default name=\"{name}\" value=\"...\"/> or pass -D \
                         {name}=...)"
                    ),
                ));
            };
            if out.len() + v.len() > MAX_VALUE_BYTES {
                return Err(attr_err(
                    e,
                    a,
                    format!("the value grows past {MAX_VALUE_BYTES} bytes once its parameters are substituted"),
                ));
            }
            self.expanded += v.len();
            if self.expanded > MAX_EXPANDED_BYTES {
                return Err(attr_err(
                    e,
                    a,
                    format!("parameter substitution produces more than {MAX_EXPANDED_BYTES} bytes over the scene"),
                ));
            }
            self.used_params.insert(name.to_string());
            out.push_str(v);
            rest = &after[len..];
        }
        out.push_str(rest);
        Ok(out)
    }

    /// The search list for files named in a file of folder `file_dir`.
    fn search_list(&mut self, file_dir: &Path) -> usize {
        // The list changes only with a new `<path>`; remembering it per folder keeps this O(1) per node.
        if let Some(&(version, i)) = self.search_of_dir.get(file_dir)
            && version == self.paths.len()
        {
            return i;
        }
        let mut list: Vec<PathBuf> = self.paths.clone();
        for d in [file_dir.to_path_buf(), self.main_dir.clone()].into_iter().chain(self.extra.iter().cloned()) {
            if !list.contains(&d) {
                list.push(d);
            }
        }
        let i = match self.search_ids.get(&list) {
            Some(&i) => i,
            None => {
                self.out.search.push(list.clone());
                let i = self.out.search.len() - 1;
                self.search_ids.insert(list, i);
                i
            }
        };
        self.search_of_dir.insert(file_dir.to_path_buf(), (self.paths.len(), i));
        i
    }

    /// Adds the node of element `e` (whose tag and attributes are taken, to be moved rather than copied).
    fn push_node(&mut self, e: &mut Element, attrs: Vec<Attr>) -> Result<usize, LoadError> {
        if self.out.nodes.len() >= MAX_NODES {
            return Err(err(e, format!("the scene has more than {MAX_NODES} elements (includes counted in)")));
        }
        let dir = e.file.parent().unwrap_or(Path::new(""));
        let search = self.search_list(dir);
        self.out.nodes.push(Node {
            tag: std::mem::take(&mut e.tag),
            attrs,
            children: Vec::new(),
            location: e.location(),
            search,
            target: None,
        });
        Ok(self.out.nodes.len() - 1)
    }

    /// The children of a `<scene>` element (the main one or an included one), with defaults, paths and
    /// includes handled.
    fn children_of_scene(&mut self, scene: Element, file: &Path) -> Result<Vec<usize>, LoadError> {
        let file_dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut out = Vec::new();
        for c in scene.children {
            if !matches!(c.tag.as_str(), "default" | "path" | "include" | "alias") {
                out.push(self.element(c)?);
                continue;
            }
            let c = &c;
            match c.tag.as_str() {
                "default" => self.default(c)?,
                "alias" => {
                    self.check_attrs(c)?;
                    let (Some(id), Some(to)) = (c.attr("id"), c.attr("as")) else {
                        return Err(err(c, "<alias> needs id and as"));
                    };
                    let (id, to) = (self.substitute(c, id)?, self.substitute(c, to)?);
                    self.aliases.push((id, to, c.location()));
                }
                "path" => {
                    self.check_attrs(c)?;
                    let Some(v) = c.attr("value") else { return Err(err(c, "<path> needs a value")) };
                    if self.paths.len() >= MAX_PATHS {
                        return Err(attr_err(c, v, format!("more than {MAX_PATHS} <path> folders")));
                    }
                    let v = self.substitute(c, v)?;
                    // Beside the file naming it, else (as Mitsuba's file resolver does) in the folders searched
                    // so far: a fragment's `../../common` may be meant from the main scene's folder.
                    let search = self.search_list(&file_dir);
                    let dir = std::iter::once(file_dir.join(&v))
                        .chain(self.out.search[search].iter().map(|d| d.join(&v)))
                        .find(|d| d.is_dir())
                        .unwrap_or_else(|| file_dir.join(&v));
                    if !dir.is_dir() {
                        let e = err(c, format!("<path> folder {} does not exist", quote(&dir.to_string_lossy())));
                        self.unsupported(e)?;
                    }
                    self.paths.insert(0, dir);
                }
                _ => out.extend(self.include(c, &file_dir)?),
            }
        }
        Ok(out)
    }

    fn default(&mut self, c: &Element) -> Result<(), LoadError> {
        self.check_attrs(c)?;
        let (Some(name), Some(value)) = (c.attr("name"), c.attr("value")) else {
            return Err(err(c, "<default> needs name and value"));
        };
        let value_str = self.substitute(c, value)?;
        let n = name.value.trim();
        if n.is_empty() || !n.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_') {
            return Err(attr_err(
                c,
                name,
                format!("bad parameter name {} (letters, digits and '_' only)", quote(&name.value)),
            ));
        }
        if self.cli.get_str(n).is_some() {
            self.used_params.insert(n.to_string());
        }
        self.params.entry(n.to_string()).or_insert(value_str);
        Ok(())
    }

    /// The nodes of an included file, spliced in place of `<include>` `c` (in a file of folder `file_dir`).
    fn include(&mut self, c: &Element, file_dir: &Path) -> Result<Vec<usize>, LoadError> {
        self.check_attrs(c)?;
        let Some(a) = c.attr("filename") else { return Err(err(c, "<include> needs a filename")) };
        let name = self.substitute(c, a)?;
        let search = self.search_list(file_dir);
        let found = {
            let p = Path::new(&name);
            if p.is_absolute() {
                p.is_file().then(|| p.to_path_buf())
            } else {
                self.out.search[search].iter().map(|d| d.join(p)).find(|c| c.is_file())
            }
        };
        let Some(inc_path) = found else {
            return Err(attr_err(c, a, format!("included file {} not found", quote(&name))));
        };
        let canon = canonical(&inc_path);
        if self.include_stack.contains(&canon) {
            return Err(attr_err(c, a, format!("{} includes itself (directly or indirectly)", quote(&name))));
        }
        if self.include_stack.len() >= MAX_INCLUDE_DEPTH {
            return Err(attr_err(c, a, format!("includes are nested more than {MAX_INCLUDE_DEPTH} deep")));
        }
        self.includes += 1;
        if self.includes > MAX_INCLUDES {
            return Err(attr_err(c, a, format!("more than {MAX_INCLUDES} includes in the scene (counting repeats)")));
        }
        let bytes = read_file_limited(&inc_path, SCENE_FILE_LIMIT)?;
        self.included_bytes += bytes.len() as u64;
        if self.included_bytes > SCENE_FILE_LIMIT {
            return Err(attr_err(
                c,
                a,
                format!("the included files together are over the limit of {SCENE_FILE_LIMIT} bytes (repeats counted)"),
            ));
        }
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            let (l, col) = line_col(&bytes, e.valid_up_to());
            LoadError::at(&inc_path, Position::LineCol(l, col), "the file is not valid UTF-8 text")
        })?;
        let inc = parse_str(text, &inc_path)?;
        if inc.tag != "scene" {
            return Err(err(&inc, format!("an included file's root must be <scene>, found <{}>", inc.tag)));
        }
        let mut inc = inc;
        check_version(&mut inc, &mut self.out.warnings)?;
        self.out.files.push(inc_path.clone());
        self.include_stack.push(canon);
        let kids = self.children_of_scene(inc, &inc_path)?;
        self.include_stack.pop();
        Ok(kids)
    }

    fn check_attrs(&mut self, e: &Element) -> Result<bool, LoadError> {
        let Some(allowed) = allowed_attrs(&e.tag) else {
            let msg = format!("unsupported element <{}>", crate::text::shorten(&e.tag));
            self.unsupported(err(e, msg))?;
            return Ok(false);
        };
        for a in &e.attrs {
            if !allowed.contains(&a.name.as_str()) {
                let msg =
                    format!("unexpected attribute {} on <{}> (valid: {})", quote(&a.name), e.tag, allowed.join(", "));
                return Err(attr_err(e, a, msg));
            }
        }
        Ok(true)
    }

    /// Any element below the scene level, taken apart as it is resolved (so its strings move into the
    /// resolved node instead of being copied, and the parsed tree is freed as the resolved one grows).
    fn element(&mut self, mut e: Element) -> Result<usize, LoadError> {
        if matches!(e.tag.as_str(), "default" | "path" | "include" | "alias" | "scene") {
            return Err(err(&e, format!("<{}> is only allowed directly inside <scene>", e.tag)));
        }
        let known = self.check_attrs(&e)?;
        let mut attrs = std::mem::take(&mut e.attrs);
        for a in &mut attrs {
            if a.value.contains('$') {
                a.value = self.substitute(&e, a)?;
            }
        }
        let is_ref = e.tag == "ref";
        let idx = self.push_node(&mut e, attrs)?;
        if !known {
            // Lenient: keep the node (the builder skips it) without looking inside.
            return Ok(idx);
        }
        if let Some(id) = self.out.nodes[idx].attr("id").map(str::to_string)
            && !is_ref
        {
            if let Some(&prev) = self.out.ids.get(&id) {
                let at = self.out.nodes[prev].location.clone();
                return Err(self.out.nodes[idx].error(format!("duplicate id {} (first declared at {at})", quote(&id))));
            }
            self.out.ids.insert(id, idx);
        }
        let children = std::mem::take(&mut e.children);
        drop(e);
        let mut kids = Vec::with_capacity(children.len());
        for c in children {
            kids.push(self.element(c)?);
        }
        self.out.nodes[idx].children = kids;
        Ok(idx)
    }

    /// Makes each alias's second id name the object of its first (in document order, so an alias may name an
    /// earlier alias).
    fn apply_aliases(&mut self) -> Result<(), LoadError> {
        for (id, to, at) in std::mem::take(&mut self.aliases) {
            let here = |m: String| LoadError { location: Some(at.clone()), message: m };
            let Some(&target) = self.out.ids.get(&id) else {
                return Err(here(format!("<alias> of unknown id {}", quote(&id))));
            };
            if self.out.ids.contains_key(&to) {
                return Err(here(format!("<alias> as {}: that id is already declared", quote(&to))));
            }
            self.out.ids.insert(to, target);
        }
        Ok(())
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
                    message: format!("reference to unknown id {}", quote(id)),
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
