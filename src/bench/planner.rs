//! `cogent bench planner`: the IPC suite (or any folder of the same layout) with a per-problem
//! limit, our A*+LM-cut and GBFS+FF beside Fast Downward's `astar(lmcut())` and `lama-first`
//! (and ferroplan's `ff` when it is on the PATH), in the same run; compared with
//! `reference.tsv`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;

use crate::planner::{self, PlanOptions, Status};
use crate::search::{CancelToken, CostType, HeuristicKind, SearchConfig};

/// One satisficing variant of `--sat`: its name and configuration. `default`, or
/// `COST-TYPE[+HEURISTIC][+pref|+ffpref][+anyK]` (a second heuristic alternated with h_FF,
/// `none` for none; `pref`: preferred operators from both heuristics, `ffpref`: from h_FF
/// only; `anyK`: anytime restarts after the first plan with K times the first search's
/// evaluations).
fn sat_variant(spec: &str) -> anyhow::Result<(String, SearchConfig)> {
    let mut config = SearchConfig::default();
    if spec != "default" {
        // Lazy GBFS with h_FF and preferred operators, then what the spec names.
        config.alternate = None;
        config.preferred_from_all = false;
        config.improve = 0;
        let mut parts = spec.split('+');
        config.cost_type = parts.next().unwrap_or_default().parse::<CostType>()?;
        for part in parts {
            match part {
                "none" => config.alternate = None,
                "pref" => config.preferred_from_all = true,
                "ffpref" => config.preferred_from_all = false,
                any if any.starts_with("any") && any[3..].parse::<u32>().is_ok() => {
                    config.improve = any[3..].parse::<u32>().unwrap_or(0);
                }
                h => config.alternate = Some(h.parse::<HeuristicKind>()?),
            }
        }
    }
    Ok((spec.to_string(), config))
}

/// The value at quantile `q` (0..=1) of `v` (nearest rank).
fn quantile(mut v: Vec<f64>, q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((v.len() as f64 * q).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[i])
}

#[derive(Args, Debug, Clone)]
pub struct PlannerBench {
    /// The suite: one folder per domain with `domain.pddl` (or per-problem domain files).
    #[arg(long, default_value = super::IPC_SUITE)]
    pub suite: PathBuf,
    /// Time limit per problem and planner, in seconds.
    #[arg(long, default_value_t = 20.0)]
    pub limit: f64,
    /// Problems per domain (in the order of `reference.tsv`, else natural order).
    #[arg(long, default_value_t = 10)]
    pub first: usize,
    /// Only these domains (comma-separated folder names).
    #[arg(long)]
    pub domains: Option<String>,
    /// Run Fast Downward beside ours (path of the runner script).
    #[arg(long)]
    pub fd: Option<PathBuf>,
    /// Also run ferroplan's `ff` if it is on the PATH.
    #[arg(long)]
    pub ferroplan: bool,
    /// Run this `ff` binary beside ours (implies `--ferroplan`).
    #[arg(long, value_name = "PATH")]
    pub ff: Option<PathBuf>,
    /// Only every K-th problem of the suite (after `--domains`, before `--first`), for small
    /// samples of the whole suite.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub every: usize,
    /// Every problem file of the suite's domain folders, also when `reference.tsv` lists only
    /// some (their reference rows are still used); in natural order per domain.
    #[arg(long)]
    pub all: bool,
    /// Which of our configurations: opt, sat or both.
    #[arg(long, default_value = "both")]
    pub configs: String,
    /// Our satisficing variants to run (comma-separated), each `COST-TYPE` or
    /// `COST-TYPE+HEURISTIC` (the second heuristic alternated with h_FF), optionally `+pref`
    /// (preferred operators from both heuristics) or `+ffpref` (from h_FF only), `+anyK`
    /// (anytime restarts with K times the first search's evaluations), e.g.
    /// `normal,plusone,one+lmcount+pref+any4`; `default` is the default configuration. The first
    /// fills the `our_sat` columns; every variant gets a summary line.
    #[arg(long, default_value = "default")]
    pub sat: String,
    /// Write the table (tab-separated) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One row of `reference.tsv`.
#[derive(Clone, Debug)]
pub struct Reference {
    pub domain: String,
    pub problem: String,
    pub domain_file: String,
    pub opt_cost: Option<i64>,
    pub opt_expanded: Option<u64>,
    pub lama_cost: Option<i64>,
}

/// Reads `reference.tsv` (header line, tab-separated, `-` for none).
pub fn read_reference(path: &Path) -> anyhow::Result<Vec<Reference>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        anyhow::ensure!(
            f.len() >= 6,
            "{}:{}: expected 7 tab-separated fields",
            path.display(),
            i + 1
        );
        out.push(Reference {
            domain: f[0].to_string(),
            problem: f[1].to_string(),
            domain_file: f[2].to_string(),
            opt_cost: f[3].parse().ok(),
            opt_expanded: f[4].parse().ok(),
            lama_cost: f[5].parse().ok(),
        });
    }
    Ok(out)
}

