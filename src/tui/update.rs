//! `update(&mut Model, Msg) -> Vec<Command>`: the only place the Model changes. It does no I/O;
//! what must happen outside (solve, cancel, answer an approval, touch the cache, run the sim) is
//! returned as [`Command`]s for the runtime to carry out.

use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use crate::hybrid::{Decision, Event};
use crate::pddl::Plan;

use super::keys::{self, Action};
use super::model::*;
use super::msg::{Msg, Reply, SimUpdate};

/// What the runtime must do.
#[derive(Debug)]
pub enum Command {
    /// Re-read the domains folder.
    LoadScenes,
    /// Run PARSE_GOAL on `text` for the scene.
    ParseGoal { scene: SceneRef, text: String },
    /// Run the hybrid loop.
    StartSolve { scene: SceneRef, goal: GoalChoice },
    /// Ask the running hybrid loop to stop.
    CancelSolve,
    /// Answer a pending approval.
    Reply { reply: Reply, item: ApprovalItem, decision: Decision },
    /// Re-read the cache rows.
    LoadCache,
    /// Delete one cache entry.
    DeleteCacheEntry { table: String, signature: String },
    /// Forget a rejection: the item is proposed again on the next run.
    Unreject { signature: String, key: String },
    /// Write the final plan, and the patched domain and problem when a patch was approved, into
    /// a new folder.
    Save {
        dir: String,
        scene: SceneRef,
        plan: Plan,
        cost: i64,
        fixes: Option<crate::pddl::patch::FixSet>,
    },
    /// Execute the plan in the simulator.
    StartSim { plan: Plan },
    /// Render the scene's camera (perturbed from `seed` if given) and read facts off it.
    Perceive { scene: SceneRef, seed: Option<u64> },
    /// Write `problem` (PDDL of accepted perceived facts) as the problem to run for `source`.
    UsePerception { source: SceneRef, problem: String, seed: Option<u64> },
    /// Leave the program.
    Quit,
}

const PAGE: u16 = 10;

/// Applies one message.
pub fn update(model: &mut Model, msg: Msg) -> Vec<Command> {
    let mut cmds = Vec::new();
    match msg {
        Msg::Key(ev) => on_key(model, ev, &mut cmds),
        Msg::Resize(..) => {}
        Msg::Tick => model.ticks = model.ticks.wrapping_add(1),
        Msg::Scenes(Ok(domains)) => {
            model.log(Level::Info, format!("{} domains loaded", domains.len()));
            model.scenes.domains = domains;
            model.scenes.error = None;
            clamp_scene_selection(&mut model.scenes);
        }
        Msg::Scenes(Err(e)) => {
            model.log(Level::Error, format!("domains: {e}"));
            model.scenes.error = Some(e);
        }
        Msg::Hybrid(event) => on_event(model, event, &mut cmds),
        Msg::CacheUnavailable(why) => {
            if model.cache.warning.as_deref() != Some(why.as_str()) {
                model.log(Level::Warn, why.clone());
            }
            model.cache.warning = Some(why);
        }
        Msg::CacheRead { .. } => {}
        Msg::GoalParsed { text, result } => on_goal_parsed(model, text, result),
        Msg::GoalAlreadyHolds { text, atoms } => {
            if text == model.goal.text {
                model.log(
                    Level::Warn,
                    format!("the parsed goal already holds: {}", atoms.join(" ")),
                );
                model.goal.already_true = atoms;
            }
        }
        Msg::GoalNextReading { text, result } => {
            if text == model.goal.text {
                match &result {
                    Ok(atoms) => model.log(
                        Level::Info,
                        format!("the parser's next reading: {} (Ctrl-N takes it)", atoms.join(" ")),
                    ),
                    Err(e) => model.log(Level::Info, format!("no other reading: {e}")),
                }
                model.goal.next_reading = Some(result);
            }
        }
        Msg::Approval { item, reply } if model.accept_all => {
            model.log(Level::Info, format!("{}: accepted (accept all)", item.describe()));
            model.decided.push(Decided {
                item: item.clone(),
                decision: Decision::Accept,
                signature: model.run.signature.clone(),
                reoffered: false,
            });
            cmds.push(Command::Reply { reply, item, decision: Decision::Accept });
        }
        Msg::Approval { item, reply } => on_approval(model, item, reply, &mut cmds),
        Msg::ReviewItems(ids) => model.run.review_ids = ids,
        Msg::EditRefused { item, literal, error, reply } => {
            on_edit_refused(model, item, literal, error, reply)
        }
        Msg::RunStarted { scene } => {
            model.log(Level::Info, format!("run {}", scene.label));
            model.run =
                RunState { scene: Some(scene), status: RunStatus::Solving, ..Default::default() };
            model.scroll = Scrolls::default();
            model.screen = Screen::Solve;
        }
        Msg::ReplayDecision(decision) => answer(model, decision, &mut cmds),
        Msg::SolveFinished(result) => on_solve_finished(model, result, &mut cmds),
        Msg::Cache(Ok(rows)) => {
            model.cache.rows = rows;
            model.cache.loaded = true;
            model.cache.error = None;
            model.cache.confirm_delete = None;
            model.cache.selected =
                model.cache.selected.min(model.cache.rows.len().saturating_sub(1));
        }
        Msg::Cache(Err(e)) => {
            model.log(Level::Error, format!("cache: {e}"));
            model.cache.error = Some(e);
            model.cache.loaded = true;
        }
        Msg::CacheDeleted(Ok((table, sig))) => {
            model.log(Level::Info, format!("deleted {table} {}", short(&sig)));
            model.flash = Some(format!("deleted {table} {}", short(&sig)));
            cmds.push(Command::LoadCache);
        }
        Msg::CacheDeleted(Err(e)) => {
            model.log(Level::Error, format!("delete failed: {e}"));
            model.flash = Some(format!("delete failed: {e}"));
        }
        Msg::Sim(u) => on_sim(model, u),
        Msg::Seen(result) => super::perception::on_seen(model, *result),
        Msg::SeenApplied(result) => super::perception::on_applied(model, result),
        Msg::Error(e) => {
            model.log(Level::Error, e.clone());
            model.flash = Some(e);
        }
        Msg::Log(s) => model.log(Level::Info, s),
        Msg::Waiting(w) => {
            if model.waiting.is_none() {
                model.log(Level::Warn, format!("the model is slow to answer: {w}"));
            }
            model.waiting = Some(w);
        }
    }
    cmds
}

