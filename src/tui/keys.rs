//! The one key table. `update` looks keys up here and the help overlay prints it, so the two
//! cannot disagree.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::model::Screen;

/// Where a binding applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyContext {
    /// Every screen (unless a text field has the focus).
    Global,
    /// One screen.
    On(Screen),
    /// A text field has the focus (goal text, feedback edit).
    Text,
}

impl KeyContext {
    /// Heading in the help overlay.
    pub fn title(self) -> &'static str {
        match self {
            KeyContext::Global => "Everywhere",
            KeyContext::Text => "Typing",
            KeyContext::On(s) => s.title(),
        }
    }
}

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Quit,
    Help,
    NextScreen,
    PrevScreen,
    GoTo(Screen),
    Up,
    Down,
    PageUp,
    PageDown,
    Top,
    Bottom,
    FocusLeft,
    FocusRight,
    /// Scenes: choose the problem and go to the goal screen. Cache: inspect.
    Select,
    /// Start the hybrid loop on the selected scene with the confirmed goal.
    Run,
    Cancel,
    /// Goal: start typing.
    EditGoal,
    /// Goal: use the problem's own goal.
    UseProblemGoal,
    /// Goal: confirm the parsed atoms.
    ConfirmGoal,
    Accept,
    Reject,
    /// Review: edit the literal before accepting.
    Edit,
    Delete,
    ConfirmDelete,
    Reload,
    StartSim,
    /// Text field: confirm / cancel / clear.
    TextSubmit,
    TextCancel,
    TextClear,
    /// Review: accept this item and every further one of the run.
    AcceptAll,
    /// Review/Patch/Log: offer the last rejected item again on the next run.
    Undo,
    /// Plan: the unsolvability explanation as JSON or as text.
    ToggleJson,
    /// Plan: write the patched domain and the final plan to files.
    Save,
    /// Scenes/Camera: render the scene's camera and read the facts off the image.
    Look,
    /// Camera: look at a new random arrangement of the scene (the next seed).
    NewScene,
    /// Camera: add a fact the camera missed.
    AddFact,
    /// Camera: the accepted facts become the initial state; then the goal.
    UsePerception,
    /// Camera: back to the scene picker.
    Back,
}

/// A key: a code plus whether Ctrl is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Key {
    pub code: KeyCode,
    pub ctrl: bool,
}

const fn k(c: char) -> Key {
    Key { code: KeyCode::Char(c), ctrl: false }
}
const fn code(code: KeyCode) -> Key {
    Key { code, ctrl: false }
}
const fn ctrl(c: char) -> Key {
    Key { code: KeyCode::Char(c), ctrl: true }
}

/// One row of the key table.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    pub context: KeyContext,
    pub keys: &'static [Key],
    /// How the keys are written in the help overlay.
    pub label: &'static str,
    pub action: Action,
    pub help: &'static str,
}

const fn b(
    context: KeyContext,
    keys: &'static [Key],
    label: &'static str,
    action: Action,
    help: &'static str,
) -> Binding {
    Binding { context, keys, label, action, help }
}

use Action as A;
use KeyContext::{Global as G, On, Text as T};

