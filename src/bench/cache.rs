//! `cogent bench cache`: the cache against the solver path, and the seed's amortised analysis.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Args;

use crate::cache::Cache;
use crate::commonsense::Offline;
use crate::hybrid::approve::ApproveAll;
use crate::hybrid::{self, Context, Event, Input, Options};
use crate::llm::{LlmError, LlmRequest, LlmResponse, Provider};
use crate::planner::{self, PlanOptions};
use crate::search::CancelToken;

/// `cogent bench cache` flags.
#[derive(Args, Debug, Clone)]
pub struct CacheBench {
    /// Simulated LLM latency per call, in milliseconds (the seed's T(LLM)).
    #[arg(long, default_value_t = 1000)]
    pub llm_ms: u64,
    /// Passes over the workload.
    #[arg(long, default_value_t = 3)]
    pub passes: usize,
    /// Cache hits to time for the latency figure.
    #[arg(long, default_value_t = 2000)]
    pub hits: usize,
    /// A second cache to measure against the SQLite file in the same run, e.g. a
    /// `postgres://` URL: hit latency, first-solve cost, and hit throughput of `--processes`
    /// concurrent processes against one.
    #[arg(long, value_name = "LOCATION")]
    pub cache: Option<std::path::PathBuf>,
    /// Concurrent processes for the throughput figure.
    #[arg(long, default_value_t = 8)]
    pub processes: usize,
    /// Seconds each throughput run lasts.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Internal: run as one throughput worker (hits for `--seconds`, then print the count).
    #[arg(long, hide = true)]
    pub hit_worker: bool,
}

/// A provider that answers like another one, after a fixed delay per call: the seed's T(LLM).
pub struct Delayed<P: Provider> {
    pub inner: P,
    pub delay: Duration,
}

impl<P: Provider> Provider for Delayed<P> {
    fn name(&self) -> &str {
        "delayed"
    }
    fn model(&self) -> &str {
        self.inner.model()
    }
    fn complete(&self, req: &LlmRequest) -> Result<LlmResponse, LlmError> {
        std::thread::sleep(self.delay);
        self.inner.complete(req)
    }
}

const WORKLOAD: &[(&str, &str)] = &[
    ("beer", "problem.pddl"),
    ("microwave-flawed", "problem.pddl"),
    ("microwave", "problem.pddl"),
    ("glass-of-water", "problem.pddl"),
    ("tidy-table", "problem.pddl"),
    ("cube-black-dot", "problem.pddl"),
];

fn load(dir: &str, problem: &str) -> anyhow::Result<Input> {
    let root = Path::new(super::BUNDLED_DOMAINS).join(dir);
    let (domain, problem) =
        crate::pddl::load_files(&root.join("domain.pddl"), &root.join(problem))?;
    Ok(Input { domain, problem, label: dir.to_string() })
}

fn once(input: &Input, provider: &dyn Provider, cache: &Cache) -> anyhow::Result<hybrid::Outcome> {
    let mut approver = ApproveAll;
    let mut sink = |_: &Event| {};
    let mut ctx = Context {
        provider,
        cache: Some(cache),
        approver: &mut approver,
        events: &mut sink,
        cancel: CancelToken::new(),
        memory: hybrid::Memory::default(),
    };
    Ok(hybrid::get_plan(input, &Options::default(), &mut ctx)?)
}