/// A planner run measured from outside.
#[derive(Clone, Debug, Default)]
struct Run {
    solved: bool,
    cost: Option<i64>,
    expanded: Option<u64>,
    /// Search time as the planner reports it.
    search_s: Option<f64>,
    /// Wall time of the whole run (process for external planners).
    wall_s: f64,
    /// Our plan failed the validator (a bug; the run counts as unsolved).
    invalid: bool,
}

fn ours(domain: &Path, problem: &Path, search: SearchConfig, limit: f64) -> Run {
    let start = Instant::now();
    let Ok((d, p)) = crate::pddl::load_files(domain, problem) else { return Run::default() };
    let opts = PlanOptions { search, ..Default::default() }.with_time_limit(limit);
    match planner::plan(&d, &p, &opts, &CancelToken::new(), &mut |_| {}) {
        Ok(r) => Run {
            solved: r.status == Status::Solved,
            cost: r.cost,
            expanded: Some(r.expanded),
            search_s: Some(r.search_ms / 1000.0),
            wall_s: start.elapsed().as_secs_f64(),
            ..Run::default()
        },
        Err(e) => Run {
            wall_s: start.elapsed().as_secs_f64(),
            invalid: matches!(e, planner::PlannerError::InvalidPlan(_)),
            ..Run::default()
        },
    }
}

fn grab<T: std::str::FromStr>(text: &str, prefix: &str, suffix_cut: &[char]) -> Option<T> {
    text.lines().rev().find_map(|l| {
        let i = l.find(prefix)?;
        let rest = &l[i + prefix.len()..];
        let v: String = rest.trim().chars().take_while(|c| !suffix_cut.contains(c)).collect();
        v.trim().parse().ok()
    })
}

fn fast_downward(fd: &Path, domain: &Path, problem: &Path, optimal: bool, limit: f64) -> Run {
    // It runs in a temporary folder (for its sas_plan), so relative paths must be resolved here.
    let (domain, problem) = (absolute(domain), absolute(problem));
    let (domain, problem) = (domain.as_path(), problem.as_path());
    let dir = tempfile::tempdir().ok();
    let cwd = dir.as_ref().map(|d| d.path().to_path_buf()).unwrap_or_else(std::env::temp_dir);
    let mut cmd = Command::new(fd);
    cmd.current_dir(&cwd);
    let secs = format!("{}s", limit.ceil() as u64);
    if optimal {
        cmd.args(["--search-time-limit", &secs])
            .arg(domain)
            .arg(problem)
            .args(["--search", "astar(lmcut())"]);
    } else {
        cmd.args(["--alias", "lama-first", "--search-time-limit", &secs]).arg(domain).arg(problem);
    }
    let start = Instant::now();
    let out = cmd.output();
    let wall_s = start.elapsed().as_secs_f64();
    let Ok(out) = out else { return Run { wall_s, ..Run::default() } };
    let text = String::from_utf8_lossy(&out.stdout);
    let solved = text.contains("Solution found");
    Run {
        solved,
        cost: if solved { grab(&text, "Plan cost: ", &[' ']) } else { None },
        expanded: grab(&text, "Expanded ", &[' ']),
        search_s: grab(&text, "Search time: ", &['s', ' ']),
        wall_s,
        ..Run::default()
    }
}

