//! The command line as a user meets it: the binary run as a process, its exit codes, what it
//! prints and what it leaves on disk (only ever inside temp dirs).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

#[path = "support/gripper.rs"]
mod gripper;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The binary with a private home and data directory, so nothing reaches the user's.
fn cogent(home: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cogent"));
    c.current_dir(root())
        .env("HOME", home)
        .env("XDG_DATA_HOME", home.join("data"))
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env_remove("COGENT_SESSIONS")
        .env_remove("COGENT_CACHE")
        .env_remove("COGENT_DOMAINS")
        .env_remove("COGENT_LLM")
        .stdin(Stdio::null());
    c
}

fn run(c: &mut Command) -> Output {
    c.output().expect("run cogent")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Every file below `dir`.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else { return out };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn d(rel: &str) -> PathBuf {
    root().join(rel)
}

#[test]
fn tui_without_a_terminal_says_so_points_to_solve_and_writes_nothing() {
    let home = tempfile::tempdir().expect("tempdir");
    for args in [&[][..], &["tui"][..], &["--no-record"][..], &["tui", "--no-record"][..]] {
        let out = run(cogent(home.path()).args(args));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("the TUI needs a terminal"), "{args:?}: {err}");
        assert!(err.contains("cogent solve"), "{args:?}: {err}");
        assert!(!err.contains("os error"), "{args:?}: {err}");
    }
    assert_eq!(files_under(home.path()), Vec::<PathBuf>::new(), "nothing written");
}

