//! The offline goal parser: lexical matching of a natural-language goal against the task's
//! ground atoms. "Heat the soup and put it back on the counter" becomes
//! `(food-hot soup-bowl)` and `(at_item soup-bowl kitchen-counter)`.
//!
//! The text is split into clauses; each clause is matched against every reachable ground atom:
//! every argument must be named in the clause (a word of the object's name, or a pronoun standing
//! for the previous clause's object) and the predicate must match a word of the clause (directly,
//! through a small table of synonyms, or — for spatial predicates — through a preposition).

use std::collections::BTreeSet;

/// Words that say nothing about which atom is meant.
const STOP: &[&str] = &[
    "the", "a", "an", "of", "please", "then", "and", "it", "them", "its", "robot", "make", "sure",
    "that", "is", "be", "get", "me", "my", "some", "with", "up", "down", "should", "must",
];

/// (word in the text, token it stands for in predicate names).
const SYNONYMS: &[(&str, &str)] = &[
    ("heat", "hot"),
    ("heated", "hot"),
    ("warm", "hot"),
    ("warmed", "hot"),
    ("hot", "hot"),
    ("opened", "open"),
    ("uncap", "open"),
    ("uncapped", "open"),
    ("close", "closed"),
    ("shut", "closed"),
    ("closed", "closed"),
    ("cold", "cold"),
    ("chilled", "cold"),
    ("clean", "clean"),
    ("cleaned", "clean"),
    ("wash", "clean"),
    ("washed", "clean"),
    ("cooked", "cooked"),
    ("cook", "cooked"),
    ("hold", "holding"),
    ("carry", "holding"),
    ("inspect", "inspected"),
    ("inspected", "inspected"),
    ("correct", "correct"),
    ("right", "correct"),
    ("turn", "on"),
    ("switched", "on"),
    ("bring", "holding"),
    ("fetch", "holding"),
    ("grab", "holding"),
];

/// Prepositions and verbs that make a spatial predicate (`at`, `on`, `in`, ...) match.
const SPATIAL_WORDS: &[&str] =
    &["on", "onto", "at", "in", "into", "inside", "to", "back", "put", "place", "bring", "leave"];
const SPATIAL_PREDICATE_TOKENS: &[&str] =
    &["at", "on", "in", "item", "inside", "platform", "placed", "location"];
const PRONOUNS: &[&str] = &["it", "them", "this", "that", "one"];

fn words(s: &str) -> Vec<String> {
    s.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

fn name_tokens(s: &str) -> Vec<String> {
    s.split(['-', '_']).filter(|w| !w.is_empty()).map(str::to_lowercase).collect()
}

fn singular(w: &str) -> String {
    if w.len() > 3 && w.ends_with('s') && !w.ends_with("ss") {
        w[..w.len() - 1].to_string()
    } else {
        w.to_string()
    }
}

/// One parsed clause's best atom, with how sure the match is.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalMatch {
    pub clause: String,
    pub atom: String,
    pub score: f64,
}

/// How much a reading that already holds loses against one that does not (a predicate word is
/// worth 2, a whole argument 1): enough to break near ties, never a clear match.
const HOLDS_PENALTY: f64 = 0.25;

/// What an argument named in full by its compound name scores (a partial naming scores the
/// share of its words named, at most 1): "cube-a" names cube-a better than "cube" names cube-b.
const FULL_NAME: f64 = 1.5;

/// What the parser knows of the task besides its atoms.
#[derive(Clone, Debug, Default)]
pub struct GoalContext {
    /// Atoms that hold in the initial state: a reading made of them changes nothing, so it
    /// loses near ties.
    pub holds: BTreeSet<String>,
    /// The task's agents: an agent argument may go unnamed ("bring me a beer": the robot holds
    /// it).
    pub agents: BTreeSet<String>,
    /// Atoms never to choose (readings already offered and passed over).
    pub avoid: BTreeSet<String>,
}

/// Matches `text` against ground atoms (`(pred a b)` strings, e.g. a grounded task's facts).
/// Returns one atom per clause that has a qualifying match, in clause order.
pub fn parse_goal(text: &str, atoms: &[String]) -> Vec<GoalMatch> {
    parse_goal_in(text, atoms, &GoalContext::default())
}