/// The provider parsed `text` (ignored when the field has changed since).
fn on_goal_parsed(model: &mut Model, text: String, result: Result<Vec<String>, String>) {
    model.waiting = None;
    if text == model.goal.text {
        model.goal.parsing = false;
        match result {
            Ok(atoms) => {
                model.goal.already_true.clear();
                model.goal.next_reading = None;
                model.log(Level::Info, format!("goal parsed: {}", atoms.join(" ")));
                model.goal.parsed = Some(atoms);
                model.goal.error = None;
            }
            Err(e) => {
                model.log(Level::Warn, format!("goal not understood: {e}"));
                model.goal.parsed = None;
                model.goal.error = Some(e);
            }
        }
    }
}

/// The loop asks for an approval: any older pending one is rejected, and the item's screen
/// shows it.
fn on_approval(model: &mut Model, item: ApprovalItem, reply: Reply, cmds: &mut Vec<Command>) {
    if let Some(old) = model.pending.take() {
        if let Some(r) = old.reply {
            cmds.push(Command::Reply { reply: r, item: old.item, decision: Decision::Reject });
        }
    }
    model.screen = match item {
        ApprovalItem::Feedback { .. } => Screen::Review,
        ApprovalItem::Patch { .. } => Screen::Patch,
        ApprovalItem::Plan { .. } => Screen::Plan,
    };
    model.scroll.review = 0;
    model.scroll.patch = 0;
    model.log(Level::Info, format!("approval requested: {}", item.describe()));
    model.pending = Some(Pending { item, reply: Some(reply), edit: None, edit_error: None });
    if model.run.status == RunStatus::Solving {
        model.run.status = RunStatus::AwaitingApproval;
    }
}

/// An edited literal did not type-check: the item is pending again with the edit field open.
fn on_edit_refused(
    model: &mut Model,
    item: ApprovalItem,
    literal: String,
    error: String,
    reply: Reply,
) {
    // The edit did not take: it leaves the history, and the item is pending again.
    if let (Some(last), ApprovalItem::Feedback { feedback, .. }) = (model.decided.last(), &item) {
        if matches!(&last.item, ApprovalItem::Feedback { feedback: f, .. } if f.id == feedback.id)
            && matches!(last.decision, Decision::Edit { .. })
        {
            model.decided.pop();
        }
    }
    model.log(Level::Warn, format!("{}: the edit was refused: {error}", item.describe()));
    model.flash = Some("the edited literal does not type-check; fix it or Esc".into());
    model.screen = Screen::Review;
    model.pending = Some(Pending {
        item,
        reply: Some(reply),
        edit: Some(TextBuffer::new(&literal)),
        edit_error: Some(error),
    });
    if model.run.status == RunStatus::Solving {
        model.run.status = RunStatus::AwaitingApproval;
    }
}

/// The run ended: its summary on the Plan screen, or its failure; the cache is read again.
fn on_solve_finished(
    model: &mut Model,
    result: Result<RunSummary, String>,
    cmds: &mut Vec<Command>,
) {
    model.pending = None;
    model.waiting = None;
    let cancelled = model.run.status == RunStatus::Cancelling;
    match result {
        Ok(summary) => {
            let branch = summary.branch.map(|b| b.to_string()).unwrap_or_default();
            model.log(
                Level::Info,
                format!(
                    "done: {branch}, {} steps, validated {}, {}{}",
                    summary.plan.len(),
                    summary.validated,
                    plural(summary.llm_calls as usize, "LLM call", "LLM calls"),
                    if summary.cache_hit { ", cache hit" } else { "" }
                ),
            );
            model.run.branch = summary.branch.or(model.run.branch);
            model.run.summary = Some(summary);
            model.run.status = RunStatus::Done;
            model.screen = Screen::Plan;
            model.scroll.plan = 0;
        }
        Err(e) => {
            let e = if cancelled { format!("cancelled: {e}") } else { e };
            model.log(Level::Error, format!("solve failed: {e}"));
            model.run.status = RunStatus::Failed(e);
        }
    }
    cmds.push(Command::LoadCache);
}

