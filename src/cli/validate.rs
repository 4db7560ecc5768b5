//! `cogent validate DOMAIN PROBLEM PLANFILE [--json]`: checks a plan against the PDDL semantics.

use crate::cli::exit;
use crate::pddl::load::{load_files, LoadError};
use crate::validate::{validate, Plan, ValidationReport};
use clap::Args;
use std::path::PathBuf;

/// Validate an IPC plan file (one `(action arg ...)` per line; comments and the cost line are
/// optional) against a domain and problem: every step's precondition, the effects, the goal,
/// the cost and the violated preferences.
///
/// Exit codes: 0 the plan is valid; 1 it is invalid (the failing step, the unsatisfied condition
/// and repair advice are printed); 2 input error (unreadable file, PDDL or plan syntax error).
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// The domain file.
    pub domain: PathBuf,
    /// The problem file.
    pub problem: PathBuf,
    /// The plan file (IPC form, as Fast Downward's sas_plan).
    pub plan: PathBuf,
    /// Print the validation report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs `cogent validate`; returns the exit code.
pub fn run(args: ValidateArgs) -> anyhow::Result<i32> {
    let (domain, problem) = match load_files(&args.domain, &args.problem) {
        Ok(dp) => dp,
        Err(e @ LoadError::Io { .. }) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
        Err(e @ LoadError::Invalid { .. }) => {
            eprint!("{e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let text = match crate::pddl::input::read_capped(&args.plan) {
        Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", args.plan.display());
            return Ok(exit::INPUT_ERROR);
        }
    };
    let plan = match Plan::parse(&text) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {}: {e}", args.plan.display());
            return Ok(exit::INPUT_ERROR);
        }
    };
    let report = validate(&domain, &problem, &plan);
    // Costs are summed saturating: a sum at the bound is an overflow, not a cost.
    if report.action_cost == i64::MAX || report.metric == i64::MAX || report.metric == i64::MIN {
        eprintln!(
            "error: {}: the plan's cost overflows a 64-bit integer; no cost can be reported",
            args.plan.display()
        );
        return Ok(exit::INPUT_ERROR);
    }
    if report.valid {
        if let Some((line, claimed)) = claimed_cost(&text) {
            if claimed != report.action_cost {
                eprintln!(
                    "warning: {}:{line}: the plan file says `; cost = {claimed}`, but the plan costs {}",
                    args.plan.display(),
                    report.action_cost
                );
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", render(&report, &plan));
    }
    Ok(if report.valid { exit::OK } else { exit::INVALID })
}

/// The cost a plan file states on its `; cost = N ...` line (Fast Downward's form), with the
/// 1-based line.
fn claimed_cost(text: &str) -> Option<(usize, i64)> {
    let text = text.replace("\r\n", "\n").replace('\r', "\n");
    text.lines().enumerate().find_map(|(i, l)| {
        let rest = l.trim().strip_prefix(';')?.trim_start().strip_prefix("cost")?;
        let rest = rest.trim_start().strip_prefix('=')?.trim_start();
        let n = rest.split_whitespace().next()?;
        n.parse::<i64>().ok().map(|v| (i + 1, v))
    })
}

/// The human-readable report.
fn render(report: &ValidationReport, plan: &[crate::validate::PlanStep]) -> String {
    let mut out = String::new();
    let kind = if report.unit_cost { "unit cost" } else { "general cost" };
    match &report.failure {
        None => {
            out.push_str(&format!(
                "Plan valid: {} step{}, cost {} ({kind})",
                report.steps,
                if report.steps == 1 { "" } else { "s" },
                report.action_cost
            ));
            if report.metric != report.action_cost || !report.violated_preferences.is_empty() {
                out.push_str(&format!(", metric {}", report.metric));
            }
            out.push('\n');
        }
        Some(f) => {
            match (f.step, &f.action) {
                (Some(n), Some(a)) => {
                    let line = plan.get(n.saturating_sub(1)).map(|s| s.line).unwrap_or(0);
                    out.push_str(&format!(
                        "Plan invalid: step {n} {} (line {line}): {}\n",
                        crate::pddl::input::echo(a),
                        crate::pddl::input::echo_at(&f.reason, 1000)
                    ));
                }
                _ => out.push_str(&format!(
                    "Plan invalid: {}\n",
                    crate::pddl::input::echo_at(&f.reason, 1000)
                )),
            }
            for u in &f.unsatisfied {
                out.push_str(&format!("  unsatisfied: {u}\n"));
            }
            for a in &f.advice {
                out.push_str(&format!("  advice: {a}\n"));
            }
        }
    }
    if !report.violated_preferences.is_empty() {
        out.push_str(&format!(
            "Violated preferences: {}\n",
            report.violated_preferences.join(", ")
        ));
    }
    out
}