#[test]
fn bare_cogent_takes_the_same_flags_as_cogent_tui() {
    let home = tempfile::tempdir().expect("tempdir");
    let sessions = home.path().join("elsewhere");
    let flags = ["--llm", "offline", "--no-cache", "--label", "x", "--domains", "domains"];
    for prefix in [&[][..], &["tui"][..]] {
        let mut args: Vec<&str> = prefix.to_vec();
        args.extend(flags);
        let out = run(cogent(home.path()).args(&args).arg("--sessions").arg(&sessions));
        let err = text(&out.stderr);
        assert!(err.contains("the TUI needs a terminal"), "{args:?} refused: {err}");
    }
    let top = text(&run(cogent(home.path()).arg("--help")).stdout);
    let tui = text(&run(cogent(home.path()).args(["tui", "--help"])).stdout);
    for flag in ["--no-record", "--sessions", "--cache", "--no-cache", "--llm", "--domains"] {
        assert!(top.contains(flag), "`cogent --help` lacks {flag}:\n{top}");
        assert!(tui.contains(flag), "`cogent tui --help` lacks {flag}:\n{tui}");
    }
    // A subcommand is still a subcommand.
    let out = run(cogent(home.path()).args(["check", "domains/beer/domain.pddl"]));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

#[test]
fn solve_help_describes_domain_and_problem() {
    let home = tempfile::tempdir().expect("tempdir");
    let out = text(&run(cogent(home.path()).args(["solve", "-h"])).stdout);
    let line = |name: &str| {
        out.lines()
            .find(|l| l.trim_start().starts_with(name))
            .map(str::to_string)
            .unwrap_or_default()
    };
    assert!(line("<DOMAIN>").contains("domain file"), "{out}");
    assert!(line("<PROBLEM>").contains("problem file"), "{out}");
}

#[test]
fn cache_list_has_a_header_row() {
    let home = tempfile::tempdir().expect("tempdir");
    let cache = home.path().join("c.sqlite");
    let out = run(cogent(home.path())
        .args(["solve", "domains/beer/domain.pddl", "domains/beer/problem.pddl"])
        .args(["--approve", "all", "--cache"])
        .arg(&cache));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = run(cogent(home.path()).args(["cache", "list", "--cache"]).arg(&cache));
    let list = text(&out.stdout);
    let mut lines = list.lines();
    let head = lines.next().unwrap_or_default();
    for col in ["KIND", "SIGNATURE", "DOMAIN", "SOURCE", "SIZE", "APPROVED BY"] {
        assert!(head.contains(col), "header {head:?} lacks {col}");
    }
    let row = lines.next().unwrap_or_default();
    assert!(row.starts_with("plan  "), "{list}");
    // The columns line up: the signature starts under SIGNATURE.
    assert_eq!(head.find("SIGNATURE"), Some(6), "{list}");
    assert_eq!(head.find("SOURCE"), row.find(" llm-fixed").or(row.find(" solver")).map(|i| i + 1));
}

#[test]
fn readme_names_the_cache_file_the_code_uses() {
    let home = tempfile::tempdir().expect("tempdir");
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README");
    assert!(!readme.contains("cache.sqlite3"), "README names cache.sqlite3");
    assert!(readme.contains("cogent/cache.sqlite"), "README does not name the cache file");
    assert!(readme.contains("cogent/sessions/"), "README does not say where sessions go");
    // The code's default, seen through a command that creates it.
    let out = run(cogent(home.path()).args([
        "solve",
        "domains/beer/domain.pddl",
        "domains/beer/problem.pddl",
        "--approve",
        "none",
    ]));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let made = files_under(home.path());
    assert!(
        made.iter().any(|p| p.ends_with("data/cogent/cache.sqlite")),
        "the default cache is not <data>/cogent/cache.sqlite: {made:?}"
    );
    assert!(d("README.md").exists());
}

/// Runs with stdout going to `path` (e.g. `/dev/full`).
fn run_to(c: &mut Command, path: &str) -> Output {
    let f = std::fs::OpenOptions::new().write(true).open(path).expect("open the output");
    c.stdout(f).stderr(Stdio::piped());
    let child = c.spawn().expect("spawn");
    child.wait_with_output().expect("wait")
}

const BEER_D: &str = "domains/beer/domain.pddl";
const BEER_P: &str = "domains/beer/problem.pddl";
const BEER_PLAN: &str = "domains/beer/fast-downward.plan";

#[test]
fn durations_are_checked_once_for_every_command() {
    let home = tempfile::tempdir().expect("tempdir");
    let bad = ["2e19", "inf", "1e300", "nan", "0", "-1", "soon", "700000"];
    for t in bad {
        for cmd in
            [&["plan", BEER_D, BEER_P][..], &["solve", BEER_D, BEER_P, "--approve", "none"][..]]
        {
            let out = run(cogent(home.path())
                .args(cmd)
                .args(["--no-cache"].iter().filter(|_| cmd[0] == "solve"))
                .arg(format!("--time-limit={t}")));
            let err = text(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{} --time-limit {t}: {err}", cmd[0]);
            assert!(err.contains("--time-limit"), "{} --time-limit {t}: {err}", cmd[0]);
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    // `sim --replan-time-limit` too (it panicked on inf, nan and 1e300).
    for t in bad {
        let out = run(cogent(home.path())
            .args(["sim", "domains/cube-black-dot/domain.pddl"])
            .args(["domains/cube-black-dot/problem.pddl"])
            .arg(format!("--replan-time-limit={t}")));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "sim --replan-time-limit {t}: {err}");
        assert!(err.contains("--replan-time-limit"), "{t}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = run(cogent(home.path()).args(["replay", "sessions/x.jsonl", "--speed", "inf"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--speed"), "{}", text(&out.stderr));
    // The stated maximum is accepted.
    let out = run(cogent(home.path()).args(["plan", BEER_D, BEER_P, "--time-limit", "604800"]));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let help = text(&run(cogent(home.path()).args(["plan", "--help"])).stdout);
    assert!(help.contains("at most one week"), "{help}");
}

#[test]
fn a_full_stdout_is_exit_2_with_a_message() {
    if !Path::new("/dev/full").exists() {
        return eprintln!("SKIPPED: no /dev/full here");
    }
    let home = tempfile::tempdir().expect("tempdir");
    let cache = home.path().join("c.sqlite");
    let cmds: Vec<Vec<String>> = vec![
        vec!["plan".into(), BEER_D.into(), BEER_P.into()],
        vec!["plan".into(), BEER_D.into(), BEER_P.into(), "--json".into()],
        vec!["validate".into(), BEER_D.into(), BEER_P.into(), BEER_PLAN.into()],
        vec!["check".into(), BEER_D.into(), BEER_P.into()],
        vec!["solve".into(), BEER_D.into(), BEER_P.into(), "--approve".into(), "all".into()],
        vec!["cache".into(), "list".into()],
        vec!["replay".into(), "sessions".into()],
        vec!["--help".into()],
    ];
    for args in cmds {
        let out = run_to(cogent(home.path()).args(&args).env("COGENT_CACHE", &cache), "/dev/full");
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        if args[0] != "replay" {
            assert!(err.contains("cannot write the output"), "{args:?}: {err}");
        }
    }
}

#[test]
fn an_output_path_that_is_an_input_is_refused() {
    let home = tempfile::tempdir().expect("tempdir");
    let dir = home.path();
    let d = dir.join("domain.pddl");
    let p = dir.join("problem.pddl");
    std::fs::copy(d_path(BEER_D), &d).expect("copy");
    std::fs::copy(d_path(BEER_P), &p).expect("copy");
    let before = std::fs::read(&d).expect("read");
    std::fs::hard_link(&d, dir.join("link.pddl")).expect("hard link");
    for out_name in ["domain.pddl", "./domain.pddl", "link.pddl", "problem.pddl"] {
        let out = run(cogent(dir).current_dir(dir).args([
            "plan",
            "domain.pddl",
            "problem.pddl",
            "--plan-file",
            out_name,
        ]));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{out_name}: {err}");
        assert!(err.contains("is an input"), "{out_name}: {err}");
    }
    assert_eq!(std::fs::read(&d).expect("read"), before, "the domain is unchanged");
    // A plan file that is not an input is written whole, and replaces an old one atomically
    // (nothing else is left in the folder).
    let plan = dir.join("out.plan");
    std::fs::write(&plan, "old").expect("write");
    let out = run(cogent(dir).current_dir(dir).args([
        "plan",
        "domain.pddl",
        "problem.pddl",
        "--plan-file",
        "out.plan",
    ]));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let written = std::fs::read_to_string(&plan).expect("plan");
    assert!(written.starts_with('(') && written.contains("; cost = 7"), "{written}");
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["domain.pddl", "link.pddl", "out.plan", "problem.pddl"]);
}

fn d_path(rel: &str) -> PathBuf {
    root().join(rel)
}

#[test]
fn inputs_are_capped_and_the_cap_can_be_raised() {
    let home = tempfile::tempdir().expect("tempdir");
    if !Path::new("/dev/zero").exists() {
        return eprintln!("SKIPPED: no /dev/zero here");
    }
    let cases: Vec<Vec<&str>> = vec![
        vec!["check", "/dev/zero"],
        vec!["plan", "/dev/zero", BEER_P],
        vec!["validate", BEER_D, BEER_P, "/dev/zero"],
        vec!["replay", "/dev/zero"],
    ];
    for args in cases {
        let out = run(cogent(home.path()).args(&args).args(["--max-input-mb", "2"]));
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("larger than the 2 MB input limit"), "{args:?}: {err}");
        assert!(err.contains("--max-input-mb"), "{args:?}: {err}");
        assert!(err.len() < 2000, "{args:?}: {} bytes of error", err.len());
    }
    // A 3 MB plan file: refused at 2 MB, read at 4 MB (it is then a plan of comments).
    let big = home.path().join("big.plan");
    let mut body = std::fs::read_to_string(d_path(BEER_PLAN)).expect("plan");
    body.push_str(&format!("; {}\n", "x".repeat(3 * 1024 * 1024)));
    std::fs::write(&big, body).expect("write");
    let args = ["validate", BEER_D, BEER_P];
    let out = run(cogent(home.path()).args(args).arg(&big).args(["--max-input-mb", "2"]));
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let out = run(cogent(home.path()).args(args).arg(&big).args(["--max-input-mb", "4"]));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

#[test]
fn echoed_input_is_cut_and_control_characters_are_escaped() {
    let home = tempfile::tempdir().expect("tempdir");
    let dir = home.path();
    let cases = [
        ("long", format!("(pick-up-tool robot {})\n", "a".repeat(5_000_000))),
        ("junk", format!("{}\n", "z".repeat(5_000_000))),
        ("escape", "(move robot \x1b[2J\x1b]0;owned\x07 fridge)\n".to_string()),
        ("escape-word", "\x1b[31mred\n".to_string()),
    ];
    for (name, body) in cases {
        let f = dir.join(format!("{name}.plan"));
        std::fs::write(&f, body).expect("write");
        let out = run(cogent(dir).args(["validate", BEER_D, BEER_P]).arg(&f));
        let (so, se) = (text(&out.stdout), text(&out.stderr));
        assert!(matches!(out.status.code(), Some(1) | Some(2)), "{name}: {so}{se}");
        assert!(so.len() + se.len() < 4000, "{name}: {} bytes echoed", so.len() + se.len());
        assert!(
            !so.contains('\x1b') && !se.contains('\x1b'),
            "{name}: raw ESC reached the terminal"
        );
    }
    // A session line of 5 MB: the replay error is cut too.
    let s = dir.join("s.jsonl");
    let head = std::fs::read_to_string(
        d_path("sessions")
            .read_dir()
            .expect("sessions")
            .flatten()
            .next()
            .expect("a session")
            .path(),
    )
    .expect("text");
    let first = head.lines().next().expect("header");
    std::fs::write(&s, format!("{first}\n{{\"kind\":\"{}\x1b\"}}\n", "k".repeat(5_000_000)))
        .expect("write");
    let out = run(cogent(dir).arg("replay").arg(&s));
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{se}");
    assert!(se.len() < 4000 && !se.contains('\x1b'), "{} bytes", se.len());
}

#[test]
fn plan_files_with_a_bom_or_cr_line_endings_validate() {
    let home = tempfile::tempdir().expect("tempdir");
    let plan = std::fs::read_to_string(d_path(BEER_PLAN)).expect("plan");
    for (name, body) in [
        ("bom", format!("\u{feff}{plan}")),
        ("cr", plan.replace('\n', "\r")),
        ("crlf", plan.replace('\n', "\r\n")),
        ("bom-cr", format!("\u{feff}{}", plan.replace('\n', "\r"))),
    ] {
        let f = home.path().join(format!("{name}.plan"));
        std::fs::write(&f, body).expect("write");
        let out = run(cogent(home.path()).args(["validate", BEER_D, BEER_P]).arg(&f));
        let so = text(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{name}: {so}{}", text(&out.stderr));
        assert!(so.contains("Plan valid: 7 steps"), "{name}: {so}");
    }
}

#[test]
fn validate_warns_when_the_cost_line_lies() {
    let home = tempfile::tempdir().expect("tempdir");
    let plan = std::fs::read_to_string(d_path(BEER_PLAN)).expect("plan");
    let f = home.path().join("lie.plan");
    std::fs::write(&f, plan.replace("; cost = 7", "; cost = 3")).expect("write");
    let out = run(cogent(home.path()).args(["validate", BEER_D, BEER_P]).arg(&f));
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{se}");
    assert!(se.contains("says `; cost = 3`, but the plan costs 7"), "{se}");
    // The honest file says nothing.
    let out = run(cogent(home.path()).args(["validate", BEER_D, BEER_P, BEER_PLAN]));
    assert!(!text(&out.stderr).contains("warning"), "{}", text(&out.stderr));
}

#[test]
fn a_cost_that_overflows_is_reported() {
    let home = tempfile::tempdir().expect("tempdir");
    let dir = home.path();
    std::fs::write(
        dir.join("d.pddl"),
        "(define (domain big) (:requirements :action-costs)\n\
         (:predicates (p) (q))\n(:functions (total-cost) - number)\n\
         (:action a :parameters () :precondition (p) :effect (and (q) (increase (total-cost) 9000000000000000000))))\n",
    )
    .expect("write");
    std::fs::write(
        dir.join("p.pddl"),
        "(define (problem big1) (:domain big) (:init (p) (= (total-cost) 0)) (:goal (q)) (:metric minimize (total-cost)))\n",
    )
    .expect("write");
    std::fs::write(dir.join("x.plan"), "(a)\n(a)\n").expect("write");
    let out = run(cogent(dir).current_dir(dir).args(["validate", "d.pddl", "p.pddl", "x.plan"]));
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{so}{se}");
    assert!(se.contains("overflows"), "{so}{se}");
    assert!(!so.contains("9223372036854775807"), "{so}");
}

/// Every bad input above, once more, as a sweep: nothing exits 101.
#[test]
fn nothing_exits_101_on_the_listed_inputs() {
    let home = tempfile::tempdir().expect("tempdir");
    let sweeps: Vec<Vec<&str>> = vec![
        vec!["plan", BEER_D, BEER_P, "--time-limit", "2e19"],
        vec!["solve", BEER_D, BEER_P, "--time-limit", "inf", "--no-cache"],
        vec!["solve", BEER_D, BEER_P, "--time-limit", "1e300", "--no-cache"],
        vec!["solve", BEER_D, BEER_P, "--time-limit", "nan", "--no-cache"],
        vec!["solve", BEER_D, BEER_P, "--time-limit", "0", "--no-cache"],
        vec!["plan", BEER_D, BEER_P, "--plan-file", BEER_D],
        vec!["check", "/dev/zero", "--max-input-mb", "1"],
        vec!["replay", "/dev/zero", "--max-input-mb", "1"],
        vec!["validate", BEER_D, BEER_P, "/dev/zero", "--max-input-mb", "1"],
    ];
    for args in sweeps {
        let out = run(cogent(home.path()).args(&args));
        assert_ne!(out.status.code(), Some(101), "{args:?}: {}", text(&out.stderr));
        assert!(out.status.code().is_some(), "{args:?} was killed");
    }
}

/// A server that accepts connections and never answers: `solve` shows a live wait line on
/// stderr for each attempt, and the transport's defaults are the stated 60 s × 3 attempts.
#[test]
fn a_hung_server_shows_a_live_wait_on_stderr() {
    let d = cogent::llm::transport::TransportConfig::default();
    assert_eq!((d.timeout.as_secs(), d.max_retries + 1), (60, 3), "the stated default");
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README");
    assert!(readme.contains("60 s") && readme.contains("3 attempts"), "README states the timeout");

    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = listener.local_addr().expect("addr").port();
    let held = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let keep = held.clone();
    std::thread::spawn(move || {
        for s in listener.incoming().flatten() {
            keep.lock().map(|mut v| v.push(s)).ok();
        }
    });
    let home = tempfile::tempdir().expect("tempdir");
    let cfg = home.path().join("config.toml");
    std::fs::write(&cfg, "[transport]\ntimeout_secs = 2.5\nmax_retries = 1\nmin_backoff_ms = 10\n")
        .expect("write");
    let out = run(cogent(home.path())
        .args(["solve", BEER_D, BEER_P, "--llm", "anthropic", "--approve", "all", "--no-cache"])
        .env("COGENT_CONFIG", &cfg)
        .env("ANTHROPIC_API_KEY", "x")
        .env("ANTHROPIC_BASE_URL", format!("http://127.0.0.1:{port}")));
    let err = text(&out.stderr);
    assert!(err.contains("waiting for the model (attempt 1 of 2, 1 s)"), "{err}");
    assert!(err.contains("waiting for the model (attempt 2 of 2, 1 s)"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `cogent solve` reads the agent override from `config.toml`'s `[commonsense]` table: naming
/// the rooms the agent leaves the pantry's light alone; a bad entry is an input error naming the
/// file.
#[test]
fn solve_reads_the_agent_override_from_the_config_file() {
    let home = tempfile::tempdir().expect("tempdir");
    let cfg = home.path().join("config.toml");
    let solve = |cfg: &Path| {
        run(cogent(home.path())
            .args(["solve", "domains/families/house/domain.pddl"])
            .args(["domains/families/house/problem-pantry-light.pddl"])
            .args(["--approve", "all", "--json", "--no-cache"])
            .env("COGENT_CONFIG", cfg))
    };
    std::fs::write(&cfg, "[commonsense]\nagents = [\"room\"]\n").expect("write");
    let out = solve(&cfg);
    let so = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{so}{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&so).expect("one JSON object");
    assert_eq!(v["branch"], "reviewed-ok", "{so}");
    std::fs::write(&cfg, "[commonsense]\nagents = \"room\"\n").expect("write");
    let out = solve(&cfg);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("config.toml") && err.contains("[commonsense]"), "{err}");
}

/// The gap analysis's provider fails (nothing listens at the base URL): the run says so in a
/// warning and exits 15, which scripts can tell from a proof (10).
#[test]
fn a_failed_gap_analysis_is_a_warning_and_exit_15() {
    let home = tempfile::tempdir().expect("tempdir");
    let cfg = home.path().join("config.toml");
    std::fs::write(&cfg, "[transport]\ntimeout_secs = 2\nmax_retries = 0\n").expect("write");
    let out = run(cogent(home.path())
        .args(["solve", "domains/microwave-flawed/domain.pddl"])
        .args(["domains/microwave-flawed/problem.pddl", "--llm", "anthropic"])
        .args(["--approve", "all", "--json", "--no-cache"])
        .env("COGENT_CONFIG", &cfg)
        .env("ANTHROPIC_API_KEY", "x")
        .env("ANTHROPIC_BASE_URL", "http://127.0.0.1:9"));
    let so = text(&out.stdout);
    assert_eq!(out.status.code(), Some(15), "{so}{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&so).expect("one JSON object");
    assert_eq!(v["branch"], "unsolvable");
    assert_eq!(v["provider_failed"], true);
    let warnings = v["warnings"].as_array().expect("warnings");
    assert!(
        warnings.iter().any(|w| w.as_str().is_some_and(|w| w.contains("gap analysis failed"))),
        "{so}"
    );
    // The offline provider's answer to the same task is a repair, not a provider failure.
    let out = run(cogent(home.path())
        .args(["solve", "domains/microwave-flawed/domain.pddl"])
        .args(["domains/microwave-flawed/problem.pddl", "--approve", "none", "--no-cache"]));
    assert_ne!(out.status.code(), Some(15), "{}", text(&out.stdout));
}

/// A cache write that fails (here: another process holds the write lock past the busy
/// timeout) keeps the finished result: the validated plan is printed with one warning, exit 0.
#[test]
fn a_failed_cache_write_keeps_the_result() {
    let home = tempfile::tempdir().expect("tempdir");
    let cache = home.path().join("c.sqlite");
    let seed =
        ["solve", "domains/glass-of-water/domain.pddl", "domains/glass-of-water/problem.pddl"];
    let out = run(cogent(home.path()).args(seed).args(["--approve", "all", "--cache"]).arg(&cache));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let lock = rusqlite::Connection::open(&cache).expect("open");
    lock.execute_batch("BEGIN IMMEDIATE").expect("hold the write lock");
    let out = run(cogent(home.path())
        .args(["solve", BEER_D, BEER_P, "--approve", "all", "--cache"])
        .arg(&cache));
    drop(lock);
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}{se}");
    assert!(so.contains("plan (8 steps, cost 8, validated)"), "{so}");
    assert_eq!(so.matches("was not cached").count(), 1, "{so}");
    assert!(so.contains("locked"), "the warning names the cause: {so}");
    assert!(!so.contains("; approved result cached"), "{so}");
    assert!(se.matches("locked").count() <= 1, "{se}");
}

/// `cache list` on a cache that cannot be looked at is an error, not "(empty cache)".
#[test]
fn cache_list_on_an_unreachable_cache_is_an_error() {
    let home = tempfile::tempdir().expect("tempdir");
    // A path through a file: the folder cannot be entered (ENOTDIR, for every user).
    let file = home.path().join("file");
    std::fs::write(&file, "x").expect("write");
    let out =
        run(cogent(home.path()).args(["cache", "list", "--cache"]).arg(file.join("c.sqlite")));
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{so}{se}");
    assert!(se.contains("cannot read the cache"), "{se}");
    assert!(!so.contains("empty cache"), "{so}");
    // A folder without search permission (only meaningful for a user the kernel checks).
    use std::os::unix::fs::PermissionsExt;
    let locked = home.path().join("locked");
    std::fs::create_dir(&locked).expect("mkdir");
    std::fs::write(locked.join("c.sqlite"), "").expect("write");
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o000)).expect("chmod");
    let probe = std::fs::metadata(locked.join("c.sqlite"));
    if probe.is_ok() {
        eprintln!("SKIPPED (part): this user enters any folder (root); the ENOTDIR case ran");
    } else {
        let out = run(cogent(home.path())
            .args(["cache", "list", "--cache"])
            .arg(locked.join("c.sqlite")));
        assert_eq!(out.status.code(), Some(2), "{}", text(&out.stdout));
        assert!(text(&out.stderr).contains("ermission denied"), "{}", text(&out.stderr));
    }
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).expect("chmod");
}

/// Writes generated gripper files into `dir`.
fn write_gripper(dir: &Path, balls: usize) -> (PathBuf, PathBuf) {
    let (domain, problem) = gripper::pddl(balls);
    let (d, p) = (dir.join("domain.pddl"), dir.join("problem.pddl"));
    std::fs::write(&d, domain).expect("write the domain");
    std::fs::write(&p, problem).expect("write the problem");
    (d, p)
}

/// The optimal search cannot finish gripper with 24 balls in a second (half of the 2 s limit);
/// the loop hands over to the satisficing planner within the rest of the limit, says so in the
/// JSON, and the plan validates (`limit-reached` is what it printed before, with no plan).
#[test]
fn solve_falls_back_to_the_satisficing_planner_when_the_optimal_search_runs_out() {
    let home = tempfile::tempdir().expect("tempdir");
    let (dom, prob) = write_gripper(home.path(), 24);
    let out = run(cogent(home.path())
        .args(["solve", "--json", "--no-cache", "--approve", "none", "--time-limit", "2", "-v"])
        .arg(&dom)
        .arg(&prob));
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}{se}");
    let v: serde_json::Value = serde_json::from_str(&so).expect("one JSON object");
    assert_eq!(v["search"], "satisficing", "{so}");
    assert_eq!(v["validated"], true, "{so}");
    assert_ne!(v["branch"], "limit-reached", "{so}");
    // Gripper's closed form: 6 steps a pair of balls (pick, pick, move, drop, drop, move back;
    // no move back at the end), so 24 balls need at least 3 * 24 - 1 = 71 steps.
    let steps = v["plan"].as_array().map_or(0, |p| p.len());
    assert!(steps >= 71, "{steps} steps is below the optimum: {so}");
    assert_eq!(v["cost"].as_i64(), Some(steps as i64), "unit costs: {so}");
    if let Some(a) = v["anytime"].as_object() {
        assert!(a["final_cost"].as_i64() < a["first_cost"].as_i64(), "{so}");
    }
    // The optimal search ran first and reached its limit; the fallback is logged.
    let first = se.lines().find(|l| l.contains("solver-finished")).unwrap_or_default();
    assert!(first.contains("\"status\":\"limit\""), "{first}");
    assert!(se.contains("falling back to the satisficing planner"), "{se}");
}

/// `../shared/benchmarks/ipc` beside the checkout (`../../shared` from a worktree under
/// `wt/`), or `None` (skipped) where it is absent; CI must have it.
fn ipc_suite() -> Option<PathBuf> {
    let found = ["../shared/benchmarks/ipc", "../../shared/benchmarks/ipc"]
        .into_iter()
        .map(|rel| root().join(rel))
        .find(|d| d.join("reference.tsv").is_file());
    if found.is_none() {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "the IPC suite is absent under CI");
        eprintln!("SKIPPED: the IPC suite is not beside the checkout");
    }
    found
}

