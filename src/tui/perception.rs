//! The camera as a scene source: what perception proposed for a scene, and the operator's
//! decision on each fact. Perceived facts are a proposal like feedback or a patch: the operator
//! accepts, rejects or edits single facts (an edit is type-checked against the domain), and
//! only the accepted ones become the problem's initial state. The problem the operator then runs
//! is that problem, so its signature is the signature of its facts.
//!
//! This is the Model part and the update logic of the Camera screen; it does no I/O. The render
//! and the reading run in the runtime (`super::see`), off the UI thread.

use std::sync::{Arc, Mutex};

use crossterm::event::KeyEvent;

use crate::pddl::{Domain, Problem};

use super::keys::{self, Action};
use super::model::{Level, Model, SceneRef, Screen, TextBuffer};
use super::update::Command;

/// What one look through a scene's camera gave (sent by the runtime).
#[derive(Clone, Debug)]
pub struct Seen {
    /// The domain/problem pair the facts are for.
    pub source: SceneRef,
    /// The sim scene the camera looked at.
    pub scene: String,
    pub camera: String,
    /// The perturbation seed of the scene (`None`: the scene as configured).
    pub seed: Option<u64>,
    /// Who read the image: `offline pixel reader` or the provider's name.
    pub reader: String,
    /// The perceived atoms, sorted.
    pub facts: Vec<String>,
    /// The problem file's atoms the image cannot tell (an item in a closed fridge): proposed
    /// as assumed, not seen, decided like the rest (sorted).
    pub assumed: Vec<String>,
    /// What the image cannot tell, one line each (shown in the log).
    pub unknown: Vec<String>,
    /// Perceived atoms that do not type-check against the domain, with the error.
    pub invalid: Vec<(String, String)>,
    /// What the physics says is true (shown in the log only: a real camera has no truth).
    pub truth: Vec<String>,
    /// The colour image.
    pub image: Arc<image::RgbImage>,
    pub domain: Arc<Domain>,
    /// The problem file with the init atoms of the perceivable predicates removed: the facts
    /// the operator accepts are added to it.
    pub base: Arc<Problem>,
    pub render_ms: f64,
    pub read_ms: f64,
}

/// The operator's decision on one fact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FactState {
    #[default]
    Pending,
    Accepted,
    Rejected,
}

/// One proposed fact.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SeenFact {
    /// The atom as it stands (after any edit).
    pub atom: String,
    /// The atom as perception reported it; empty for a fact the operator added.
    pub perceived: String,
    pub state: FactState,
    /// Why the atom does not type-check (such a fact cannot be accepted).
    pub error: Option<String>,
    /// The camera did not see it: the problem file's fact kept for what the image cannot tell.
    pub assumed: bool,
}

impl SeenFact {
    /// The operator changed or added it.
    pub fn edited(&self) -> bool {
        self.atom != self.perceived
    }
}

/// The image as the terminal's graphics protocol encodes it, for the area it was made for.
/// Encoding is a pure function of the image, the picker and the area; it is kept so an
/// unchanged screen is not encoded (and sent) again every frame.
#[derive(Default)]
pub struct ImageMemo(pub Mutex<Option<(ratatui::layout::Rect, ratatui_image::protocol::Protocol)>>);

impl std::fmt::Debug for ImageMemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ImageMemo(..)")
    }
}

/// The Camera screen.
#[derive(Debug, Default)]
pub struct PerceptionState {
    /// The scene being looked at (set when `v` is pressed).
    pub source: Option<SceneRef>,
    /// The seed of the next look (`None`: the scene as configured; `n` draws the next one).
    pub seed: Option<u64>,
    /// A look is running.
    pub looking: bool,
    pub seen: Option<Seen>,
    pub facts: Vec<SeenFact>,
    pub selected: usize,
    /// Editing the selected fact.
    pub edit: Option<TextBuffer>,
    /// The look failed.
    pub error: Option<String>,
    /// The accepted facts are being written as the problem to run.
    pub applying: bool,
    /// The problem made of accepted facts, and the picker entry it stands for: while that
    /// entry is highlighted, runs use this problem.
    pub applied: Option<(SceneRef, SceneRef)>,
    /// How the terminal draws images.
    pub picker: Option<ratatui_image::picker::Picker>,
    pub memo: ImageMemo,
}

impl PerceptionState {
    /// Counts of (pending, accepted, rejected) facts.
    pub fn counts(&self) -> (usize, usize, usize) {
        let n = |s| self.facts.iter().filter(|f| f.state == s).count();
        (n(FactState::Pending), n(FactState::Accepted), n(FactState::Rejected))
    }

    /// The accepted atoms, sorted and without repeats.
    pub fn accepted(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .facts
            .iter()
            .filter(|f| f.state == FactState::Accepted)
            .map(|f| f.atom.clone())
            .collect();
        v.sort();
        v.dedup();
        v
    }
}

