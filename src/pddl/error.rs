//! Diagnostics of the PDDL front-end: one error type with a kind, a message and a source span,
//! rendered as `file:line:col` plus a snippet with a caret by `codespan-reporting`.

use super::ast::Span;
use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, Config};
use std::fmt;

/// What went wrong, coarsely: stable names (see [`ErrorKind::as_str`]) used by tests and tools.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ErrorKind {
    /// A character that cannot start or continue a token, or bytes that are not UTF-8.
    Lexical,
    /// Well-formed s-expressions that are not the PDDL construct expected here.
    Syntax,
    /// A `)` without a matching `(`, or text after the closing parenthesis of the definition.
    Unbalanced,
    /// The input ends inside an open parenthesis.
    Truncated,
    /// The input holds no s-expression at all.
    Empty,
    /// Parentheses nested deeper than [`crate::pddl::sexpr::MAX_DEPTH`].
    TooDeep,
    /// A `:requirements` flag Cogent does not support.
    UnsupportedRequirement,
    /// A construct outside the supported fragment (numeric fluents, durative actions, ...).
    Unsupported,
    UndefinedType,
    UndefinedPredicate,
    UndefinedFunction,
    UndefinedConstant,
    UndefinedObject,
    UndefinedVariable,
    UndefinedPreference,
    ArityMismatch,
    TypeMismatch,
    /// Two definitions of the same action, predicate, type, object, parameter, ...
    Duplicate,
    /// The problem's `(:domain NAME)` is not the domain it was checked against.
    DomainMismatch,
    /// A `:metric` that is not a linear combination of `(total-cost)` and `(is-violated p)`.
    NonLinearMetric,
    /// A misuse of `total-cost` (used as a predicate argument, decreased, assigned twice, ...).
    InvalidCost,
}

impl ErrorKind {
    /// A stable kebab-case name, e.g. `undefined-type`.
    pub fn as_str(&self) -> &'static str {
        use ErrorKind::*;
        match self {
            Lexical => "lexical",
            Syntax => "syntax",
            Unbalanced => "unbalanced",
            Truncated => "truncated",
            Empty => "empty",
            TooDeep => "too-deep",
            UnsupportedRequirement => "unsupported-requirement",
            Unsupported => "unsupported",
            UndefinedType => "undefined-type",
            UndefinedPredicate => "undefined-predicate",
            UndefinedFunction => "undefined-function",
            UndefinedConstant => "undefined-constant",
            UndefinedObject => "undefined-object",
            UndefinedVariable => "undefined-variable",
            UndefinedPreference => "undefined-preference",
            ArityMismatch => "arity-mismatch",
            TypeMismatch => "type-mismatch",
            Duplicate => "duplicate",
            DomainMismatch => "domain-mismatch",
            NonLinearMetric => "non-linear-metric",
            InvalidCost => "invalid-cost",
        }
    }
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One diagnostic: kind, human message, where, and optional secondary locations
/// (e.g. "first defined here").
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct PddlError {
    pub kind: ErrorKind,
    pub message: String,
    pub span: Span,
    /// Secondary labels: a span and what it shows.
    pub notes: Vec<(Span, String)>,
}

impl PddlError {
    /// A diagnostic without secondary labels.
    pub fn new(kind: ErrorKind, message: impl Into<String>, span: Span) -> Self {
        PddlError { kind, message: message.into(), span, notes: Vec::new() }
    }

    /// Adds a secondary label.
    pub fn with_note(mut self, span: Span, note: impl Into<String>) -> Self {
        self.notes.push((span, note.into()));
        self
    }

    /// `(line, column)` of the start of the span (1-based), in `source`.
    pub fn line_col(&self, source: &str) -> (usize, usize) {
        line_col(source, self.span.start)
    }