/// `1 goal atom`, `2 goal atoms`.
pub fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The first 12 chars of a hash.
pub fn short(s: &str) -> &str {
    s.get(..12).unwrap_or(s)
}

fn clamp_scene_selection(s: &mut ScenesState) {
    s.selected_domain = s.selected_domain.min(s.domains.len().saturating_sub(1));
    let n = s.domain().map(|d| d.problems.len()).unwrap_or(0);
    s.selected_problem = s.selected_problem.min(n.saturating_sub(1));
}

fn on_key(model: &mut Model, ev: KeyEvent, cmds: &mut Vec<Command>) {
    if ev.kind == KeyEventKind::Release {
        return;
    }
    model.flash = None;
    if model.confirm_quit {
        model.confirm_quit = false;
        if matches!(ev.code, KeyCode::Char('q') | KeyCode::Char('y')) {
            model.quit = true;
            quit_now(model, cmds);
        } else {
            model.flash = Some("not quitting; the approval is still pending".into());
        }
        return;
    }
    if model.help {
        match keys::lookup(model.screen, &ev) {
            Some(Action::Quit) => quit(model, cmds),
            _ => model.help = false,
        }
        return;
    }
    if model.screen == Screen::Camera && super::perception::on_key(model, &ev, cmds) {
        return;
    }
    // A text field has the focus: the goal text or the feedback literal.
    // On the Goal screen a letter starts typing (q quits, r runs, digits switch screens).
    if model.screen == Screen::Goal && !model.goal.editing && model.pending.is_none() {
        if let KeyCode::Char(c) = ev.code {
            let plain = !ev.modifiers.contains(KeyModifiers::CONTROL)
                && !ev.modifiers.contains(KeyModifiers::ALT);
            let clear = c == 'u' && ev.modifiers.contains(KeyModifiers::CONTROL);
            if clear
                || plain && !c.is_ascii_digit() && !matches!(c, 'q' | 'r' | '?') && !c.is_control()
            {
                // Ctrl-U clears the field whether or not it is being typed in.
                model.goal.editing = true;
                model.goal.cursor = model.goal.text.chars().count();
            }
        }
    }
    let goal_typing = model.screen == Screen::Goal && model.goal.editing;
    let edit_typing = model.pending.as_ref().is_some_and(|p| p.edit.is_some());
    if let Some(buf) = model.save_to.as_mut() {
        match keys::lookup_text(&ev) {
            Some(Action::Quit) => quit(model, cmds),
            Some(Action::TextSubmit) => {
                let dir = buf.text.trim().to_string();
                model.save_to = None;
                submit_save(model, dir, cmds);
            }
            Some(Action::TextCancel) => model.save_to = None,
            Some(Action::TextClear) => *buf = TextBuffer::default(),
            _ => {
                edit_text(buf, &ev);
            }
        }
        return;
    }
    if goal_typing || edit_typing {
        match keys::lookup_text(&ev) {
            Some(Action::Quit) => quit(model, cmds),
            Some(Action::TextSubmit) => {
                if goal_typing {
                    submit_goal(model, cmds)
                } else {
                    submit_edit(model, cmds)
                }
            }
            Some(Action::TextClear) => {
                if goal_typing {
                    model.goal.text.clear();
                    model.goal.cursor = 0;
                    model.goal.parsed = None;
                    model.goal.error = None;
                    model.goal.already_true.clear();
                } else if let Some(buf) = model.pending.as_mut().and_then(|p| p.edit.as_mut()) {
                    *buf = TextBuffer::default();
                }
            }
            Some(Action::TextCancel) => {
                if goal_typing {
                    model.goal.editing = false;
                } else if let Some(p) = model.pending.as_mut() {
                    p.edit = None;
                }
            }
            _ => {
                if goal_typing {
                    let mut buf =
                        TextBuffer { text: model.goal.text.clone(), cursor: model.goal.cursor };
                    if edit_text(&mut buf, &ev) {
                        model.goal.parsed = None;
                        model.goal.error = None;
                    }
                    model.goal.text = buf.text;
                    model.goal.cursor = buf.cursor;
                } else if let Some(buf) = model.pending.as_mut().and_then(|p| p.edit.as_mut()) {
                    edit_text(buf, &ev);
                }
            }
        }
        return;
    }
    if model.cache.confirm_delete.is_some()
        && !(model.screen == Screen::Cache
            && keys::lookup(model.screen, &ev) == Some(Action::ConfirmDelete))
    {
        model.cache.confirm_delete = None;
        model.flash = Some("delete cancelled".into());
        return;
    }
    let Some(action) = keys::lookup(model.screen, &ev) else {
        return;
    };
    on_action(model, action, cmds);
}

