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

/// Most XML nodes (elements, text runs, comments) read from one file: about 40 times what real scenes hold,
/// and a bound on the memory a file of tiny elements can take (some hundreds of bytes per node, over the
/// parse and the later stages).
pub const MAX_XML_NODES: u32 = 1 << 20;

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
    let opts = roxmltree::ParsingOptions { allow_dtd: false, nodes_limit: MAX_XML_NODES, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let p = e.pos();
        let msg = match e {
            roxmltree::Error::NodesLimitReached => format!(
                "more than {MAX_XML_NODES} XML nodes (elements, text runs, comments): the limit keeps a file \
                 from exhausting memory"
            ),
            e => format!("malformed XML: {}", crate::text::one_line(&e.to_string())),
        };
        LoadError::at(path, Position::LineCol(p.row, p.col), msg)
    })?;
    let file = Arc::new(path.to_path_buf());
    let mut pos = TextPositions { text, offset: 0, line: 1, col: 1 };
    convert(&mut pos, doc.root_element(), &file, 0)
}

/// Line and column of byte offsets, asked for in increasing order (document order): each call scans only
/// the text since the previous one, so positioning every node of a file costs one pass over it, where
/// roxmltree's `text_pos_at` rescans from the start each time (quadratic over a file). Lines and columns are
/// counted as roxmltree counts them: 1-based, columns in characters.
struct TextPositions<'t> {
    text: &'t str,
    offset: usize,
    line: u32,
    col: u32,
}

impl TextPositions<'_> {
    fn at(&mut self, offset: usize) -> (u32, u32) {
        let offset = offset.min(self.text.len());
        if offset < self.offset {
            // Out of order (not reached in document order): start again from the top.
            (self.offset, self.line, self.col) = (0, 1, 1);
        }
        for &b in &self.text.as_bytes()[self.offset..offset] {
            if b == b'\n' {
                self.line = self.line.saturating_add(1);
                self.col = 1;
            } else if b & 0xC0 != 0x80 {
                // Not a UTF-8 continuation byte: a character starts here.
                self.col = self.col.saturating_add(1);
            }
        }
        self.offset = offset;
        (self.line, self.col)
    }
}

fn convert(
    pos: &mut TextPositions,
    node: roxmltree::Node,
    file: &Arc<PathBuf>,
    depth: usize,
) -> Result<Element, LoadError> {
    let (line, col) = pos.at(node.range().start);
    let here = |l: u32, c: u32, msg: String| LoadError::at(file, Position::LineCol(l, c), msg);
    if depth > MAX_DEPTH {
        return Err(here(line, col, format!("elements are nested more than {MAX_DEPTH} deep")));
    }
    if node.tag_name().namespace().is_some() {
        let tag = crate::text::quote(node.tag_name().name());
        return Err(here(line, col, format!("unexpected XML namespace on element {tag}")));
    }
    let attrs = node
        .attributes()
        .map(|a| {
            let (line, col) = pos.at(a.range().start);
            Attr { name: a.name().to_string(), value: a.value().to_string(), line, col }
        })
        .collect();
    let mut children = Vec::new();
    for child in node.children() {
        if child.is_element() {
            children.push(convert(pos, child, file, depth + 1)?);
        } else if child.is_text() && child.text().is_some_and(|t| !t.trim().is_empty()) {
            let (l, c) = pos.at(child.range().start);
            return Err(here(l, c, format!("unexpected text inside <{}>", node.tag_name().name())));
        }
    }
    Ok(Element { tag: node.tag_name().name().to_string(), attrs, children, file: file.clone(), line, col })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_match_roxmltree() {
        let text = "<scene version=\"3\">\n  <é a=\"1\"\n b=\"2\"/>\t<x/>\n<y/></scene>";
        let doc = roxmltree::Document::parse(text).unwrap();
        let mut pos = TextPositions { text, offset: 0, line: 1, col: 1 };
        for n in doc.descendants() {
            let starts = std::iter::once(n.range().start).chain(n.attributes().map(|a| a.range().start));
            for s in starts {
                let p = doc.text_pos_at(s);
                assert_eq!(pos.at(s), (p.row, p.col), "offset {s}");
            }
        }
        assert_eq!(pos.at(0), (1, 1));
    }
}