/// The time limit bounds the whole run, the offline review included: depot p03's plan has
/// many facts to check for side effects (at `--time-limit 2` the run took 23 s, nearly all of
/// it the review). Now the run ends near the limit (6 s here, for an unoptimised build: 3 s of optimal
/// search, 1.5 s of the satisficing fallback, the rest for the review), shows the validated
/// plan, says the review was cut short and caches nothing.
#[test]
fn solve_keeps_the_review_within_the_time_limit() {
    let Some(ipc) = ipc_suite() else { return };
    let home = tempfile::tempdir().expect("tempdir");
    let start = std::time::Instant::now();
    let out = run(cogent(home.path())
        .args(["solve", "--json", "--no-cache", "--approve", "all", "--time-limit", "6"])
        .arg(ipc.join("depot/domain.pddl"))
        .arg(ipc.join("depot/p03.pddl")));
    let wall = start.elapsed().as_secs_f64();
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}{se}");
    let v: serde_json::Value = serde_json::from_str(&so).expect("one JSON object");
    assert_eq!(v["validated"], true, "{so}");
    assert_eq!(v["cached"], false, "a cut review caches nothing: {so}");
    let warnings = v["warnings"].as_array().cloned().unwrap_or_default();
    assert!(warnings.iter().any(|w| w.as_str().is_some_and(|w| w.contains("cut short"))), "{so}");
    // Start-up, parsing and grounding (an unoptimised build on a loaded machine) come on top
    // of the 6 s, but not the 20 s more the whole review takes.
    assert!(wall < 15.0, "the run took {wall:.1} s at --time-limit 6");
}