/// Applies a text-editing key; true when the text changed.
pub fn edit_text(buf: &mut TextBuffer, ev: &KeyEvent) -> bool {
    match ev.code {
        KeyCode::Char(c) if !ev.modifiers.contains(KeyModifiers::CONTROL) => {
            buf.insert(c);
            true
        }
        KeyCode::Backspace => {
            buf.backspace();
            true
        }
        KeyCode::Delete => {
            buf.delete();
            true
        }
        KeyCode::Left => {
            buf.move_cursor(-1);
            false
        }
        KeyCode::Right => {
            buf.move_cursor(1);
            false
        }
        KeyCode::Home => {
            buf.home_end(false);
            false
        }
        KeyCode::End => {
            buf.home_end(true);
            false
        }
        _ => false,
    }
}

fn quit(model: &mut Model, cmds: &mut Vec<Command>) {
    if model.pending.is_some() {
        model.confirm_quit = true;
        let what = model.pending.as_ref().map(|p| p.item.describe()).unwrap_or_default();
        model.flash = Some(format!(
            "{what} awaits your answer: q or y quits (rejecting it), any other key stays"
        ));
        return;
    }
    quit_now(model, cmds);
}

fn quit_now(model: &mut Model, cmds: &mut Vec<Command>) {
    if model.busy() {
        cancel(model, cmds);
    }
    model.quit = true;
    cmds.push(Command::Quit);
}

fn cancel(model: &mut Model, cmds: &mut Vec<Command>) {
    if !model.busy() {
        model.flash = Some("nothing is running".into());
        return;
    }
    if let Some(p) = model.pending.take() {
        if let Some(reply) = p.reply {
            cmds.push(Command::Reply { reply, item: p.item, decision: Decision::Reject });
        }
    }
    model.run.status = RunStatus::Cancelling;
    model.log(Level::Warn, "cancel requested");
    cmds.push(Command::CancelSolve);
}

fn submit_goal(model: &mut Model, cmds: &mut Vec<Command>) {
    model.goal.editing = false;
    let text = model.goal.text.trim().to_string();
    if text.is_empty() {
        model.goal.confirmed = Some(GoalChoice::ProblemGoal);
        model.flash = Some("no text: using the problem's own goal; r runs".into());
        return;
    }
    let Some(scene) = model.selected_scene() else {
        model.flash = Some("pick a scene first".into());
        return;
    };
    model.goal.parsing = true;
    model.goal.parsed = None;
    model.goal.error = None;
    model.log(Level::Info, format!("parsing goal: {text}"));
    cmds.push(Command::ParseGoal { scene, text: model.goal.text.clone() });
}

fn submit_edit(model: &mut Model, cmds: &mut Vec<Command>) {
    let Some(p) = model.pending.as_mut() else { return };
    let Some(buf) = p.edit.take() else { return };
    let weight = match &p.item {
        ApprovalItem::Feedback { feedback, .. } => feedback.weight,
        _ => None,
    };
    let literal = buf.text.trim().to_string();
    if literal.is_empty() {
        model.flash = Some("the literal is empty".into());
        return;
    }
    answer(model, Decision::Edit { literal, weight }, cmds);
}

fn answer(model: &mut Model, decision: Decision, cmds: &mut Vec<Command>) {
    let Some(p) = model.pending.take() else { return };
    model.log(Level::Info, format!("{}: {}", p.item.describe(), decision_word(&decision)));
    model.decided.push(Decided {
        item: p.item.clone(),
        decision: decision.clone(),
        signature: model.run.signature.clone(),
        reoffered: false,
    });
    if let Some(reply) = p.reply {
        cmds.push(Command::Reply { reply, item: p.item, decision });
    }
    if model.run.status == RunStatus::AwaitingApproval {
        model.run.status = RunStatus::Solving;
    }
}

/// `accepted`, `rejected`, `edited`.
pub fn decision_word(d: &Decision) -> &'static str {
    match d {
        Decision::Accept => "accepted",
        Decision::Reject => "rejected",
        Decision::Edit { .. } => "edited",
    }
}

fn pending_on(model: &Model, screen: Screen) -> bool {
    match model.pending.as_ref().map(|p| &p.item) {
        Some(ApprovalItem::Feedback { .. }) => screen == Screen::Review,
        Some(ApprovalItem::Patch { .. }) => screen == Screen::Patch,
        Some(ApprovalItem::Plan { .. }) => screen == Screen::Plan,
        None => false,
    }
}

fn go_to(model: &mut Model, screen: Screen, cmds: &mut Vec<Command>) {
    model.screen = screen;
    if screen == Screen::Cache && !model.cache.loaded {
        cmds.push(Command::LoadCache);
    }
}

