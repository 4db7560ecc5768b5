//! `cogent check DOMAIN [PROBLEM]`: parse and type-check only, printing diagnostics.

use crate::cli::exit;
use crate::pddl::load::{load_domain, load_files, LoadError};
use crate::pddl::printer::{print_domain, print_problem};
use clap::Args;
use std::path::PathBuf;

/// Parse and type-check a PDDL domain (and optionally a problem), printing diagnostics as
/// `file:line:col` with a source snippet.
///
/// Exit codes: 0 clean; 1 diagnostics were printed; 2 a file could not be read.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The domain file.
    pub domain: PathBuf,
    /// A problem file to check against the domain.
    pub problem: Option<PathBuf>,
    /// When clean, print the canonical PDDL (as fingerprinted) instead of the summary.
    #[arg(long)]
    pub print: bool,
}

/// Runs `cogent check`; returns the exit code.
pub fn run(args: CheckArgs) -> anyhow::Result<i32> {
    let result = match &args.problem {
        Some(problem) => load_files(&args.domain, problem).map(|(d, p)| {
            if args.print {
                return format!("{}\n{}", print_domain(&d), print_problem(&p));
            }
            format!(
                "{}: ok (domain `{}`: {} actions, {} predicates)\n{}: ok (problem `{}`: {} objects, {} initial facts, {} preferences)",
                args.domain.display(),
                d.name,
                d.actions.len(),
                d.predicates.len(),
                problem.display(),
                p.name,
                p.objects.len(),
                p.init.len(),
                p.preferences.len()
            )
        }),
        None => load_domain(&args.domain).map(|d| {
            if args.print {
                return print_domain(&d);
            }
            format!(
                "{}: ok (domain `{}`: {} actions, {} predicates)",
                args.domain.display(),
                d.name,
                d.actions.len(),
                d.predicates.len()
            )
        }),
    };
    match result {
        Ok(summary) => {
            println!("{}", summary.trim_end());
            Ok(exit::OK)
        }
        Err(e @ LoadError::Io { .. }) => {
            eprintln!("error: {e}");
            Ok(exit::INPUT_ERROR)
        }
        Err(e @ LoadError::Invalid { .. }) => {
            let n = e.diagnostic_count();
            print!("{e}");
            println!("{n} error{}", if n == 1 { "" } else { "s" });
            Ok(exit::INVALID)
        }
    }
}
