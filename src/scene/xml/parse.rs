//! Stage 1: XML text to a tree of elements that remembers, for every element and attribute, its file, line and
//! column. Nothing is interpreted here but the XML itself.

use crate::scene::error::{LoadError, Location, Position, SCENE_FILE_LIMIT, read_file_limited};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Deepest element nesting accepted. Real scenes nest five or six levels; the limit keeps a hostile file from
/// exhausting the stack in the later, recursive stages.
pub const MAX_DEPTH: usize = 64;

/// An attribute and where its value starts.
#[derive(Clone, Debug)]
pub struct Attr {
    /// Name.
    pub name: String,
    /// Value, with XML entities decoded.
    pub value: String,
    /// Line and column of the attribute.
    pub line: u32,
    /// Column.
    pub col: u32,
}

/// An element with its attributes and child elements (text other than whitespace is an error; comments are
/// dropped).
#[derive(Clone, Debug)]
pub struct Element {
    /// Tag name.
    pub tag: String,
    /// Attributes in document order.
    pub attrs: Vec<Attr>,
    /// Child elements.
    pub children: Vec<Element>,
    /// The file it came from.
    pub file: Arc<PathBuf>,
    /// Line of the start tag.
    pub line: u32,
    /// Column of the start tag.
    pub col: u32,
}

impl Element {
    /// Where the element starts.
    pub fn location(&self) -> Location {
        Location { file: self.file.as_ref().clone(), position: Position::LineCol(self.line, self.col) }
    }

    /// The attribute `name`, if present.
    pub fn attr(&self, name: &str) -> Option<&Attr> {
        self.attrs.iter().find(|a| a.name == name)
    }
}

/// Reads and parses a scene file.
pub fn parse_file(path: &Path) -> Result<Element, LoadError> {
    let bytes = read_file_limited(path, SCENE_FILE_LIMIT)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let (l, c) = crate::scene::error::line_col(&bytes, e.valid_up_to());
        LoadError::at(path, Position::LineCol(l, c), "the file is not valid UTF-8 text")
    })?;
    parse_str(text, path)
}

/// Parses scene text; `path` names it in messages and is recorded in every element.
pub fn parse_str(text: &str, path: &Path) -> Result<Element, LoadError> {
    let opts = roxmltree::ParsingOptions { allow_dtd: false, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let p = e.pos();
        LoadError::at(path, Position::LineCol(p.row, p.col), format!("malformed XML: {e}"))
    })?;
    let file = Arc::new(path.to_path_buf());
    convert(&doc, doc.root_element(), &file, 0)
}

fn convert(
    doc: &roxmltree::Document,
    node: roxmltree::Node,
    file: &Arc<PathBuf>,
    depth: usize,
) -> Result<Element, LoadError> {
    let pos = doc.text_pos_at(node.range().start);
    let here = |l: u32, c: u32, msg: String| LoadError::at(file, Position::LineCol(l, c), msg);
    if depth > MAX_DEPTH {
        return Err(here(pos.row, pos.col, format!("elements are nested more than {MAX_DEPTH} deep")));
    }
    if node.tag_name().namespace().is_some() {
        return Err(here(pos.row, pos.col, format!("unexpected XML namespace on <{}>", node.tag_name().name())));
    }
    let attrs = node
        .attributes()
        .map(|a| {
            let p = doc.text_pos_at(a.range().start);
            Attr { name: a.name().to_string(), value: a.value().to_string(), line: p.row, col: p.col }
        })
        .collect();
    let mut children = Vec::new();
    for child in node.children() {
        if child.is_element() {
            children.push(convert(doc, child, file, depth + 1)?);
        } else if child.is_text() && child.text().is_some_and(|t| !t.trim().is_empty()) {
            let p = doc.text_pos_at(child.range().start);
            return Err(here(p.row, p.col, format!("unexpected text inside <{}>", node.tag_name().name())));
        }
    }
    Ok(Element {
        tag: node.tag_name().name().to_string(),
        attrs,
        children,
        file: file.clone(),
        line: pos.row,
        col: pos.col,
    })
}