/// Normalises an atom as typed: `( on-platform  cube-a platform-b )` → `(on-platform cube-a
/// platform-b)`, lower case.
pub fn normalise(text: &str) -> String {
    let inner = text.trim().trim_start_matches('(').trim_end_matches(')');
    let words: Vec<String> = inner.split_whitespace().map(str::to_lowercase).collect();
    format!("({})", words.join(" "))
}

/// Why `atom` cannot be a fact of the perceived problem, if it cannot.
pub fn check_fact(seen: &Seen, atom: &str) -> Option<String> {
    if atom == "()" {
        return Some("an atom is `(predicate object…)`".into());
    }
    crate::vision::problem::check_atoms(&seen.domain, &seen.base, &[atom.to_string()])
        .into_iter()
        .next()
        .map(|(_, e)| e)
}

/// Opens the Camera screen on the highlighted scene and looks through its camera.
pub fn look(model: &mut Model, seed: Option<u64>, cmds: &mut Vec<Command>) {
    let source = match model.perception.applied.as_ref() {
        // The highlighted entry already runs a perceived problem: look at its scene again.
        Some((src, seen)) if model.selected_scene().as_ref() == Some(seen) => src.clone(),
        _ => match model.selected_scene() {
            Some(s) => s,
            None => {
                model.flash = Some("pick a scene first".into());
                return;
            }
        },
    };
    if model.perception.looking {
        model.flash = Some("still looking…".into());
        return;
    }
    model.screen = Screen::Camera;
    model.perception.source = Some(source.clone());
    model.perception.seed = seed;
    model.perception.looking = true;
    model.perception.error = None;
    model.perception.edit = None;
    model.log(
        Level::Info,
        format!(
            "looking at {}{}",
            source.label,
            seed.map(|s| format!(" (randomised, seed {s})")).unwrap_or_default()
        ),
    );
    cmds.push(Command::Perceive { scene: source, seed });
}

/// The runtime's answer to [`Command::Perceive`].
pub fn on_seen(model: &mut Model, result: Result<Seen, String>) {
    let p = &mut model.perception;
    p.looking = false;
    match result {
        Ok(seen) => {
            if p.source.as_ref() != Some(&seen.source) {
                return;
            }
            let mut facts: Vec<SeenFact> = seen
                .facts
                .iter()
                .map(|a| SeenFact {
                    atom: a.clone(),
                    perceived: a.clone(),
                    state: FactState::Pending,
                    error: None,
                    assumed: false,
                })
                .collect();
            facts.extend(seen.assumed.iter().map(|a| SeenFact {
                atom: a.clone(),
                perceived: a.clone(),
                state: FactState::Pending,
                error: None,
                assumed: true,
            }));
            for (atom, e) in &seen.invalid {
                facts.push(SeenFact {
                    atom: atom.clone(),
                    perceived: atom.clone(),
                    state: FactState::Rejected,
                    error: Some(e.clone()),
                    assumed: false,
                });
            }
            let truth: std::collections::BTreeSet<&String> = seen.truth.iter().collect();
            let facts_set: std::collections::BTreeSet<&String> = seen.facts.iter().collect();
            let missing = truth.difference(&facts_set).count();
            let extra = facts_set.difference(&truth).count();
            let line = format!(
                "{} saw {} facts in {}'s {} camera (render {:.0} ms, read {:.0} ms); \
                 against the physics: {missing} missing, {extra} extra; {} assumed from the \
                 problem, not seen",
                seen.reader,
                seen.facts.len(),
                seen.scene,
                seen.camera,
                seen.render_ms,
                seen.read_ms,
                seen.assumed.len()
            );
            let unknown = seen.unknown.clone();
            p.facts = facts;
            p.selected = 0;
            p.error = None;
            p.seen = Some(seen);
            if let Ok(mut m) = p.memo.0.lock() {
                *m = None;
            }
            model.log(Level::Info, line);
            for u in unknown {
                model.log(Level::Info, format!("not seen: {u}"));
            }
        }
        Err(e) => {
            p.error = Some(e.clone());
            model.log(Level::Error, format!("perception: {e}"));
        }
    }
}

/// The runtime wrote the problem of accepted facts.
pub fn on_applied(model: &mut Model, result: Result<SceneRef, String>) {
    model.perception.applying = false;
    match result {
        Ok(scene) => {
            let Some(source) = model.perception.source.clone() else { return };
            model.log(Level::Info, format!("{} runs on the accepted facts", scene.label));
            model.perception.applied = Some((source, scene));
            model.goal = Default::default();
            model.goal.editing = true;
            model.screen = Screen::Goal;
            model.flash = Some("type the goal: the accepted facts are the initial state".into());
        }
        Err(e) => {
            model.log(Level::Error, format!("the perceived problem: {e}"));
            model.flash = Some(format!("the perceived problem: {e}"));
        }
    }
}

