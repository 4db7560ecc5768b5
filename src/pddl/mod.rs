//! PDDL front-end: s-expression reader with spans, parser to the AST, type checker,
//! diagnostics rendering, canonical printer, the soft-goal compilation, and plans (`plan.rs`:
//! [`Plan`], the one plan type every layer passes on, and the IPC plan-file reader and printer).

pub mod ast;
pub mod check;
pub mod error;
pub mod input;
pub mod load;
pub mod parser;
pub mod patch;
pub mod plan;
pub mod printer;
pub mod sexpr;
pub mod soft_goals;
mod spans;
pub mod types;

pub use ast::*;
pub use check::{
    check_condition, check_domain, check_effect, check_goal_condition, check_init_atom,
    check_problem,
};
pub use error::{line_col, render_all, ErrorKind, PddlError};
pub use load::{load_domain, load_files, LoadError};
pub use parser::{
    parse_condition, parse_domain, parse_effect, parse_literal, parse_preference_snippet,
    parse_problem, Literal,
};
pub use plan::{format_plan, parse_plan, Plan, PlanParseError, PlanStep};
pub use printer::{print_domain, print_problem};
pub use soft_goals::compile_soft_goals;
pub use types::TypeHierarchy;

/// The problem with its initial atoms replaced by `atoms` (ground atoms in PDDL text, e.g. a
/// validator's or a perceiver's state); numeric values are kept. Text that is not a ground atom
/// is skipped.
pub fn with_initial_state(problem: &Problem, atoms: &[String]) -> Problem {
    let mut next = problem.clone();
    next.init = atoms
        .iter()
        .filter_map(|a| parse_literal(a).ok())
        .filter(|l| l.positive)
        .map(|l| InitItem::Atom(l.atom))
        .chain(problem.init.iter().filter(|i| matches!(i, InitItem::Assign { .. })).cloned())
        .collect();
    next
}