fn scroll(v: &mut u16, delta: i32) {
    *v = (*v as i32 + delta).clamp(0, u16::MAX as i32) as u16;
}

fn move_vertical(model: &mut Model, delta: i32) {
    match model.screen {
        Screen::Scenes => {
            let s = &mut model.scenes;
            match s.focus {
                SceneFocus::Domains => {
                    let n = s.domains.len();
                    s.selected_domain = step_index(s.selected_domain, delta, n);
                    s.selected_problem = 0;
                    s.detail_scroll = 0;
                }
                SceneFocus::Problems => {
                    let n = s.domain().map(|d| d.problems.len()).unwrap_or(0);
                    s.selected_problem = step_index(s.selected_problem, delta, n);
                    s.detail_scroll = 0;
                }
                SceneFocus::Detail => scroll(&mut s.detail_scroll, delta),
            }
        }
        Screen::Cache => {
            if model.cache.inspecting && delta.abs() >= PAGE as i32 {
                scroll(&mut model.cache.detail_scroll, delta);
            } else {
                let n = model.cache.rows.len();
                model.cache.selected = step_index(model.cache.selected, delta, n);
                model.cache.detail_scroll = 0;
            }
        }
        Screen::Goal => {}
        Screen::Solve => scroll(&mut model.scroll.solve, delta),
        Screen::Plan => scroll(&mut model.scroll.plan, delta),
        Screen::Review => scroll(&mut model.scroll.review, delta),
        Screen::Patch => scroll(&mut model.scroll.patch, delta),
        Screen::Sim => scroll(&mut model.scroll.sim, delta),
        Screen::Log => scroll(&mut model.scroll.log, -delta),
        Screen::Camera => {}
    }
}

fn step_index(i: usize, delta: i32, n: usize) -> usize {
    if n == 0 {
        return 0;
    }
    (i as i64 + delta as i64).clamp(0, n as i64 - 1) as usize
}

fn on_action(model: &mut Model, action: Action, cmds: &mut Vec<Command>) {
    match action {
        Action::Quit => quit(model, cmds),
        Action::Help => model.help = !model.help,
        Action::NextScreen => go_to(model, model.screen.cycle(1), cmds),
        Action::PrevScreen => go_to(model, model.screen.cycle(-1), cmds),
        Action::GoTo(s) => go_to(model, s, cmds),
        Action::Up => move_vertical(model, -1),
        Action::Down => move_vertical(model, 1),
        Action::PageUp => move_vertical(model, -(PAGE as i32)),
        Action::PageDown => move_vertical(model, PAGE as i32),
        Action::Top => move_vertical(model, -(u16::MAX as i32)),
        Action::Bottom => move_vertical(model, u16::MAX as i32),
        Action::FocusLeft => {
            model.scenes.focus = match model.scenes.focus {
                SceneFocus::Detail => SceneFocus::Problems,
                _ => SceneFocus::Domains,
            }
        }
        Action::FocusRight => {
            model.scenes.focus = match model.scenes.focus {
                SceneFocus::Domains => SceneFocus::Problems,
                _ => SceneFocus::Detail,
            }
        }
        Action::Select => match model.screen {
            Screen::Scenes => match model.scenes.focus {
                SceneFocus::Domains => model.scenes.focus = SceneFocus::Problems,
                _ => {
                    if let Some(scene) = model.selected_scene() {
                        model.log(Level::Info, format!("scene: {}", scene.label));
                        model.goal = GoalState {
                            confirmed: Some(GoalChoice::ProblemGoal),
                            scene: Some(scene.label.clone()),
                            ..Default::default()
                        };
                        model.screen = Screen::Goal;
                    }
                }
            },
            Screen::Cache => {
                model.cache.inspecting = !model.cache.inspecting;
                model.cache.detail_scroll = 0;
            }
            _ => {}
        },
        Action::Run => start_run(model, cmds),
        Action::Cancel => cancel(model, cmds),
        Action::EditGoal => {
            model.goal.editing = true;
            model.goal.cursor = model.goal.text.chars().count();
        }
        Action::NextReading => match model.goal.next_reading.take() {
            Some(Ok(atoms)) => {
                model.log(Level::Info, format!("goal parsed (next reading): {}", atoms.join(" ")));
                model.goal.parsed = Some(atoms);
                model.goal.already_true.clear();
                model.flash = Some("the next reading; Enter confirms it".into());
            }
            Some(Err(e)) => {
                model.flash = Some(format!("no other reading: {e}"));
                model.goal.next_reading = Some(Err(e));
            }
            None => model.flash = Some("no other reading is on offer".into()),
        },
        Action::UseProblemGoal => {
            model.goal.confirmed = Some(GoalChoice::ProblemGoal);
            model.flash = Some("using the problem's own goal; r runs".into());
        }
        Action::ConfirmGoal => match model.goal.parsed.clone() {
            Some(atoms) if !atoms.is_empty() => {
                model.goal.scene = model.selected_scene().map(|s| s.label);
                model.goal.confirmed =
                    Some(GoalChoice::Atoms { text: model.goal.text.clone(), atoms });
                model.flash = Some("goal confirmed; r runs".into());
            }
            _ if model.goal.parsing => model.flash = Some("still parsing the goal…".into()),
            _ if !model.goal.text.trim().is_empty() => submit_goal(model, cmds),
            _ => model.flash = Some("e to type a goal, p for the problem's goal".into()),
        },
        Action::Accept | Action::Reject => {
            if pending_on(model, model.screen) {
                let d = if action == Action::Accept { Decision::Accept } else { Decision::Reject };
                answer(model, d, cmds);
            } else {
                model.flash = Some("nothing to approve on this screen".into());
            }
        }
        Action::Edit => {
            if let Some(p) = model.pending.as_mut() {
                if let ApprovalItem::Feedback { feedback, .. } = &p.item {
                    p.edit = Some(TextBuffer::new(&feedback.literal));
                }
            }
        }
        Action::Delete => {
            if model.screen == Screen::Cache && !model.cache.rows.is_empty() {
                model.cache.confirm_delete = Some(model.cache.selected);
            }
        }
        Action::ConfirmDelete => {
            if let Some(i) = model.cache.confirm_delete.take() {
                if let Some(row) = model.cache.rows.get(i) {
                    cmds.push(Command::DeleteCacheEntry {
                        table: row.table.clone(),
                        signature: row.signature.clone(),
                    });
                }
            }
        }
        Action::Reload => match model.screen {
            Screen::Scenes => cmds.push(Command::LoadScenes),
            Screen::Cache => cmds.push(Command::LoadCache),
            _ => {}
        },
        Action::StartSim => {
            let plan = model.run.summary.as_ref().map(|s| s.plan.clone()).unwrap_or_default();
            let unbound = model.run.summary.as_ref().and_then(|s| s.sim_unbound.clone());
            if plan.is_empty() {
                model.flash = Some("no plan to execute yet".into());
            } else if let Some(why) = unbound {
                model.flash = Some(why);
            } else if model.sim.status == SimStatus::Running {
                model.flash = Some("the simulation is already running".into());
            } else {
                model.sim = SimState { status: SimStatus::Running, ..Default::default() };
                model.log(Level::Info, format!("simulating {} steps", plan.len()));
                cmds.push(Command::StartSim { plan });
            }
        }
        Action::AcceptAll => {
            if pending_on(model, model.screen) {
                model.accept_all = true;
                answer(model, Decision::Accept, cmds);
                model.flash = Some("accepting every further item of this run".into());
            } else {
                model.flash = Some("nothing to approve on this screen".into());
            }
        }
        Action::Undo => undo(model, cmds),
        Action::ToggleJson => model.show_json = !model.show_json,
        Action::Save => save(model, cmds),
        Action::Look => super::perception::look(model, None, cmds),
        Action::NewScene | Action::AddFact | Action::UsePerception | Action::Back => {}
        Action::TextSubmit | Action::TextCancel | Action::TextClear => {}
    }
}

