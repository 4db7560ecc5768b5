//! PDDL front-end: s-expression reader with spans, parser to the AST, type checker,
//! diagnostics rendering, canonical printer, and the soft-goal compilation.

pub mod ast;
pub mod patch;

pub use ast::*;
