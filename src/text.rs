//! User input inside messages, made safe to print: every quoted value is capped at [`QUOTE_LIMIT`] characters
//! and control characters are escaped, so an error about a 10 MB token, or about a value holding newlines or
//! terminal escape codes, stays one readable line. Also the one plural helper, so counts read "1 vertex",
//! "3 vertices".

use std::borrow::Cow;

/// Longest quoted input, in characters, that a message shows whole.
pub const QUOTE_LIMIT: usize = 100;

/// Longest message, in characters, that [`one_line`] passes on whole.
pub const MESSAGE_LIMIT: usize = 1000;

/// True for characters that must not reach a terminal as they are: control characters (newlines, escape
/// codes) and the invisible bidirectional overrides that can make printed text read differently.
fn needs_escape(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200e}' | '\u{200f}' | '\u{061c}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

fn push_escaped(out: &mut String, c: char) {
    if needs_escape(c) {
        out.extend(c.escape_default());
    } else {
        out.push(c);
    }
}

/// `s` between single quotes, escaped, and cut after [`QUOTE_LIMIT`] characters with its full length said:
/// `'abc'`, or `'aaaa…' (10485760 bytes)`.
pub fn quote(s: &str) -> String {
    quote_head(s, s.len(), false)
}

/// `s` with control and bidirectional characters escaped, whole (for paths, which must be shown in full).
pub fn escape(s: &str) -> Cow<'_, str> {
    if !s.chars().any(needs_escape) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        push_escaped(&mut out, c);
    }
    Cow::Owned(out)
}

/// `s` escaped and cut after [`QUOTE_LIMIT`] characters (with "…"), for names shown without quotes.
pub fn shorten(s: &str) -> Cow<'_, str> {
    if s.len() <= QUOTE_LIMIT && !s.chars().any(needs_escape) {
        return Cow::Borrowed(s);
    }
    let mut out = String::new();
    let mut chars = s.chars();
    for c in chars.by_ref().take(QUOTE_LIMIT) {
        push_escaped(&mut out, c);
    }
    if chars.next().is_some() {
        out.push('…');
    }
    Cow::Owned(out)
}

/// [`quote`] of bytes that may not be UTF-8 (invalid sequences shown as U+FFFD).
pub fn quote_bytes(b: &[u8]) -> String {
    // Only the first characters are shown, so only the first bytes are converted.
    let head = &b[..b.len().min(4 * QUOTE_LIMIT + 4)];
    quote_head(&String::from_utf8_lossy(head), b.len(), head.len() < b.len())
}

/// Quotes the start of a value of `total` bytes; `more`: the value goes on past `head`.
fn quote_head(head: &str, total: usize, more: bool) -> String {
    let mut out = String::with_capacity(head.len().min(QUOTE_LIMIT * 2) + 2);
    out.push('\'');
    let mut chars = head.chars();
    for c in chars.by_ref().take(QUOTE_LIMIT) {
        push_escaped(&mut out, c);
    }
    if more || chars.next().is_some() {
        out.push_str(&format!("…' ({total} bytes)"));
    } else {
        out.push('\'');
    }
    out
}

/// `n` and the noun in the right number: `plural(1, "vertex", "vertices")` is "1 vertex".
pub fn plural(n: impl Into<u128>, one: &str, many: &str) -> String {
    let n = n.into();
    format!("{n} {}", if n == 1 { one } else { many })
}

/// A message made fit for one line of a terminal: control characters escaped, each single-quoted part longer
/// than [`QUOTE_LIMIT`] characters cut, and the whole cut after [`MESSAGE_LIMIT`] characters. Messages built
/// with [`quote`] pass through unchanged.
pub fn one_line(msg: &str) -> Cow<'_, str> {
    let clean = msg.chars().count() <= MESSAGE_LIMIT
        && !msg.chars().any(needs_escape)
        && msg.split('\'').skip(1).step_by(2).all(|q| q.chars().count() <= QUOTE_LIMIT);
    if clean {
        return Cow::Borrowed(msg);
    }
    let mut out = String::with_capacity(msg.len().min(2 * MESSAGE_LIMIT));
    let mut quoted = 0usize; // characters inside the current quote, or 0 outside
    let mut inside = false;
    let mut shown = 0usize;
    for c in msg.chars() {
        if shown >= MESSAGE_LIMIT {
            out.push_str(" …");
            break;
        }
        if c == '\'' {
            if inside && quoted > QUOTE_LIMIT {
                out.push('…');
            }
            inside = !inside;
            quoted = 0;
            out.push(c);
            shown += 1;
            continue;
        }
        if inside {
            quoted += 1;
            if quoted > QUOTE_LIMIT {
                continue;
            }
        }
        push_escaped(&mut out, c);
        shown += 1;
    }
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_are_capped_and_escaped() {
        assert_eq!(quote("abc"), "'abc'");
        assert_eq!(quote("a\nb\u{1b}[2J"), "'a\\nb\\u{1b}[2J'");
        let long = "x".repeat(10_000_000);
        let q = quote(&long);
        assert!(q.len() < 130 && q.ends_with("(10000000 bytes)"), "{q}");
        let q = quote_bytes(long.as_bytes());
        assert!(q.len() < 130 && q.ends_with("(10000000 bytes)"), "{q}");
        assert_eq!(quote_bytes(b"a\xffb"), "'a\u{fffd}b'");
    }

    #[test]
    fn plurals() {
        assert_eq!(plural(1u32, "vertex", "vertices"), "1 vertex");
        assert_eq!(plural(0u32, "vertex", "vertices"), "0 vertices");
        assert_eq!(plural(3usize as u64, "vertex", "vertices"), "3 vertices");
    }

    #[test]
    fn messages_become_one_short_line() {
        assert!(matches!(one_line("bad value 'x' at f:1:2"), Cow::Borrowed(_)));
        let long = format!("bad value '{}' here", "y".repeat(5000));
        let m = one_line(&long);
        assert!(m.len() < 200 && m.ends_with("…' here"), "{m}");
        assert_eq!(one_line("two\nlines"), "two\\nlines");
        let huge = "z ".repeat(10_000);
        assert!(one_line(&huge).chars().count() <= MESSAGE_LIMIT + 2);
    }
}