/// Keys on the Camera screen; false when the key is not the screen's (global keys then apply).
pub fn on_key(model: &mut Model, ev: &KeyEvent, cmds: &mut Vec<Command>) -> bool {
    if let Some(buf) = model.perception.edit.as_mut() {
        match keys::lookup_text(ev) {
            Some(Action::Quit) => return false,
            Some(Action::TextSubmit) => submit_edit(model),
            Some(Action::TextCancel) => {
                model.perception.edit = None;
                // An added fact left empty is dropped.
                let p = &mut model.perception;
                if p.facts.get(p.selected).is_some_and(|f| f.atom.is_empty()) {
                    p.facts.remove(p.selected);
                    p.selected = p.selected.min(p.facts.len().saturating_sub(1));
                }
            }
            Some(Action::TextClear) => *buf = TextBuffer::default(),
            _ => {
                super::update::edit_text(buf, ev);
            }
        }
        return true;
    }
    let Some(action) = keys::lookup(Screen::Camera, ev) else { return false };
    let p = &mut model.perception;
    let n = p.facts.len();
    match action {
        Action::Up => p.selected = p.selected.saturating_sub(1),
        Action::Down => p.selected = (p.selected + 1).min(n.saturating_sub(1)),
        Action::Top => p.selected = 0,
        Action::Bottom => p.selected = n.saturating_sub(1),
        Action::Accept | Action::Reject => {
            let accept = action == Action::Accept;
            match p.facts.get_mut(p.selected) {
                Some(f) if accept && f.error.is_some() => {
                    model.flash = Some("this fact does not fit the domain: e edits it".into());
                }
                Some(f) => {
                    f.state = if accept { FactState::Accepted } else { FactState::Rejected };
                    p.selected = (p.selected + 1).min(n.saturating_sub(1));
                }
                None => model.flash = Some("no fact to decide".into()),
            }
        }
        Action::AcceptAll => {
            let mut k = 0;
            for f in p.facts.iter_mut() {
                if f.state == FactState::Pending && f.error.is_none() {
                    f.state = FactState::Accepted;
                    k += 1;
                }
            }
            model.flash = Some(format!("{k} facts accepted; Enter uses them"));
        }
        Action::Edit => match p.facts.get(p.selected) {
            Some(f) => p.edit = Some(TextBuffer::new(&f.atom)),
            None => model.flash = Some("no fact to edit (o adds one)".into()),
        },
        Action::AddFact => {
            if p.seen.is_none() {
                model.flash = Some("nothing seen yet".into());
            } else {
                let at = (p.selected + 1).min(n);
                p.facts.insert(at, SeenFact::default());
                p.selected = at;
                p.edit = Some(TextBuffer::new("("));
            }
        }
        Action::Look => {
            let seed = p.seed;
            look(model, seed, cmds);
        }
        Action::NewScene => {
            let seed = Some(p.seed.map_or(1, |s| s.wrapping_add(1)));
            look(model, seed, cmds);
        }
        Action::UsePerception => use_accepted(model, cmds),
        Action::Back => model.screen = Screen::Scenes,
        _ => return false,
    }
    true
}

fn submit_edit(model: &mut Model) {
    let p = &mut model.perception;
    let (Some(buf), Some(seen)) = (p.edit.as_ref(), p.seen.as_ref()) else { return };
    let atom = normalise(&buf.text);
    let duplicate = p.facts.iter().enumerate().any(|(i, f)| i != p.selected && f.atom == atom);
    let error =
        if duplicate { Some(format!("{atom} is already listed")) } else { check_fact(seen, &atom) };
    let Some(f) = p.facts.get_mut(p.selected) else { return };
    let note = match error {
        Some(e) => {
            f.error = Some(e);
            None
        }
        None => {
            let note = if f.perceived.is_empty() {
                Some(format!("fact added: {atom}"))
            } else if f.perceived != atom {
                Some(format!("fact edited: {} → {atom}", f.perceived))
            } else {
                None
            };
            f.atom = atom;
            f.error = None;
            f.state = FactState::Accepted;
            p.edit = None;
            p.selected = (p.selected + 1).min(p.facts.len().saturating_sub(1));
            note
        }
    };
    if let Some(n) = note {
        model.log(Level::Info, n);
    }
}

fn use_accepted(model: &mut Model, cmds: &mut Vec<Command>) {
    let p = &mut model.perception;
    let (Some(seen), Some(source)) = (p.seen.as_ref(), p.source.clone()) else {
        model.flash = Some("nothing seen yet".into());
        return;
    };
    let (pending, accepted, _) = p.counts();
    if pending > 0 {
        model.flash =
            Some(format!("{pending} facts undecided: a or x each, or A accepts all of them"));
        return;
    }
    if accepted == 0 {
        model.flash = Some("no fact accepted: the initial state would be empty".into());
        return;
    }
    let facts = p.accepted();
    match crate::vision::problem::perceived_problem(&seen.domain, &seen.base, &facts, &[]) {
        Ok(problem) => {
            let text = crate::pddl::printer::print_problem(&problem);
            let seed = seen.seed;
            p.applying = true;
            model.log(
                Level::Info,
                format!(
                    "{} accepted facts become the initial state of {}",
                    facts.len(),
                    source.label
                ),
            );
            cmds.push(Command::UsePerception { source, problem: text, seed });
        }
        Err(e) => model.flash = Some(format!("the accepted facts do not make a problem: {e}")),
    }
}