/// The key map. Screen-specific rows win over global ones.
pub const BINDINGS: &[Binding] = &[
    b(G, &[k('q'), ctrl('c')], "q Ctrl-C", A::Quit, "quit (cancels a solve)"),
    b(G, &[k('?'), code(KeyCode::F(1))], "? F1", A::Help, "show or hide this help"),
    b(G, &[code(KeyCode::Tab)], "Tab", A::NextScreen, "next screen"),
    b(G, &[code(KeyCode::BackTab)], "S-Tab", A::PrevScreen, "previous screen"),
    b(G, &[k('1')], "1", A::GoTo(Screen::Scenes), "scene picker"),
    b(G, &[k('2')], "2", A::GoTo(Screen::Goal), "goal entry"),
    b(G, &[k('3')], "3", A::GoTo(Screen::Solve), "solver progress"),
    b(G, &[k('4')], "4", A::GoTo(Screen::Plan), "plan"),
    b(G, &[k('5')], "5", A::GoTo(Screen::Review), "review (commonsense feedback)"),
    b(G, &[k('6')], "6", A::GoTo(Screen::Patch), "patch (domain repair)"),
    b(G, &[k('7')], "7", A::GoTo(Screen::Cache), "cache browser"),
    b(G, &[k('8')], "8", A::GoTo(Screen::Sim), "simulation"),
    b(G, &[k('9')], "9", A::GoTo(Screen::Log), "log"),
    b(G, &[code(KeyCode::Up), k('k')], "↑ k", A::Up, "up / scroll up"),
    b(G, &[code(KeyCode::Down), k('j')], "↓ j", A::Down, "down / scroll down"),
    b(G, &[code(KeyCode::PageUp)], "PgUp", A::PageUp, "page up"),
    b(G, &[code(KeyCode::PageDown)], "PgDn", A::PageDown, "page down"),
    b(G, &[code(KeyCode::Home)], "Home", A::Top, "to the top"),
    b(G, &[code(KeyCode::End)], "End", A::Bottom, "to the bottom"),
    b(G, &[k('r')], "r", A::Run, "run the chosen scene"),
    b(G, &[k('c')], "c", A::Cancel, "cancel the solve"),
    b(On(Screen::Scenes), &[code(KeyCode::Left), k('h')], "← h", A::FocusLeft, "focus left"),
    b(On(Screen::Scenes), &[code(KeyCode::Right), k('l')], "→ l", A::FocusRight, "focus right"),
    b(On(Screen::Scenes), &[code(KeyCode::Enter)], "Enter", A::Select, "choose; then the goal"),
    b(On(Screen::Scenes), &[k('R')], "R", A::Reload, "re-read the domains folder"),
    b(On(Screen::Scenes), &[k('v')], "v", A::Look, "look through the scene's camera"),
    b(On(Screen::Camera), &[k('a')], "a", A::Accept, "accept the fact"),
    b(On(Screen::Camera), &[k('x')], "x", A::Reject, "reject the fact"),
    b(On(Screen::Camera), &[k('e')], "e", A::Edit, "edit the fact (checked against the domain)"),
    b(On(Screen::Camera), &[k('o')], "o", A::AddFact, "add a fact the camera missed"),
    b(On(Screen::Camera), &[k('A')], "A", A::AcceptAll, "accept every undecided fact"),
    b(
        On(Screen::Camera),
        &[code(KeyCode::Enter)],
        "Enter",
        A::UsePerception,
        "run on the accepted facts; then the goal",
    ),
    b(On(Screen::Camera), &[k('v')], "v", A::Look, "look again"),
    b(On(Screen::Camera), &[k('n')], "n", A::NewScene, "a new random arrangement (next seed)"),
    b(On(Screen::Camera), &[code(KeyCode::Esc)], "Esc", A::Back, "back to the scene picker"),
    b(
        On(Screen::Goal),
        &[code(KeyCode::Insert)],
        "letters Ins",
        A::EditGoal,
        "type a goal in plain words (any letter but q and r starts typing)",
    ),
    b(On(Screen::Goal), &[ctrl('p')], "Ctrl-P", A::UseProblemGoal, "use the problem's own goal"),
    b(On(Screen::Goal), &[code(KeyCode::Enter)], "Enter", A::ConfirmGoal, "confirm parsed atoms"),
    b(On(Screen::Plan), &[k('a')], "a", A::Accept, "approve caching the plan"),
    b(On(Screen::Plan), &[k('x')], "x", A::Reject, "do not cache the plan"),
    b(On(Screen::Plan), &[k('s')], "s", A::StartSim, "execute the plan in the simulator"),
    b(
        On(Screen::Plan),
        &[k('J')],
        "J",
        A::ToggleJson,
        "the unsolvability explanation as JSON / text",
    ),
    b(
        On(Screen::Plan),
        &[k('w')],
        "w",
        A::Save,
        "write the final plan (and patched domain) to files",
    ),
    b(On(Screen::Review), &[k('a')], "a", A::Accept, "accept the feedback and fixed plan"),
    b(On(Screen::Review), &[k('x')], "x", A::Reject, "reject the feedback"),
    b(On(Screen::Review), &[k('e')], "e", A::Edit, "edit the literal, then accept"),
    b(
        On(Screen::Review),
        &[k('A')],
        "A",
        A::AcceptAll,
        "accept this and every further item of the run",
    ),
    b(
        On(Screen::Review),
        &[k('u')],
        "u",
        A::Undo,
        "offer the last rejected feedback again (next run)",
    ),
    b(On(Screen::Patch), &[k('u')], "u", A::Undo, "offer the last rejected patch again (next run)"),
    b(On(Screen::Log), &[k('u')], "u", A::Undo, "offer the last rejected item again (next run)"),
    b(On(Screen::Patch), &[k('a')], "a", A::Accept, "accept the domain patch"),
    b(On(Screen::Patch), &[k('x')], "x", A::Reject, "reject the domain patch"),
    b(On(Screen::Cache), &[code(KeyCode::Enter)], "Enter", A::Select, "inspect the entry"),
    b(On(Screen::Cache), &[k('d')], "d", A::Delete, "delete the entry (asks first)"),
    b(On(Screen::Cache), &[k('y')], "y", A::ConfirmDelete, "yes, delete it"),
    b(On(Screen::Cache), &[k('R')], "R", A::Reload, "re-read the cache"),
    b(On(Screen::Sim), &[k('s')], "s", A::StartSim, "execute the plan in the simulator"),
    b(T, &[code(KeyCode::Enter)], "Enter", A::TextSubmit, "submit"),
    b(T, &[code(KeyCode::Esc)], "Esc", A::TextCancel, "stop typing"),
    b(T, &[ctrl('u')], "Ctrl-U", A::TextClear, "clear the field"),
];

