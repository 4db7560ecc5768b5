//! Plan files in the IPC form that Fast Downward writes (`sas_plan`) and VAL reads:
//! one `(action arg ...)` per line, `;` comments, an optional `; cost = N (unit cost)` line.
//!
//! The reader is forgiving about what people and language models write around a plan (blank
//! lines, comments, upper case, a `0:` step-number prefix, several steps on one line, the
//! `name(arg, arg)` call form the seed paper's LLM replies use) and strict about everything
//! else: every error names its line and column.

use std::fmt;

/// One step of a plan: an action name and its arguments, lower-cased. Two steps are equal when
/// their actions and arguments are (the line a step was read from does not count).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct PlanStep {
    /// The action's name, lower-cased.
    pub action: String,
    /// The arguments (object names), lower-cased.
    pub args: Vec<String>,
    /// The 1-based line the step was read from (0 for steps built by code).
    pub line: usize,
}

impl PlanStep {
    /// A step built by code (no source line).
    pub fn new(
        action: impl Into<String>,
        args: impl IntoIterator<Item = impl Into<String>>,
    ) -> Self {
        PlanStep {
            action: action.into().to_lowercase(),
            args: args.into_iter().map(|a| a.into().to_lowercase()).collect(),
            line: 0,
        }
    }
}

impl PartialEq for PlanStep {
    fn eq(&self, other: &PlanStep) -> bool {
        self.action == other.action && self.args == other.args
    }
}

impl Eq for PlanStep {}

impl std::hash::Hash for PlanStep {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.action.hash(h);
        self.args.hash(h);
    }
}

impl fmt::Display for PlanStep {
    /// `(action arg ...)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}", self.action)?;
        for a in &self.args {
            write!(f, " {a}")?;
        }
        f.write_str(")")
    }
}

/// A plan: its steps in order. The one plan type every layer passes on (planner reports, LLM
/// fixed plans, cache rows, hybrid events, sessions, the simulator, the TUI). Text becomes a
/// `Plan` once, where it enters (plan files, LLM replies, stored rows: [`Plan::parse`],
/// [`Plan::from_lines`]), and is printed once where it leaves.
///
/// It serializes as the array of its steps in IPC form, `["(move r a b)", ...]`, so sessions,
/// cache rows and JSON output read the same as plans of strings. Two plans are equal when their
/// steps are (the lines they were read from do not count).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Plan {
    steps: Vec<PlanStep>,
}

impl Plan {
    pub fn new(steps: Vec<PlanStep>) -> Plan {
        Plan { steps }
    }

    /// Reads an IPC plan (see [`parse_plan`]).
    pub fn parse(text: &str) -> Result<Plan, PlanParseError> {
        parse_plan(text).map(Plan::new)
    }

    /// Reads a plan given as lines of IPC steps (an LLM reply's or a stored row's array); the
    /// lines are read as one plan file, so errors name the line of the array.
    pub fn from_lines<S: AsRef<str>>(lines: &[S]) -> Result<Plan, PlanParseError> {
        let text: Vec<&str> = lines.iter().map(|l| l.as_ref()).collect();
        Plan::parse(&text.join("\n"))
    }

    pub fn steps(&self) -> &[PlanStep] {
        &self.steps
    }

    pub fn steps_mut(&mut self) -> &mut Vec<PlanStep> {
        &mut self.steps
    }

    pub fn into_steps(self) -> Vec<PlanStep> {
        self.steps
    }

    /// The steps in IPC form, one string each.
    pub fn lines(&self) -> Vec<String> {
        self.steps.iter().map(|s| s.to_string()).collect()
    }

    /// The steps in IPC form, one per line (no trailing newline, no cost line).
    pub fn text(&self) -> String {
        self.lines().join("\n")
    }

    /// Appends `other`'s steps.
    pub fn extend(&mut self, other: Plan) {
        self.steps.extend(other.steps);
    }
}

impl std::ops::Deref for Plan {
    type Target = [PlanStep];
    fn deref(&self) -> &[PlanStep] {
        &self.steps
    }
}

impl From<Vec<PlanStep>> for Plan {
    fn from(steps: Vec<PlanStep>) -> Plan {
        Plan::new(steps)
    }
}