fn absolute(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

fn ferroplan(ff: &Path, domain: &Path, problem: &Path, limit: f64) -> Run {
    let start = Instant::now();
    let Ok(mut out) = tempfile::tempfile() else { return Run::default() };
    let Ok(stdout) = out.try_clone() else { return Run::default() };
    let child = Command::new(ff)
        .arg("-o")
        .arg(domain)
        .arg("-f")
        .arg(problem)
        .stdout(stdout)
        .stderr(std::process::Stdio::null())
        .spawn();
    let Ok(mut child) = child else { return Run { wall_s: 0.0, ..Run::default() } };
    // Killed at the limit (it has no time limit of its own).
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break Some(st),
            Ok(None) if start.elapsed().as_secs_f64() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(std::time::Duration::from_millis(5)),
            Err(_) => break None,
        }
    };
    let wall_s = start.elapsed().as_secs_f64();
    let Some(status) = status else { return Run { wall_s, ..Run::default() } };
    let mut text = String::new();
    use std::io::{Read as _, Seek as _};
    if out.rewind().is_err() || out.read_to_string(&mut text).is_err() {
        return Run { wall_s, ..Run::default() };
    }
    // Classic FF output: `step    0: ACTION ARGS`, then `        1: ...`.
    let steps = text
        .lines()
        .filter(|l| {
            let t = l.trim_start().trim_start_matches("step").trim_start();
            t.split_once(':')
                .is_some_and(|(n, _)| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
        })
        .count();
    Run {
        solved: status.success() && steps > 0 && wall_s <= limit,
        cost: Some(steps as i64),
        wall_s,
        ..Run::default()
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

fn cell<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_else(|| "-".into())
}

/// One benchmark task: its domain and problem names and files, and its reference row.
struct BenchTask {
    domain: String,
    problem: String,
    domain_file: PathBuf,
    problem_file: PathBuf,
    reference: Option<Reference>,
}

/// The tasks to run: every `--every`th row of the suite's `reference.tsv` (or, without one,
/// of its problem files), at most `--first` a domain, only the `--domains` asked for.
fn pick_tasks(b: &PlannerBench) -> anyhow::Result<Vec<BenchTask>> {
    let mut seen = 0usize;
    let mut sampled = move || {
        seen += 1;
        (seen - 1) % b.every == 0
    };
    let reference_path = b.suite.join("reference.tsv");
    let mut tasks = Vec::new();
    let filter: Option<Vec<String>> =
        b.domains.as_ref().map(|s| s.split(',').map(|x| x.trim().to_string()).collect());
    if reference_path.exists() && !b.all {
        let mut per_domain: BTreeMap<String, usize> = BTreeMap::new();
        for r in read_reference(&reference_path)? {
            if filter.as_ref().is_some_and(|f| !f.contains(&r.domain)) || !sampled() {
                continue;
            }
            let n = per_domain.entry(r.domain.clone()).or_default();
            if *n >= b.first {
                continue;
            }
            *n += 1;
            let dir = b.suite.join(&r.domain);
            tasks.push(BenchTask {
                domain: r.domain.clone(),
                problem: r.problem.clone(),
                domain_file: dir.join(&r.domain_file),
                problem_file: dir.join(&r.problem),
                reference: Some(r),
            });
        }
    } else {
        let references: BTreeMap<(String, String), Reference> = if reference_path.exists() {
            read_reference(&reference_path)?
                .into_iter()
                .map(|r| ((r.domain.clone(), r.problem.clone()), r))
                .collect()
        } else {
            BTreeMap::new()
        };
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(&b.suite)
            .with_context(|| format!("reading {}", b.suite.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("domain.pddl").exists())
            .collect();
        dirs.sort();
        for dir in dirs {
            let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            if filter.as_ref().is_some_and(|f| !f.contains(&name)) {
                continue;
            }
            let mut probs: Vec<PathBuf> = std::fs::read_dir(&dir)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    // Not a problem: `domain.pddl`, `orig-domain.pddl`, `domain-p01.pddl`.
                    let name = p.file_name().map(|n| n.to_string_lossy()).unwrap_or_default();
                    name.ends_with(".pddl") && !name.contains("domain")
                })
                .collect();
            probs.sort();
            for p in probs.into_iter().filter(|_| sampled()).take(b.first) {
                let pn = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
                let reference = references.get(&(name.clone(), pn.clone())).cloned();
                let domain_file =
                    dir.join(reference.as_ref().map_or("domain.pddl", |r| r.domain_file.as_str()));
                tasks.push(BenchTask {
                    domain: name.clone(),
                    problem: pn,
                    domain_file,
                    problem_file: p,
                    reference,
                });
            }
        }
    }
    Ok(tasks)
}