/// Forgets the newest rejection (of this screen's kind; any kind from the Log) so the loop
/// proposes that item again on the next run.
fn undo(model: &mut Model, cmds: &mut Vec<Command>) {
    let screen = model.screen;
    let found = model.decided.iter_mut().rev().find(|d| {
        d.decision == Decision::Reject
            && !d.reoffered
            && match (&d.item, screen) {
                (ApprovalItem::Feedback { .. }, Screen::Review) => true,
                (ApprovalItem::Patch { .. }, Screen::Patch) => true,
                (ApprovalItem::Plan { .. }, _) => false,
                (_, Screen::Log) => true,
                _ => false,
            }
    });
    let Some(d) = found else {
        model.flash = Some("no rejected item to offer again".into());
        return;
    };
    let (Some(signature), Some(key)) = (d.signature.clone(), d.item.memory_key()) else {
        model.flash = Some("this item cannot be offered again".into());
        return;
    };
    d.reoffered = true;
    let what = d.item.describe();
    model.log(Level::Info, format!("{what} will be offered again on the next run (r)"));
    model.flash = Some(format!("{what} will be offered again: r runs"));
    cmds.push(Command::Unreject { signature, key });
}

fn save(model: &mut Model, _cmds: &mut [Command]) {
    let Some(s) = model.run.summary.as_ref().filter(|s| !s.plan.is_empty() && s.validated) else {
        model.flash = Some("no validated plan to write yet".into());
        return;
    };
    let label = model.run.scene.as_ref().map(|r| r.label.replace('/', "-")).unwrap_or_default();
    let n = s.plan.len();
    let root = model.save_root.trim_end_matches('/');
    model.save_to = Some(TextBuffer::new(&format!("{root}/{label}-{n}-steps")));
    model.flash = Some("w: the folder to write into (Enter writes, Esc cancels)".into());
}

