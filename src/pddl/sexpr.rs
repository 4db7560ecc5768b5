//! The s-expression reader: text to a tree of atoms and lists, each with its byte span.
//!
//! No recursion: lists are built with an explicit stack, and nesting deeper than [`MAX_DEPTH`]
//! is an error, so later recursive passes (parser, checker, printer, `Drop`) stay shallow.
//! `;` starts a comment that runs to the end of the line; `?` always starts a new atom.

use super::ast::Span;
use super::error::{ErrorKind, PddlError};

/// The deepest parenthesis nesting accepted. The IPC's files nest at most 10 deep; the limit keeps
/// every recursive pass over the AST (here and downstream) far from stack overflow, even in debug
/// builds on small thread stacks.
pub const MAX_DEPTH: usize = 64;

/// One s-expression. Atoms borrow their text from the source (not lower-cased).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SExpr<'a> {
    Atom(&'a str, Span),
    List(Vec<SExpr<'a>>, Span),
}

impl<'a> SExpr<'a> {
    /// Where this expression was written.
    pub fn span(&self) -> Span {
        match self {
            SExpr::Atom(_, s) | SExpr::List(_, s) => *s,
        }
    }

    /// The atom's text, if this is an atom.
    pub fn as_atom(&self) -> Option<&'a str> {
        match self {
            SExpr::Atom(t, _) => Some(t),
            SExpr::List(..) => None,
        }
    }

    /// The list's items, if this is a list.
    pub fn as_list(&self) -> Option<&[SExpr<'a>]> {
        match self {
            SExpr::List(items, _) => Some(items),
            SExpr::Atom(..) => None,
        }
    }

    /// A short description for "expected X, found Y" messages.
    pub fn describe(&self) -> String {
        match self {
            SExpr::Atom(t, _) => format!("`{t}`"),
            SExpr::List(items, _) => match items.first() {
                Some(SExpr::Atom(head, _)) => format!("a `({head} ...)` list"),
                Some(SExpr::List(..)) => "a list".to_string(),
                None => "`()`".to_string(),
            },
        }
    }
}

/// Which bytes may appear in an atom (name, variable, keyword or number).
const ATOM_BYTES: [bool; 256] = {
    let mut t = [false; 256];
    let mut b = 0;
    while b < 256 {
        let c = b as u8;
        t[b] = c.is_ascii_alphanumeric()
            || matches!(
                c,
                b'-' | b'_'
                    | b'?'
                    | b':'
                    | b'='
                    | b'<'
                    | b'>'
                    | b'+'
                    | b'*'
                    | b'/'
                    | b'.'
                    | b'!'
                    | b'@'
                    | b'['
                    | b']'
                    | b'#'
                    | b'$'
                    | b'%'
                    | b'&'
                    | b'^'
                    | b'~'
                    | b'\''
            );
        b += 1;
    }
    t
};

/// Whether `b` may appear in an atom.
#[inline]
fn is_atom_byte(b: u8) -> bool {
    ATOM_BYTES[b as usize]
}