/// Runs the planner benchmark; exit code 1 when an optimal cost differs from the reference.
pub fn run(b: PlannerBench) -> anyhow::Result<i32> {
    anyhow::ensure!(b.every >= 1, "--every must be at least 1");
    let ff_path: Option<PathBuf> =
        b.ff.clone().map(|p| absolute(&p)).or_else(|| b.ferroplan.then(|| PathBuf::from("ff")));
    let tasks = pick_tasks(&b)?;
    let variants: Vec<(String, SearchConfig)> =
        b.sat.split(',').map(|v| sat_variant(v.trim())).collect::<anyhow::Result<_>>()?;
    anyhow::ensure!(!variants.is_empty(), "--sat names no variant");
    // Per variant: solved, invalid plans, cost ratios to lama-first, wall-time ratios to ff.
    let mut per_variant: Vec<(usize, usize, Vec<f64>, Vec<f64>)> =
        vec![(0, 0, Vec::new(), Vec::new()); variants.len()];
    let want_opt = b.configs == "both" || b.configs == "opt";
    let want_sat = b.configs == "both" || b.configs == "sat";
    let mut table = String::from(
        "domain\tproblem\tref_opt\tour_opt\tour_opt_exp\tour_opt_s\tfd_opt\tfd_opt_exp\tfd_opt_s\tref_lama\tour_sat\tour_sat_s\tfd_lama\tfd_lama_s\tff\tff_wall_s",
    );
    // Then two columns per satisficing variant (the first repeats `our_sat`): its plan cost
    // and its whole-run wall time.
    if want_sat {
        for (name, _) in &variants {
            let _ = write!(table, "\tsat:{name}\tsat:{name}_wall_s");
        }
    }
    table.push('\n');
    let (mut cov_opt, mut cov_fd_opt, mut cov_sat, mut cov_lama, mut cov_ff) = (0, 0, 0, 0, 0);
    let mut cov_union = 0;
    let (mut equal, mut mismatch) = (0, Vec::new());
    let mut ratios_opt = Vec::new();
    let mut ratios_sat = Vec::new();
    for BenchTask {
        domain: dom,
        problem: prob,
        domain_file: dfile,
        problem_file: pfile,
        reference,
    } in &tasks
    {
        eprint!("{dom}/{prob} ...");
        let o = if want_opt {
            ours(dfile, pfile, SearchConfig::optimal(), b.limit)
        } else {
            Run::default()
        };
        let runs: Vec<Run> = if want_sat {
            variants.iter().map(|(_, c)| ours(dfile, pfile, c.clone(), b.limit)).collect()
        } else {
            Vec::new()
        };
        let s = runs.first().cloned().unwrap_or_default();
        let fo = match (&b.fd, want_opt) {
            (Some(fd), true) => fast_downward(&absolute(fd), dfile, pfile, true, b.limit),
            _ => Run::default(),
        };
        let fl = match (&b.fd, want_sat) {
            (Some(fd), true) => fast_downward(&absolute(fd), dfile, pfile, false, b.limit),
            _ => Run::default(),
        };
        let ff = match &ff_path {
            Some(ff) => ferroplan(ff, dfile, pfile, b.limit),
            None => Run::default(),
        };
        for (run, acc) in runs.iter().zip(per_variant.iter_mut()) {
            acc.0 += usize::from(run.solved);
            acc.1 += usize::from(run.invalid);
            if let (true, true, Some(c), Some(l)) = (run.solved, fl.solved, run.cost, fl.cost) {
                acc.2.push(if l == 0 {
                    if c == 0 {
                        1.0
                    } else {
                        f64::INFINITY
                    }
                } else {
                    c as f64 / l as f64
                });
            }
            if run.solved && ff.solved {
                acc.3.push(run.wall_s.max(1e-3) / ff.wall_s.max(1e-3));
            }
        }
        cov_opt += usize::from(o.solved);
        cov_fd_opt += usize::from(fo.solved);
        cov_sat += usize::from(s.solved);
        cov_lama += usize::from(fl.solved);
        cov_ff += usize::from(ff.solved);
        cov_union += usize::from(fl.solved || ff.solved);
        let ref_opt = reference.as_ref().and_then(|r| r.opt_cost);
        if o.solved {
            match ref_opt.or(if fo.solved { fo.cost } else { None }) {
                Some(c) if Some(c) == o.cost => equal += 1,
                Some(c) => mismatch.push(format!("{dom}/{prob}: ours {} vs {c}", cell(o.cost))),
                None => {}
            }
        }
        if o.solved && fo.solved {
            if let (Some(a), Some(f)) = (o.search_s, fo.search_s) {
                ratios_opt.push(a.max(1e-4) / f.max(1e-4));
            }
        }
        if s.solved && fl.solved {
            if let (Some(a), Some(f)) = (s.search_s, fl.search_s) {
                ratios_sat.push(a.max(1e-4) / f.max(1e-4));
            }
        }
        let _ = write!(
            table,
            "{dom}\t{prob}\t{}\t{}\t{}\t{:.3}\t{}\t{}\t{}\t{}\t{}\t{:.3}\t{}\t{}\t{}\t{:.3}",
            cell(ref_opt),
            if o.solved { cell(o.cost) } else { "-".into() },
            cell(o.expanded),
            o.search_s.unwrap_or(f64::NAN),
            if fo.solved { cell(fo.cost) } else { "-".into() },
            cell(fo.expanded),
            fo.search_s.map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into()),
            cell(reference.as_ref().and_then(|r| r.lama_cost)),
            if s.solved { cell(s.cost) } else { "-".into() },
            s.search_s.unwrap_or(f64::NAN),
            if fl.solved { cell(fl.cost) } else { "-".into() },
            fl.search_s.map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into()),
            if ff.solved { cell(ff.cost) } else { "-".into() },
            ff.wall_s,
        );
        for r in &runs {
            let _ = write!(
                table,
                "\t{}\t{:.3}",
                if r.solved { cell(r.cost) } else { "-".into() },
                r.wall_s
            );
        }
        table.push('\n');
        let sat_cells: Vec<String> =
            runs.iter().map(|r| if r.solved { cell(r.cost) } else { "-".into() }).collect();
        eprintln!(
            " opt {} sat {}{}{}",
            if o.solved { cell(o.cost) } else { "-".into() },
            sat_cells.join("/"),
            if ff_path.is_some() {
                format!(" | ff {}", if ff.solved { cell(ff.cost) } else { "-".into() })
            } else {
                String::new()
            },
            if b.fd.is_some() {
                format!(
                    " | fd {} lama {}",
                    if fo.solved { cell(fo.cost) } else { "-".into() },
                    if fl.solved { cell(fl.cost) } else { "-".into() }
                )
            } else {
                String::new()
            }
        );
    }
    let ref_cov =
        tasks.iter().filter(|t| t.reference.as_ref().is_some_and(|r| r.opt_cost.is_some())).count();
    let ref_lama = tasks
        .iter()
        .filter(|t| t.reference.as_ref().is_some_and(|r| r.lama_cost.is_some()))
        .count();
    let mut summary = String::new();
    let _ = writeln!(summary, "problems: {} (limit {} s each)", tasks.len(), b.limit);
    if want_opt {
        let _ = writeln!(summary, "A*+LM-cut coverage: ours {cov_opt}, Fast Downward {cov_fd_opt} (this run), reference {ref_cov}");
        let _ = writeln!(
            summary,
            "optimal costs equal to the reference/FD: {equal}; mismatches: {}",
            mismatch.len()
        );
        for m in &mismatch {
            let _ = writeln!(summary, "  MISMATCH {m}");
        }
        if let Some(m) = median(ratios_opt.clone()) {
            let _ = writeln!(
                summary,
                "median search-time ratio ours/FD (A*+LM-cut, both solved, n={}): {m:.3}",
                ratios_opt.len()
            );
        }
    }
    if want_sat {
        let _ = writeln!(summary, "satisficing coverage: ours GBFS+FF {cov_sat}, lama-first {cov_lama} (this run), reference {ref_lama}");
        if let Some(m) = median(ratios_sat.clone()) {
            let _ = writeln!(
                summary,
                "median search-time ratio ours/lama-first (both solved, n={}): {m:.3}",
                ratios_sat.len()
            );
        }
    }
    if ff_path.is_some() {
        let _ = writeln!(summary, "ferroplan ff coverage: {cov_ff}");
        if b.fd.is_some() && want_sat {
            let _ = writeln!(summary, "lama-first or ff (union) coverage: {cov_union}");
        }
    }
    if want_sat {
        for ((name, _), (solved, invalid, costs, times)) in variants.iter().zip(&per_variant) {
            let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
            let _ = writeln!(
                summary,
                "sat {name}: solved {solved}, invalid plans {invalid}; cost / lama-first (n={}): \
                 median {}, p90 {}, over 1.2x {}; wall time / ff (n={}): median {}",
                costs.len(),
                f(median(costs.clone())),
                f(quantile(costs.clone(), 0.9)),
                costs.iter().filter(|&&r| r > 1.2).count(),
                times.len(),
                f(median(times.clone())),
            );
        }
    }
    if let Some(out) = &b.out {
        std::fs::write(out, &table).with_context(|| format!("writing {}", out.display()))?;
        let _ = writeln!(summary, "table written to {}", out.display());
    } else {
        print!("{table}");
    }
    print!("{summary}");
    Ok(if mismatch.is_empty() { 0 } else { 1 })
}