impl FromIterator<PlanStep> for Plan {
    fn from_iter<I: IntoIterator<Item = PlanStep>>(iter: I) -> Plan {
        Plan::new(iter.into_iter().collect())
    }
}

impl<'a> IntoIterator for &'a Plan {
    type Item = &'a PlanStep;
    type IntoIter = std::slice::Iter<'a, PlanStep>;
    fn into_iter(self) -> Self::IntoIter {
        self.steps.iter()
    }
}

impl fmt::Display for Plan {
    /// The steps in IPC form, one per line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.steps.iter().enumerate() {
            if i > 0 {
                f.write_str("\n")?;
            }
            write!(f, "{s}")?;
        }
        Ok(())
    }
}

impl serde::Serialize for Plan {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.steps.iter().map(|step| step.to_string()))
    }
}

impl<'de> serde::Deserialize<'de> for Plan {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Plan, D::Error> {
        let lines = Vec::<String>::deserialize(d)?;
        Plan::from_lines(&lines).map_err(|e| serde::de::Error::custom(format!("plan: {e}")))
    }
}

/// Why a plan file could not be read. Lines and columns are 1-based.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PlanParseError {
    /// A `(` whose step does not end on the same line.
    #[error("line {line}, column {column}: `(` is not closed on this line (one step per line)")]
    Unclosed { line: usize, column: usize },
    /// A `)` with no step open.
    #[error("line {line}, column {column}: `)` without a matching `(`")]
    Unopened { line: usize, column: usize },
    /// A `(` inside a step: steps are flat.
    #[error("line {line}, column {column}: nested `(` inside a step")]
    Nested { line: usize, column: usize },
    /// `()`: a step without an action name.
    #[error("line {line}, column {column}: empty step `()`")]
    EmptyStep { line: usize, column: usize },
    /// Text that is neither a step nor a comment.
    #[error(
        "line {line}, column {column}: expected `(action arg ...)` or a `;` comment, found `{}`",
        crate::pddl::input::echo(found)
    )]
    Unexpected { line: usize, column: usize, found: String },
    /// A name with characters PDDL names cannot have.
    #[error(
        "line {line}, column {column}: `{}` is not a valid PDDL name",
        crate::pddl::input::echo(name)
    )]
    BadName { line: usize, column: usize, name: String },
}

impl PlanParseError {
    /// The 1-based line of the error.
    pub fn line(&self) -> usize {
        match self {
            PlanParseError::Unclosed { line, .. }
            | PlanParseError::Unopened { line, .. }
            | PlanParseError::Nested { line, .. }
            | PlanParseError::EmptyStep { line, .. }
            | PlanParseError::Unexpected { line, .. }
            | PlanParseError::BadName { line, .. } => *line,
        }
    }
}

/// Reads an IPC plan. Everything after `;` on a line is a comment; names are lower-cased. A
/// leading byte-order mark is skipped, and lines may end in LF, CR LF or a lone CR.
pub fn parse_plan(text: &str) -> Result<Vec<PlanStep>, PlanParseError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let text = text.replace("\r\n", "\n").replace('\r', "\n");
    let mut steps = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let code = match raw.find(';') {
            Some(at) => &raw[..at],
            None => raw,
        };
        parse_line(code, line, &mut steps)?;
    }
    Ok(steps)
}

/// A character offset → 1-based column.
fn column(code: &str, byte: usize) -> usize {
    code.get(..byte).map_or(byte, |p| p.chars().count()) + 1
}

fn is_name_char(c: char) -> bool {
    c.is_alphanumeric()
        || matches!(
            c,
            '-' | '_'
                | '.'
                | '@'
                | '?'
                | '!'
                | '$'
                | '%'
                | '&'
                | '*'
                | '+'
                | '/'
                | '<'
                | '='
                | '>'
                | '~'
                | '^'
        )
}

fn check_name(name: &str, code: &str, byte: usize, line: usize) -> Result<String, PlanParseError> {
    if name.chars().all(is_name_char) && !name.is_empty() {
        Ok(name.to_lowercase())
    } else {
        Err(PlanParseError::BadName { line, column: column(code, byte), name: name.to_string() })
    }
}