/// `bench planner --all` runs every problem file of a suite folder (not the domain files, also
/// `orig-domain.pddl`), and its table has a cost and a wall-time column for every `--sat`
/// variant, each row as wide as the header.
#[test]
fn bench_planner_tables_every_satisficing_variant() {
    let home = tempfile::tempdir().expect("tempdir");
    let suite = home.path().join("suite");
    let dir = suite.join("gripper");
    std::fs::create_dir_all(&dir).expect("mkdir");
    for balls in [2, 3] {
        let (domain, problem) = gripper::pddl(balls);
        std::fs::write(dir.join("domain.pddl"), &domain).expect("write");
        std::fs::write(dir.join("orig-domain.pddl"), &domain).expect("write");
        std::fs::write(dir.join(format!("p{balls}.pddl")), problem).expect("write");
    }
    let tsv = home.path().join("table.tsv");
    let out = run(cogent(home.path())
        .args(["bench", "planner", "--all", "--configs", "sat", "--limit", "10", "--suite"])
        .arg(&suite)
        .args(["--sat", "plusone,one+lmcount+pref", "--out"])
        .arg(&tsv));
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{so}{se}");
    assert!(so.contains("problems: 2 "), "{so}");
    assert!(so.contains("sat plusone: solved 2") && so.contains("sat one+lmcount+pref: solved 2"));
    let table = std::fs::read_to_string(&tsv).expect("the table");
    let rows: Vec<Vec<&str>> = table.lines().map(|l| l.split('\t').collect()).collect();
    let header = &rows[0];
    let col = |name: &str| {
        header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name}: {header:?}"))
    };
    let (a, b) = (col("sat:plusone"), col("sat:one+lmcount+pref"));
    col("sat:plusone_wall_s");
    col("sat:one+lmcount+pref_wall_s");
    assert_eq!(rows.len(), 3, "{table}");
    for row in &rows[1..] {
        assert_eq!(row.len(), header.len(), "{table}");
        // Gripper's optimum is 3n - 1 steps: both variants' plans are at least that long.
        let n: i64 = row[1].trim_start_matches('p').trim_end_matches(".pddl").parse().expect("n");
        for c in [a, b] {
            let cost: i64 = row[c].parse().unwrap_or_else(|_| panic!("{table}"));
            assert!(cost >= 3 * n - 1, "{table}");
        }
    }
}