fn submit_save(model: &mut Model, dir: String, cmds: &mut Vec<Command>) {
    let (Some(s), Some(scene)) = (model.run.summary.as_ref(), model.run.scene.clone()) else {
        return;
    };
    if dir.is_empty() {
        model.flash = Some("no folder given; nothing written".into());
        return;
    }
    // The approved patch of this run, if any: the domain is written patched.
    let fixes = model.decided.iter().rev().find_map(|d| match (&d.item, &d.decision) {
        (ApprovalItem::Patch { patch }, Decision::Accept)
            if d.signature == model.run.signature && s.fixes.contains(&patch.id) =>
        {
            Some(patch.fixes.clone())
        }
        _ => None,
    });
    cmds.push(Command::Save { dir, scene, plan: s.plan.clone(), cost: s.cost.unwrap_or(0), fixes });
}

fn start_run(model: &mut Model, cmds: &mut Vec<Command>) {
    if model.busy() {
        model.flash = Some("a solve is already running (c cancels)".into());
        return;
    }
    let Some(scene) = model.selected_scene() else {
        model.flash = Some("pick a scene first".into());
        return;
    };
    let mut goal = model.goal.confirmed.clone().unwrap_or(GoalChoice::ProblemGoal);
    if matches!(goal, GoalChoice::Atoms { .. })
        && model.goal.scene.as_deref() != Some(scene.label.as_str())
    {
        // The typed goal belongs to another scene: this one runs with its own goal.
        model.log(
            Level::Info,
            format!(
                "the typed goal was for {}; {} runs with its own goal",
                model.goal.scene.as_deref().unwrap_or("another scene"),
                scene.label
            ),
        );
        model.goal = GoalState {
            confirmed: Some(GoalChoice::ProblemGoal),
            scene: Some(scene.label.clone()),
            ..Default::default()
        };
        goal = GoalChoice::ProblemGoal;
    }
    model.accept_all = false;
    // A new run starts a new plan: the simulator's state of the last one is stale.
    if model.sim.status != SimStatus::Running {
        model.sim = SimState::default();
    }
    model.log(Level::Info, format!("run {}", scene.label));
    model.run =
        RunState { scene: Some(scene.clone()), status: RunStatus::Solving, ..Default::default() };
    model.scroll = Scrolls::default();
    model.screen = Screen::Solve;
    cmds.push(Command::StartSolve { scene, goal });
}