/// Reads all top-level s-expressions of `text`.
pub fn read_all(text: &str) -> Result<Vec<SExpr<'_>>, PddlError> {
    let bytes = text.as_bytes();
    let mut top: Vec<SExpr<'_>> = Vec::new();
    // Open lists: their start offset and items so far.
    let mut stack: Vec<(usize, Vec<SExpr<'_>>)> = Vec::new();
    // A UTF-8 byte-order mark (editors on Windows write one) is not part of the text.
    let mut i = if text.starts_with('\u{feff}') { 3 } else { 0 };
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b' ' | b'\t' | b'\n' | b'\r' | 0x0c => i += 1,
            b';' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' => {
                if stack.len() >= MAX_DEPTH {
                    return Err(PddlError::new(
                        ErrorKind::TooDeep,
                        format!("parentheses nested deeper than {MAX_DEPTH} levels"),
                        Span::new(i, i + 1),
                    ));
                }
                stack.push((i, Vec::new()));
                i += 1;
            }
            b')' => {
                let Some((start, items)) = stack.pop() else {
                    return Err(PddlError::new(
                        ErrorKind::Unbalanced,
                        "unmatched `)`",
                        Span::new(i, i + 1),
                    ));
                };
                let list = SExpr::List(items, Span::new(start, i + 1));
                match stack.last_mut() {
                    Some((_, parent)) => parent.push(list),
                    None => top.push(list),
                }
                i += 1;
            }
            _ if is_atom_byte(b) => {
                let start = i;
                i += 1;
                // `?` always starts a new token, as in Fast Downward and VAL: `(aircraft?a)`
                // (the IPC's zenotravel) reads as `(aircraft ?a)`.
                while i < bytes.len() && is_atom_byte(bytes[i]) && bytes[i] != b'?' {
                    i += 1;
                }
                // Atom bytes are ASCII, so `start..i` is on char boundaries.
                let atom = SExpr::Atom(&text[start..i], Span::new(start, i));
                match stack.last_mut() {
                    Some((_, parent)) => parent.push(atom),
                    None => top.push(atom),
                }
            }
            _ => {
                let ch = text[i..].chars().next().unwrap_or('\u{fffd}');
                let len = ch.len_utf8().max(1);
                let shown = if ch.is_control() || ch == '\u{fffd}' {
                    format!("byte 0x{b:02x}")
                } else {
                    format!("character `{ch}`")
                };
                return Err(PddlError::new(
                    ErrorKind::Lexical,
                    format!("unexpected {shown}"),
                    Span::new(i, i + len),
                ));
            }
        }
    }
    if let Some((start, _)) = stack.last() {
        let depth = stack.len();
        return Err(PddlError::new(
            ErrorKind::Truncated,
            format!(
                "unexpected end of input: {depth} unclosed parenthes{}",
                if depth == 1 { "is" } else { "es" }
            ),
            Span::new(*start, *start + 1),
        )
        .with_note(Span::new(bytes.len(), bytes.len()), "input ends here"));
    }
    Ok(top)
}

/// Reads exactly one s-expression (e.g. a whole domain file, or a snippet).
pub fn read_one(text: &str) -> Result<SExpr<'_>, PddlError> {
    let mut all = read_all(text)?;
    if all.len() > 1 {
        let extra = all[1].span();
        return Err(PddlError::new(
            ErrorKind::Unbalanced,
            format!("unexpected {} after the end of the expression", all[1].describe()),
            extra,
        ));
    }
    all.pop().ok_or_else(|| {
        PddlError::new(
            ErrorKind::Empty,
            "empty input: no PDDL expression found",
            Span::new(0, text.len().min(1)),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_nested_lists_with_spans() {
        let e = read_one("(a (b c) ; x\n d)").unwrap();
        let items = e.as_list().unwrap();
        assert_eq!(items.len(), 3);
        assert_eq!(items[1].span(), Span::new(3, 8));
        assert_eq!(items[2].as_atom(), Some("d"));
        let bom = read_one("\u{feff}(a)").unwrap();
        assert_eq!(bom.span(), Span::new(3, 6));
    }

    #[test]
    fn errors_have_kinds() {
        let cases = [
            ("", ErrorKind::Empty),
            ("(a", ErrorKind::Truncated),
            ("a)", ErrorKind::Unbalanced),
            ("(a) (b)", ErrorKind::Unbalanced),
            ("(a \u{1} b)", ErrorKind::Lexical),
            ("(a \"s\")", ErrorKind::Lexical),
            ("(a \u{feff})", ErrorKind::Lexical),
        ];
        for (text, kind) in cases {
            assert_eq!(read_one(text).unwrap_err().kind, kind, "{text:?}");
        }
        let deep = "(".repeat(10_000) + &")".repeat(10_000);
        assert_eq!(read_one(&deep).unwrap_err().kind, ErrorKind::TooDeep);
    }
}
