//! `cogent bench cache`: the cache against the solver path, and the seed's amortised analysis.

use std::path::Path;
use std::time::{Duration, Instant};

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