fn on_event(model: &mut Model, event: Event, cmds: &mut Vec<Command>) {
    if matches!(event, Event::LlmResponse { .. } | Event::LlmRejected { .. }) {
        model.waiting = None;
    }
    let run = &mut model.run;
    let line: Option<(Level, String)> = match event {
        Event::Signature { signature, .. } => {
            let l = format!("signature {}", short(&signature));
            // A typed goal's entries are named after the run that made them.
            if let (Some(scene), Some(GoalChoice::Atoms { atoms, .. })) =
                (run.scene.as_ref(), model.goal.confirmed.as_ref())
            {
                let known = (signature.clone(), scene.label.clone(), atoms.join(" "));
                if !model.cache.known_goals.contains(&known) {
                    model.cache.known_goals.push(known);
                }
            }
            run.signature = Some(signature);
            Some((Level::Info, l))
        }
        Event::CacheLookup { table, hit } => {
            let table = table.table().to_string();
            let l = format!("{table}: {}", if hit { "hit" } else { "miss" });
            run.lookups.push((table, hit));
            Some((Level::Info, l))
        }
        Event::StaleCacheEntry { table, reason } => {
            Some((Level::Warn, format!("stale {} entry skipped: {reason}", table.table())))
        }
        Event::Branch { branch } => {
            run.branch = Some(branch);
            Some((Level::Info, format!("branch: {branch}")))
        }
        Event::SolverStarted { purpose, search } => {
            let l = format!("solver started ({purpose}, {search})");
            run.solver = Some(SolverStats { purpose, search, ..Default::default() });
            run.history.clear();
            Some((Level::Info, l))
        }
        Event::SolverProgress { expanded, generated, evaluated, best_h, f_layer, elapsed_ms } => {
            let s = run.solver.get_or_insert_with(Default::default);
            s.expanded = expanded;
            s.generated = generated;
            s.evaluated = evaluated;
            s.best_h = best_h.or(s.best_h);
            s.f_layer = f_layer.or(s.f_layer);
            s.elapsed_ms = elapsed_ms;
            run.history.push(ProgressPoint { elapsed_ms, expanded, best_h });
            if run.history.len() > HISTORY_CAPACITY {
                // Keep the whole run's shape: drop every other sample.
                let mut i = 0;
                run.history.retain(|_| {
                    i += 1;
                    i % 2 == 0
                });
            }
            None
        }
        Event::SolverFinished { status, cost, plan_len, expanded, ms } => {
            let l = format!("solver {status}: {plan_len} steps, {expanded} expanded, {ms} ms");
            if let Some(s) = run.solver.as_mut() {
                s.expanded = expanded;
                s.elapsed_ms = ms;
            }
            let purpose = run.solver.as_ref().map(|s| s.purpose.clone()).unwrap_or_default();
            let status = status.to_string();
            run.runs.push(SolverRun { purpose, status, cost, plan_len, expanded, ms });
            Some((Level::Info, l))
        }
        Event::LlmRequest { mode, prompt_sha, .. } => {
            let l = format!("LLM {mode} request (prompt {})", short(&prompt_sha));
            let mode = mode.to_string();
            run.llm.push(LlmCall { mode, prompt_sha, model: None, ms: None, rejected: None });
            Some((Level::Info, l))
        }
        Event::LlmResponse { mode, model: m, ms, .. } => {
            let l = format!("LLM {mode} reply from {m} in {ms} ms");
            if let Some(c) =
                run.llm.iter_mut().rev().find(|c| c.mode == mode.name() && c.model.is_none())
            {
                c.model = Some(m);
                c.ms = Some(ms);
            }
            Some((Level::Info, l))
        }
        Event::LlmRejected { mode, reason } => {
            if let Some(c) = run.llm.iter_mut().rev().find(|c| c.mode == mode.name()) {
                c.rejected = Some(reason.clone());
            }
            Some((Level::Warn, format!("LLM {mode} reply rejected: {reason}")))
        }
        Event::Validation { plan, valid, detail } => {
            let l = format!(
                "validation of {} steps: {}{}",
                plan.len(),
                if valid { "valid" } else { "INVALID" },
                if detail.is_empty() { String::new() } else { format!(" ({detail})") }
            );
            run.validation = Some((valid, detail));
            Some((if valid { Level::Info } else { Level::Warn }, l))
        }
        Event::FeedbackProposed { feedback, fixed_plan } => Some((
            Level::Info,
            format!("feedback {}: {} ({} step fix)", feedback.id, feedback.issue, fixed_plan.len()),
        )),
        Event::PatchProposed { patch } => Some((
            Level::Info,
            format!(
                "patch {}: {} fixes, {}",
                patch.id,
                patch.fixes.fixes.len(),
                if patch.resolves { "re-solves" } else { "does not re-solve" }
            ),
        )),
        Event::Approval { item, decision, by } => {
            Some((Level::Info, format!("{item} {} by {by}", decision_word(&decision))))
        }
        Event::CacheWrite { table, signature } => {
            let table = table.table().to_string();
            let l = format!("cached in {table}: {}", short(&signature));
            run.cache_writes.push((table, signature));
            model.cache.loaded = false;
            cmds.push(Command::LoadCache);
            Some((Level::Info, l))
        }
        Event::Log { message } => Some((Level::Info, message)),
    };
    if let Some((level, text)) = line {
        model.log(level, text);
    }
}

fn on_sim(model: &mut Model, u: SimUpdate) {
    let sim = &mut model.sim;
    match u {
        SimUpdate::Started { mcap_path } => {
            // A new run starts from a clean panel: nothing of the last plan's step, progress
            // or joints stays on screen.
            *sim = Default::default();
            sim.status = SimStatus::Running;
            sim.mcap_path = mcap_path;
        }
        SimUpdate::Sample(s) => {
            let keep = |old: Option<&JointView>, j: &super::msg::JointSample| {
                let mut hist = old.map(|o| o.velocity_history.clone()).unwrap_or_default();
                hist.push(j.velocity.abs());
                if hist.len() > VELOCITY_CAPACITY {
                    hist.remove(0);
                }
                JointView {
                    name: j.name.clone(),
                    position: j.position,
                    min: j.min,
                    max: j.max,
                    velocity: j.velocity,
                    effort: j.effort,
                    velocity_history: hist,
                }
            };
            sim.joints =
                s.joints.iter().enumerate().map(|(i, j)| keep(sim.joints.get(i), j)).collect();
            sim.gripper = s.gripper.as_ref().map(|g| keep(sim.gripper.as_ref(), g));
            sim.step = s.step;
            sim.action = s.action;
            sim.progress = s.progress.clamp(0.0, 1.0);
            sim.sim_time = s.sim_time;
            sim.real_time_factor = s.real_time_factor;
        }
        SimUpdate::Layout(l) => sim.layout = Some(l),
        SimUpdate::Fixtures { base, values } => {
            if let Some(l) = sim.layout.as_mut() {
                l.update(base, &values);
            }
        }
        SimUpdate::Checked { index, goal, held, checked, missing } => {
            sim.check = Some(KernelView { index, goal, held, checked, missing });
        }
        SimUpdate::Finished { summary } => {
            sim.status = SimStatus::Finished;
            sim.progress = 1.0;
            sim.step = None;
            sim.outcome = Some(summary.clone());
            model.log(Level::Info, format!("simulation finished: {summary}"));
        }
        SimUpdate::Failed { error } => {
            sim.status = SimStatus::Failed(error.clone());
            sim.outcome = Some(format!("failed: {error}"));
            model.log(Level::Error, format!("simulation failed: {error}"));
        }
    }
}