fn key_of(ev: &KeyEvent) -> Key {
    let ctrl = ev.modifiers.contains(KeyModifiers::CONTROL);
    // Shifted letters arrive as the upper-case char; the SHIFT flag carries no extra meaning.
    Key { code: ev.code, ctrl }
}

/// The action bound to `ev` on `screen` (screen rows first, then global ones).
pub fn lookup(screen: Screen, ev: &KeyEvent) -> Option<Action> {
    let key = key_of(ev);
    let find = |ctx: KeyContext| {
        BINDINGS.iter().find(|b| b.context == ctx && b.keys.contains(&key)).map(|b| b.action)
    };
    find(KeyContext::On(screen)).or_else(|| find(KeyContext::Global))
}

/// The action bound to `ev` while a text field has the focus, if any (other keys edit text).
pub fn lookup_text(ev: &KeyEvent) -> Option<Action> {
    let key = key_of(ev);
    if key == ctrl('c') {
        return Some(Action::Quit);
    }
    BINDINGS
        .iter()
        .find(|b| b.context == KeyContext::Text && b.keys.contains(&key))
        .map(|b| b.action)
}

/// The label of the first binding for `action` in `context` (for hints in the status bar).
pub fn label(context: KeyContext, action: Action) -> &'static str {
    BINDINGS
        .iter()
        .find(|b| b.context == context && b.action == action)
        .or_else(|| BINDINGS.iter().find(|b| b.action == action))
        .map(|b| b.label)
        .unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_key_is_bound_twice_in_one_context() {
        for (i, a) in BINDINGS.iter().enumerate() {
            for b in BINDINGS.iter().skip(i + 1) {
                if a.context == b.context {
                    for key in a.keys {
                        assert!(!b.keys.contains(key), "{key:?} twice in {:?}", a.context);
                    }
                }
            }
        }
    }

    #[test]
    fn screen_rows_win_over_global_rows() {
        let enter = KeyEvent::new(KeyCode::Enter, KeyModifiers::NONE);
        assert_eq!(lookup(Screen::Cache, &enter), Some(Action::Select));
        assert_eq!(lookup(Screen::Goal, &enter), Some(Action::ConfirmGoal));
        let q = KeyEvent::new(KeyCode::Char('q'), KeyModifiers::NONE);
        assert_eq!(lookup(Screen::Review, &q), Some(Action::Quit));
        let a = KeyEvent::new(KeyCode::Char('a'), KeyModifiers::NONE);
        assert_eq!(lookup(Screen::Log, &a), None);
    }
}