fn micros(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

pub fn run(b: CacheBench) -> anyhow::Result<i32> {
    if b.hit_worker {
        return hit_worker(&b);
    }
    if let Some(loc) = &b.cache {
        return fleet(&b, loc);
    }
    let dir = tempfile::tempdir()?;
    // 1. Cache-hit latency against the solver path, on the beer task.
    let beer = load("beer", "problem.pddl")?;
    let cache = Cache::open(dir.path().join("latency.db"))?;
    once(&beer, &Offline::new(), &cache)?;
    let mut hits = Vec::with_capacity(b.hits);
    for _ in 0..b.hits {
        let t = Instant::now();
        let out = once(&beer, &Offline::new(), &cache)?;
        hits.push(t.elapsed());
        anyhow::ensure!(out.cache_hit && out.llm_calls == 0, "expected a cache hit");
    }
    hits.sort();
    let mut solves = Vec::new();
    for _ in 0..50 {
        let t = Instant::now();
        planner::plan(
            &beer.domain,
            &beer.problem,
            &PlanOptions::default(),
            &CancelToken::new(),
            &mut |_| {},
        )?;
        solves.push(t.elapsed());
    }
    solves.sort();
    let mut first = Vec::new();
    for _ in 0..5 {
        let c = Cache::open_in_memory()?;
        let t = Instant::now();
        once(&beer, &Offline::new(), &c)?;
        first.push(t.elapsed());
    }
    first.sort();
    let hit_med = hits[hits.len() / 2];
    let hit_p99 = hits[hits.len() * 99 / 100];
    let solve_med = solves[solves.len() / 2];
    let first_med = first[first.len() / 2];
    println!("cache hit (branch 1, in-process, file cache, re-validated): median {:.0} µs, p99 {:.0} µs over {} hits", micros(hit_med), micros(hit_p99), b.hits);
    println!(
        "solver path (classical planner only): median {:.0} µs; ratio hit/solve = {:.3}",
        micros(solve_med),
        hit_med.as_secs_f64() / solve_med.as_secs_f64()
    );
    println!("first pass with the offline reviewer (solve + review + fixed plan): median {:.0} µs; ratio hit/first = {:.4}", micros(first_med), hit_med.as_secs_f64() / first_med.as_secs_f64());
    // 2. The amortised analysis with a slow LLM.
    let provider = Delayed { inner: Offline::new(), delay: Duration::from_millis(b.llm_ms) };
    let cache = Cache::open(dir.path().join("amortised.db"))?;
    let inputs: Vec<Input> = WORKLOAD.iter().map(|(d, p)| load(d, p)).collect::<Result<_, _>>()?;
    println!(
        "\nworkload: {} bundled tasks, LLM latency {} ms per call, {} passes",
        inputs.len(),
        b.llm_ms,
        b.passes
    );
    println!("pass\twall_s\tllm_calls\tbranches");
    let mut first_wall = None;
    for pass in 1..=b.passes {
        let t = Instant::now();
        let mut calls = 0;
        let mut branches = Vec::new();
        for i in &inputs {
            let o = once(i, &provider, &cache)?;
            calls += o.llm_calls;
            branches.push(o.branch.to_string());
        }
        let wall = t.elapsed().as_secs_f64();
        if pass == 1 {
            first_wall = Some(wall);
        }
        println!("{pass}\t{wall:.3}\t{calls}\t{}", branches.join(","));
        if pass > 1 {
            if let Some(f) = first_wall {
                println!(
                    "  pass {pass} / pass 1 wall ratio: {:.4}; LLM calls per problem: {:.2}",
                    wall / f,
                    calls as f64 / inputs.len() as f64
                );
            }
        } else {
            println!("  LLM calls per problem: {:.2}", calls as f64 / inputs.len() as f64);
        }
    }
    Ok(0)
}

fn percentile(sorted: &[Duration], p: usize) -> Duration {
    sorted[(sorted.len() * p / 100).min(sorted.len() - 1)]
}

/// Median and p99 of `n` timed calls of `f`.
fn timed(
    n: usize,
    mut f: impl FnMut() -> anyhow::Result<()>,
) -> anyhow::Result<(Duration, Duration)> {
    let mut t = Vec::with_capacity(n);
    for _ in 0..n {
        let start = Instant::now();
        f()?;
        t.push(start.elapsed());
    }
    t.sort();
    Ok((percentile(&t, 50), percentile(&t, 99)))
}

/// One throughput worker: full branch-1 hits (lookup + re-validation) for `--seconds`.
fn hit_worker(b: &CacheBench) -> anyhow::Result<i32> {
    let loc = b.cache.as_ref().context("--hit-worker needs --cache")?;
    let cache = Cache::open(loc)?;
    let beer = load("beer", "problem.pddl")?;
    let provider = Offline::new();
    let until = Instant::now() + Duration::from_secs_f64(b.seconds);
    let mut n = 0u64;
    while Instant::now() < until {
        let out = once(&beer, &provider, &cache)?;
        anyhow::ensure!(out.cache_hit, "expected a cache hit");
        n += 1;
    }
    println!("hits {n}");
    Ok(0)
}

/// Hits per second of `procs` worker processes running at once.
fn throughput(b: &CacheBench, loc: &std::ffi::OsStr, procs: usize) -> anyhow::Result<f64> {
    let exe = std::env::current_exe()?;
    let children: Vec<_> = (0..procs)
        .map(|_| {
            std::process::Command::new(&exe)
                .args([
                    "bench",
                    "cache",
                    "--hit-worker",
                    "--seconds",
                    &b.seconds.to_string(),
                    "--cache",
                ])
                .arg(loc)
                .stdout(std::process::Stdio::piped())
                .spawn()
        })
        .collect::<Result<_, _>>()?;
    let mut total = 0u64;
    for c in children {
        let out = c.wait_with_output()?;
        anyhow::ensure!(out.status.success(), "a throughput worker failed");
        let text = String::from_utf8_lossy(&out.stdout);
        let n: u64 = text
            .lines()
            .find_map(|l| l.strip_prefix("hits "))
            .and_then(|n| n.trim().parse().ok())
            .context("a worker printed no count")?;
        total += n;
    }
    Ok(total as f64 / b.seconds)
}

/// `bench cache --cache LOCATION`: LOCATION against an SQLite file in the same run.
fn fleet(b: &CacheBench, loc: &std::path::Path) -> anyhow::Result<i32> {
    let dir = tempfile::tempdir()?;
    let sqlite = dir.path().join("bench.sqlite");
    let beer = load("beer", "problem.pddl")?;
    let provider = Offline::new();
    let shown = crate::cache::Location::parse(loc.as_os_str())?.to_string();
    println!(
        "cache bench: {shown} against {} (same run, beer task, offline provider)",
        sqlite.display()
    );
    println!("{:<44}{:>12}{:>12}{:>10}", "", "sqlite", "other", "ratio");
    let mut rows: Vec<(String, f64, f64)> = Vec::new();
    let mut caches = Vec::new();
    for l in [sqlite.as_os_str(), loc.as_os_str()] {
        let c = Cache::open(l)?;
        // A clean key for the first-solve figure: this task's rows go first.
        let sig = crate::hybrid::signature::problem_signature(&beer.problem);
        c.delete(&sig)?;
        let t = Instant::now();
        let out = once(&beer, &provider, &c)?;
        anyhow::ensure!(out.cached, "the first solve was not cached: {:?}", out.warnings);
        caches.push((c, t.elapsed()));
    }
    rows.push((
        "first solve (miss, review, write) ms".into(),
        caches[0].1.as_secs_f64() * 1e3,
        caches[1].1.as_secs_f64() * 1e3,
    ));
    let sig = crate::hybrid::signature::problem_signature(&beer.problem);
    let fp = crate::hybrid::signature::domain_fingerprint(&beer.domain);
    let mut lookups = Vec::new();
    let mut hits = Vec::new();
    for (c, _) in &caches {
        lookups.push(timed(b.hits, || {
            anyhow::ensure!(c.get_plan(&sig, &fp)?.is_some(), "no row");
            Ok(())
        })?);
        hits.push(timed(b.hits, || {
            anyhow::ensure!(once(&beer, &provider, c)?.cache_hit, "expected a hit");
            Ok(())
        })?);
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    rows.push(("store lookup median ms".into(), ms(lookups[0].0), ms(lookups[1].0)));
    rows.push(("store lookup p99 ms".into(), ms(lookups[0].1), ms(lookups[1].1)));
    rows.push(("hit (lookup + re-validation) median ms".into(), ms(hits[0].0), ms(hits[1].0)));
    rows.push(("hit (lookup + re-validation) p99 ms".into(), ms(hits[0].1), ms(hits[1].1)));
    drop(caches);
    let one = [throughput(b, sqlite.as_os_str(), 1)?, throughput(b, loc.as_os_str(), 1)?];
    let many = [
        throughput(b, sqlite.as_os_str(), b.processes)?,
        throughput(b, loc.as_os_str(), b.processes)?,
    ];
    rows.push(("hits/s, 1 process".into(), one[0], one[1]));
    rows.push((format!("hits/s, {} processes", b.processes), many[0], many[1]));
    for (name, a, o) in &rows {
        println!("{name:<44}{a:>12.3}{o:>12.3}{:>10.2}", o / a);
    }
    println!(
        "scaling {} processes / 1: sqlite {:.2}x, other {:.2}x (on {} CPU cores)",
        b.processes,
        many[0] / one[0],
        many[1] / one[1],
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!("({} timed calls each; ratio = other / sqlite)", b.hits);
    Ok(0)
}
