//! PDDL front-end: s-expression reader with spans, parser to the AST, type checker,
//! diagnostics rendering, canonical printer, and the soft-goal compilation.

pub mod ast;
pub mod error;
pub mod parser;
pub mod patch;
pub mod sexpr;

pub use ast::*;
pub use error::{line_col, render_all, ErrorKind, PddlError};
pub use parser::{
    parse_condition, parse_domain, parse_effect, parse_literal, parse_preference_snippet,
    parse_problem, Literal,
};
