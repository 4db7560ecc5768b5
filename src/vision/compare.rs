//! Perceived facts against the truth: what is missing and what is extra.

use std::collections::BTreeSet;

/// Perceived facts against the truth.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    pub facts: Vec<String>,
    pub truth: Vec<String>,
    pub missing: Vec<String>,
    pub extra: Vec<String>,
}

impl Comparison {
    pub fn new(facts: &[String], truth: &[String]) -> Comparison {
        let f: BTreeSet<&String> = facts.iter().collect();
        let t: BTreeSet<&String> = truth.iter().collect();
        Comparison {
            facts: facts.to_vec(),
            truth: truth.to_vec(),
            missing: t.difference(&f).map(|s| s.to_string()).collect(),
            extra: f.difference(&t).map(|s| s.to_string()).collect(),
        }
    }
}