/// [`parse_goal`] knowing the task: atoms that already hold lose near ties, agent arguments
/// may go unnamed, and the atoms of `ctx.avoid` are never chosen.
pub fn parse_goal_in(text: &str, atoms: &[String], ctx: &GoalContext) -> Vec<GoalMatch> {
    let parsed: Vec<(String, Vec<String>)> = atoms
        .iter()
        .filter_map(|a| {
            if ctx.avoid.contains(a.trim()) {
                return None;
            }
            let inner = a.trim().strip_prefix('(')?.strip_suffix(')')?;
            if inner.starts_with("not ") {
                return None;
            }
            let mut it = inner.split_whitespace().map(str::to_string);
            let pred = it.next()?;
            Some((pred, it.collect()))
        })
        .collect();
    let lower = text.to_lowercase();
    let clauses: Vec<String> = lower
        .split([',', ';', '.'])
        .flat_map(|c| c.split(" and ").map(str::to_string).collect::<Vec<_>>())
        .flat_map(|c| c.split(" then ").map(str::to_string).collect::<Vec<_>>())
        .map(|c| c.trim().to_string())
        .filter(|c| !c.is_empty())
        .collect();
    let objects: BTreeSet<&str> =
        parsed.iter().flat_map(|(_, args)| args.iter().map(String::as_str)).collect();
    let mut out = Vec::new();
    let mut last_objects: Vec<String> = Vec::new();
    for clause in clauses {
        let ws: Vec<String> = words(&clause);
        // An object named in full by a compound name ("cube-b") spends its words on being
        // named: they count neither as predicate words (else `correct-cube-on-platform` reads
        // "cube-b on platform-b" better than `on-platform` does) nor as a partial naming of
        // another object (the "b" of platform-b does not name cube-b). A one-word name
        // ("fridge") stays a word like any other: "the beer in the fridge" is `in-fridge`.
        let names: Vec<&str> = clause
            .split(|c: char| !(c.is_alphanumeric() || c == '-' || c == '_'))
            .filter(|w| !w.is_empty())
            .collect();
        let named: BTreeSet<&str> = names
            .iter()
            .copied()
            .filter(|w| w.contains(['-', '_']) && objects.contains(w))
            .collect();
        let predicate_words: Vec<String> =
            names.iter().filter(|w| !named.contains(*w)).flat_map(|w| words(w)).collect();
        let content: BTreeSet<String> = predicate_words
            .iter()
            .filter(|w| !STOP.contains(&w.as_str()))
            .map(|w| singular(w))
            .collect();
        let mut mapped: BTreeSet<String> = content.clone();
        for w in &predicate_words {
            for (from, to) in SYNONYMS {
                if w == from {
                    mapped.insert((*to).to_string());
                }
            }
        }
        let has_pronoun = ws.iter().any(|w| PRONOUNS.contains(&w.as_str()));
        let spatial = ws.iter().any(|w| SPATIAL_WORDS.contains(&w.as_str()));
        let mut best: Option<(f64, String, Vec<String>)> = None;
        for (pred, args) in &parsed {
            let ptoks = name_tokens(pred);
            let pred_hits = ptoks.iter().filter(|t| mapped.contains(*t)).count();
            let is_spatial = ptoks.iter().any(|t| SPATIAL_PREDICATE_TOKENS.contains(&t.as_str()));
            if pred_hits == 0 && !(spatial && is_spatial) {
                continue;
            }
            let mut arg_score = 0.0;
            let mut ok = true;
            for a in args {
                let toks = name_tokens(a);
                let hits = toks.iter().filter(|t| content.contains(*t)).count();
                if named.contains(a.as_str()) {
                    arg_score += FULL_NAME;
                } else if hits > 0 {
                    arg_score += hits as f64 / toks.len() as f64;
                } else if has_pronoun && last_objects.contains(a) {
                    arg_score += 0.5;
                } else if ctx.agents.contains(a) {
                    arg_score += 0.25;
                } else {
                    ok = false;
                    break;
                }
            }
            if !ok {
                continue;
            }
            let score = pred_hits as f64 * 2.0 + if pred_hits == 0 { 0.5 } else { 0.0 } + arg_score
                - 0.01 * ptoks.len() as f64;
            let atom = if args.is_empty() {
                format!("({pred})")
            } else {
                format!("({pred} {})", args.join(" "))
            };
            // What already holds is a weaker reading (it changes nothing), not a forbidden one:
            // a clear match that holds still wins, and is then reported as holding.
            let score = if ctx.holds.contains(&atom) { score - HOLDS_PENALTY } else { score };
            if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
                best = Some((score, atom, args.clone()));
            }
        }
        if let Some((score, atom, args)) = best {
            if !args.is_empty() {
                last_objects = args;
            }
            out.push(GoalMatch { clause, atom, score });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn atoms(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn microwave_goal_with_a_pronoun() {
        let a = atoms(&[
            "(food-hot soup-bowl)",
            "(at_item soup-bowl kitchen-counter)",
            "(at_item soup-bowl microwave-loc)",
            "(at robot1 kitchen-counter)",
            "(door-open microwave1)",
        ]);
        let m = parse_goal("Heat the soup and put it back on the counter", &a);
        let got: Vec<&str> = m.iter().map(|g| g.atom.as_str()).collect();
        assert_eq!(got, vec!["(food-hot soup-bowl)", "(at_item soup-bowl kitchen-counter)"]);
    }

    #[test]
    fn beer_goal() {
        let a = atoms(&[
            "(bottle-open beer-bottle)",
            "(item-at beer-bottle table)",
            "(item-at beer-bottle fridge)",
            "(item-at bottle-opener table)",
            "(fridge-open)",
        ]);
        let m = parse_goal("open a beer and put it on the table", &a);
        let got: Vec<&str> = m.iter().map(|g| g.atom.as_str()).collect();
        assert_eq!(got, vec!["(bottle-open beer-bottle)", "(item-at beer-bottle table)"]);
    }

    #[test]
    fn a_reading_that_already_holds_loses_and_can_be_passed_over() {
        let a = atoms(&[
            "(in-fridge beer-bottle)",
            "(holding robot beer-bottle)",
            "(item-at beer-bottle table)",
        ]);
        let ctx = GoalContext {
            holds: ["(in-fridge beer-bottle)".to_string()].into(),
            agents: ["robot".to_string()].into(),
            avoid: BTreeSet::new(),
        };
        let first = parse_goal_in("bring me a beer", &a, &ctx);
        assert_eq!(
            first.iter().map(|m| m.atom.as_str()).collect::<Vec<_>>(),
            vec!["(holding robot beer-bottle)"]
        );
        let next = GoalContext { avoid: ["(holding robot beer-bottle)".to_string()].into(), ..ctx };
        let second = parse_goal_in("bring me a beer", &a, &next);
        assert_eq!(
            second.iter().map(|m| m.atom.as_str()).collect::<Vec<_>>(),
            vec!["(in-fridge beer-bottle)"]
        );
    }

    #[test]
    fn an_object_named_in_full_does_not_lend_its_words_to_a_predicate() {
        let a = atoms(&[
            "(on-platform cube-a platform-a)",
            "(on-platform cube-b platform-b)",
            "(on-platform cube-a platform-b)",
            "(correct-cube-on-platform cube-a platform-b)",
            "(correct-cube-on-platform cube-b platform-b)",
        ]);
        let m = parse_goal("cube-b on platform-b", &a);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].atom, "(on-platform cube-b platform-b)");
        let m = parse_goal("put cube-a on platform-b", &a);
        assert_eq!(m[0].atom, "(on-platform cube-a platform-b)");
        let m = parse_goal("the correct cube on platform-b", &a);
        assert!(m[0].atom.starts_with("(correct-cube-on-platform "), "{m:?}");
    }

    #[test]
    fn nothing_matches_gibberish() {
        let a = atoms(&["(food-hot soup-bowl)"]);
        assert!(parse_goal("xyzzy plugh", &a).is_empty());
    }
}