    /// Renders `file:line:col: error[kind]: message` with a source snippet and a caret, without
    /// colours. Synthetic spans (built by code) render without a snippet.
    pub fn render(&self, file_name: &str, source: &str) -> String {
        let (line, col) = self.line_col(source);
        let mut out = String::new();
        if self.span.is_synthetic() && !source.is_empty() {
            out.push_str(&format!("{file_name}: error[{}]: {}\n", self.kind, self.message));
            return out;
        }
        out.push_str(&format!(
            "{file_name}:{line}:{col}: error[{}]: {}\n",
            self.kind, self.message
        ));
        let (shown, primary, windowed) = display_source(source, self.span);
        let file = SimpleFile::new(file_name, shown.as_str());
        let clamp = |s: Span| {
            let start = floor_char_boundary(&shown, s.start.min(shown.len()));
            let end = floor_char_boundary(&shown, s.end.min(shown.len())).max(start);
            start..end
        };
        let mut labels = vec![Label::primary((), clamp(primary))];
        if !windowed {
            for (span, note) in &self.notes {
                if !span.is_synthetic() {
                    labels.push(Label::secondary((), clamp(*span)).with_message(note.clone()));
                }
            }
        }
        let diagnostic = Diagnostic::error()
            .with_code(self.kind.as_str())
            .with_message(&self.message)
            .with_labels(labels);
        let mut buffer = String::new();
        let config = Config::default();
        match term::emit_to_string(&mut buffer, &config, &file, &diagnostic) {
            // The first line repeats the header above ("error[kind]: message"); keep the body.
            // A windowed snippet's `┌─` line would give the window's column, not the real one.
            Ok(()) => {
                let body = buffer.split_once('\n').map(|(_, body)| body).unwrap_or("");
                for line in body.lines() {
                    if !(windowed && line.contains("┌─")) {
                        out.push_str(line);
                        out.push('\n');
                    }
                }
            }
            Err(_) => {
                // The snippet is a convenience; the location line above is already complete.
            }
        }
        out
    }
}

/// Lines longer than this are shown as a window around the error.
const MAX_SHOWN_LINE: usize = 200;

/// The text to show in snippets: control characters blanked (so binary junk cannot drive the
/// terminal), and a very long line cut to a window around `span` (line numbers preserved).
/// Returns the text, the span in it, and whether it was windowed.
fn display_source(source: &str, span: Span) -> (String, Span, bool) {
    let blank = |s: &str| -> String {
        s.chars().map(|c| if c.is_control() && c != '\n' && c != '\t' { ' ' } else { c }).collect()
    };
    let start = floor_char_boundary(source, span.start.min(source.len()));
    let line_start = source[..start].rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line_end = source[start..].find('\n').map(|i| start + i).unwrap_or(source.len());
    if line_end - line_start <= MAX_SHOWN_LINE {
        // Blanking maps each control character (one byte) to a space: offsets are unchanged.
        return (blank(source), span, false);
    }
    let ws = floor_char_boundary(source, start.saturating_sub(MAX_SHOWN_LINE / 2).max(line_start));
    let we = floor_char_boundary(source, (start + MAX_SHOWN_LINE / 2).min(line_end));
    let lines_before = source[..line_start].bytes().filter(|&b| b == b'\n').count();
    let mut shown = "\n".repeat(lines_before);
    let offset = shown.len();
    shown.push_str(&blank(&source[ws..we]));
    let end = span.end.clamp(start, we);
    (shown, Span::new(offset + start - ws, offset + end - ws), true)
}

/// The largest char boundary `<= i` (so spans into non-ASCII text never split a character).
fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// 1-based `(line, column)` of byte `offset` in `source`; the column counts characters.
/// Offsets past the end map to the end.
pub fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(source, offset.min(source.len()));
    let before = &source[..offset];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let col = source[line_start..offset].chars().count() + 1;
    (line, col)
}

/// Renders a list of diagnostics, one after the other.
pub fn render_all(errors: &[PddlError], file_name: &str, source: &str) -> String {
    errors.iter().map(|e| e.render(file_name, source)).collect::<Vec<_>>().join("")
}