/// Splits `s` (starting at byte `base` of the line) into whitespace-separated words with offsets.
fn words(s: &str, base: usize) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in s.char_indices() {
        if c.is_whitespace() {
            if let Some(st) = start.take() {
                out.push((base + st, &s[st..i]));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(st) = start {
        out.push((base + st, &s[st..]));
    }
    out
}

fn parse_line(code: &str, line: usize, steps: &mut Vec<PlanStep>) -> Result<(), PlanParseError> {
    let mut rest_start = 0;
    loop {
        let rest = &code[rest_start..];
        let trimmed = rest.trim_start();
        if trimmed.is_empty() {
            return Ok(());
        }
        let at = rest_start + (rest.len() - trimmed.len());
        let first = trimmed.chars().next().unwrap_or(' ');
        if first == '(' {
            rest_start = parse_paren_step(code, at, line, steps)?;
        } else if first == ')' {
            return Err(PlanParseError::Unopened { line, column: column(code, at) });
        } else if let Some(after) = step_number_prefix(trimmed) {
            // `0: (move a b)` or `0.000: (move a b) [1]` (VAL's timestamped form).
            rest_start = at + after;
        } else if let Some(end) = parse_call_step(code, at, line, steps)? {
            rest_start = end;
        } else if trimmed.starts_with('[') && trimmed.contains(']') {
            // A duration `[1]` after a timestamped step.
            let close = trimmed.find(']').map_or(trimmed.len(), |c| c + 1);
            rest_start = at + close;
        } else {
            let found: String =
                trimmed.split_whitespace().next().unwrap_or("").chars().take(40).collect();
            return Err(PlanParseError::Unexpected { line, column: column(code, at), found });
        }
    }
}

/// If `s` starts with `<number>:`, the byte length of that prefix.
fn step_number_prefix(s: &str) -> Option<usize> {
    let digits = s.find(|c: char| !(c.is_ascii_digit() || c == '.'))?;
    if digits > 0 && s[digits..].starts_with(':') {
        Some(digits + 1)
    } else {
        None
    }
}

/// Parses `(name arg ...)` starting at `open` (the `(`); returns the byte after the `)`.
fn parse_paren_step(
    code: &str,
    open: usize,
    line: usize,
    steps: &mut Vec<PlanStep>,
) -> Result<usize, PlanParseError> {
    let body_start = open + 1;
    let body = &code[body_start..];
    let mut close = None;
    for (i, c) in body.char_indices() {
        match c {
            ')' => {
                close = Some(i);
                break;
            }
            '(' => {
                return Err(PlanParseError::Nested { line, column: column(code, body_start + i) })
            }
            _ => {}
        }
    }
    let Some(close) = close else {
        return Err(PlanParseError::Unclosed { line, column: column(code, open) });
    };
    let ws = words(&body[..close], body_start);
    let Some(((name_at, name), args)) = ws.split_first() else {
        return Err(PlanParseError::EmptyStep { line, column: column(code, open) });
    };
    let action = check_name(name, code, *name_at, line)?;
    let args =
        args.iter().map(|(at, a)| check_name(a, code, *at, line)).collect::<Result<Vec<_>, _>>()?;
    steps.push(PlanStep { action, args, line });
    Ok(body_start + close + 1)
}

/// Parses `name(arg, arg, ...)` starting at `at`; `None` if the text is not of that form.
fn parse_call_step(
    code: &str,
    at: usize,
    line: usize,
    steps: &mut Vec<PlanStep>,
) -> Result<Option<usize>, PlanParseError> {
    let rest = &code[at..];
    let name_len = rest.find(|c: char| !is_name_char(c)).unwrap_or(rest.len());
    if name_len == 0 || !rest[name_len..].starts_with('(') {
        return Ok(None);
    }
    let action = check_name(&rest[..name_len], code, at, line)?;
    let args_start = at + name_len + 1;
    let args_text = &code[args_start..];
    let Some(close) = args_text.find(')') else {
        return Err(PlanParseError::Unclosed { line, column: column(code, at + name_len) });
    };
    if let Some(nested) = args_text[..close].find('(') {
        return Err(PlanParseError::Nested { line, column: column(code, args_start + nested) });
    }
    let mut args = Vec::new();
    let mut offset = args_start;
    for part in args_text[..close].split(',') {
        let lead = part.len() - part.trim_start().len();
        let arg = part.trim();
        if arg.is_empty() {
            if args_text[..close].trim().is_empty() {
                break;
            }
            return Err(PlanParseError::BadName {
                line,
                column: column(code, offset + lead),
                name: String::new(),
            });
        }
        args.push(check_name(arg, code, offset + lead, line)?);
        offset += part.len() + 1;
    }
    steps.push(PlanStep { action, args, line });
    Ok(Some(args_start + close + 1))
}

/// Writes a plan in IPC form: one step per line, then `; cost = N (unit cost)` or
/// `; cost = N (general cost)` when `general` (the task has action costs).
pub fn format_plan<S: fmt::Display>(steps: &[S], cost: i64, general: bool) -> String {
    let mut out = String::new();
    for s in steps {
        out.push_str(&s.to_string());
        out.push('\n');
    }
    let kind = if general { "general cost" } else { "unit cost" };
    out.push_str(&format!("; cost = {cost} ({kind})\n"));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_ipc_form_with_comments_and_cost_line() {
        let text =
            "; a plan\n(Move R1 A B)\n\n  (pick-up r1 cup a) ; grab\n; cost = 2 (unit cost)\n";
        let steps = parse_plan(text).unwrap();
        assert_eq!(steps.len(), 2);
        assert_eq!(
            steps[0],
            PlanStep {
                action: "move".into(),
                args: vec!["r1".into(), "a".into(), "b".into()],
                line: 2
            }
        );
        assert_eq!((steps[0].line, steps[1].line), (2, 4));
        assert_eq!(steps[1].to_string(), "(pick-up r1 cup a)");
    }

    #[test]
    fn reads_call_form_and_timestamps() {
        let steps = parse_plan(
            "move(robot1, kitchen-counter, microwave-loc)\n0.000: (open-door r m l) [1]\n(noop)",
        )
        .unwrap();
        assert_eq!(steps[0].to_string(), "(move robot1 kitchen-counter microwave-loc)");
        assert_eq!(steps[1].to_string(), "(open-door r m l)");
        assert_eq!(steps[2].args.len(), 0);
    }

    #[test]
    fn errors_name_line_and_column() {
        let cases: &[(&str, usize, usize)] = &[
            ("(a b)\n(move a b\n", 2, 1),
            ("(a b))", 1, 6),
            ("\n\nhello world", 3, 1),
            ("(a (b))", 1, 4),
            ("  ()", 1, 3),
            ("(a b,c)", 1, 4),
        ];
        for (text, line, col) in cases {
            let e = parse_plan(text).unwrap_err();
            assert_eq!(e.line(), *line, "{text:?}: {e}");
            assert!(
                e.to_string().starts_with(&format!("line {line}, column {col}:")),
                "{text:?}: {e}"
            );
        }
    }

    #[test]
    fn random_text_never_panics() {
        let alphabet: Vec<char> = "(( )) ;,:[]ab-?0.9\n\té中\u{0}".chars().collect();
        let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
        for _ in 0..5000 {
            let mut text = String::new();
            for _ in 0..(seed % 40) {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                text.push(alphabet[(seed % alphabet.len() as u64) as usize]);
            }
            let lines = text.lines().count().max(1);
            match parse_plan(&text) {
                Ok(steps) => assert!(steps.iter().all(|s| s.line >= 1 && s.line <= lines)),
                Err(e) => assert!(e.line() >= 1 && e.line() <= lines, "{text:?}: {e}"),
            }
        }
    }

    #[test]
    fn format_round_trips() {
        let steps = parse_plan("(a x)\n(b)\n").unwrap();
        let text = format_plan(&steps, 2, false);
        assert_eq!(text, "(a x)\n(b)\n; cost = 2 (unit cost)\n");
        assert_eq!(parse_plan(&text).unwrap(), steps);
        assert!(format_plan(&steps, 7, true).ends_with("; cost = 7 (general cost)\n"));
    }
}
