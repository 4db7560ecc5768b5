//! `bench perception`: randomised scenes rendered and read by the pixel reader, scored against
//! the physics truth for the camera. Precision and recall per predicate and overall, with and
//! without camera noise, and the render and read times per frame.
//!
//! The peer on the same work is the physics-state reader (`sim::perception`), which is the
//! truth itself (precision and recall 1 by definition); the figures here are the pixel
//! reader's ratios to it.

use super::parse_seeds;
use crate::sim::perception::predicate_of;
use crate::sim::shoot::{capture, capture_bound};
use crate::sim::{Binding, Scene};
use crate::vision::{read_frame_with_odometry, CameraNoise, Comparison, SceneModel};
use clap::Args;
use serde::Serialize;
use std::collections::BTreeMap;

/// What to run.
#[derive(Clone, Debug)]
pub struct PerceptionBench {
    pub scene: Scene,
    pub camera: String,
    /// Seeds `first..=last`.
    pub first: u64,
    pub last: u64,
    pub noise: Option<CameraNoise>,
    /// A kitchen is read through a domain's binding (its rules and thresholds).
    pub binding: Option<Binding>,
}

/// Counts of one predicate (or all).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Score {
    pub true_positives: usize,
    pub false_positives: usize,
    pub false_negatives: usize,
    pub precision: f64,
    pub recall: f64,
}

impl Score {
    fn finish(&mut self) {
        let (tp, fp, fneg) =
            (self.true_positives as f64, self.false_positives as f64, self.false_negatives as f64);
        self.precision = if tp + fp > 0.0 { tp / (tp + fp) } else { 1.0 };
        self.recall = if tp + fneg > 0.0 { tp / (tp + fneg) } else { 1.0 };
    }
}

/// One seed's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct SeedResult {
    pub seed: u64,
    pub missing: Vec<String>,
    pub extra: Vec<String>,
    pub render_ms: f64,
    pub perceive_ms: f64,
}

/// The whole run.
#[derive(Clone, Debug, Serialize)]
pub struct PerceptionResult {
    pub scene: String,
    pub camera: String,
    pub seeds: String,
    pub camera_noise: bool,
    /// The bound domain a kitchen is read for, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub domain: Option<String>,
    pub precision: f64,
    pub recall: f64,
    pub by_predicate: BTreeMap<String, Score>,
    pub overall: Score,
    /// Mean and worst time per frame (ms).
    pub render_ms_mean: f64,
    pub render_ms_max: f64,
    pub perceive_ms_mean: f64,
    /// True facts the camera could not see (hidden parts, rules no image shows), not scored.
    pub hidden: usize,
    /// Seeds with any difference.
    pub failures: Vec<SeedResult>,
}

/// Runs the benchmark.
pub fn run(b: &PerceptionBench) -> anyhow::Result<PerceptionResult> {
    let model = match &b.binding {
        Some(bd) => SceneModel::for_binding(&b.scene, bd)?,
        None => SceneModel::from_scene(&b.scene)?,
    };
    let mut hidden = 0usize;
    let mut by: BTreeMap<String, Score> = BTreeMap::new();
    let mut overall = Score::default();
    let mut failures = Vec::new();
    let (mut rsum, mut rmax, mut psum, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for seed in b.first..=b.last {
        let (_world, shot) = match &b.binding {
            Some(bd) => capture_bound(bd, &b.scene, Some(seed), &b.camera)?,
            None => capture(&b.scene, Some(seed), &b.camera)?,
        };
        let (seen, read_ms) = read_frame_with_odometry(
            &shot.frame,
            &shot.view,
            &model,
            b.noise.map(|x| (x, seed)),
            shot.odometry,
        )?;
        hidden += shot.hidden.len();
        let cmp = Comparison::new(&seen.facts, &shot.truth);
        for a in &shot.truth {
            let s = by.entry(predicate_of(a).to_string()).or_default();
            if cmp.missing.contains(a) {
                s.false_negatives += 1;
                overall.false_negatives += 1;
            } else {
                s.true_positives += 1;
                overall.true_positives += 1;
            }
        }
        for a in &cmp.extra {
            by.entry(predicate_of(a).to_string()).or_default().false_positives += 1;
            overall.false_positives += 1;
        }
        rsum += shot.render_ms;
        rmax = rmax.max(shot.render_ms);
        psum += read_ms;
        n += 1;
        if !cmp.missing.is_empty() || !cmp.extra.is_empty() {
            failures.push(SeedResult {
                seed,
                missing: cmp.missing,
                extra: cmp.extra,
                render_ms: shot.render_ms,
                perceive_ms: read_ms,
            });
        }
    }
    for s in by.values_mut() {
        s.finish();
    }
    overall.finish();
    let n = n.max(1) as f64;
    Ok(PerceptionResult {
        scene: b.scene.name.clone(),
        camera: b.camera.clone(),
        seeds: format!("{}..{}", b.first, b.last),
        camera_noise: b.noise.is_some(),
        domain: b.binding.as_ref().map(|x| x.domain.clone()),
        precision: overall.precision,
        recall: overall.recall,
        by_predicate: by,
        overall,
        render_ms_mean: rsum / n,
        render_ms_max: rmax,
        perceive_ms_mean: psum / n,
        hidden,
        failures,
    })
}

/// Runs the benchmark over `seeds` (`A..B`, both included) and prints it (table or JSON).
pub fn run_and_print(
    scene: Option<&std::path::Path>,
    domain: Option<&str>,
    camera: &str,
    seeds: &str,
    camera_noise: bool,
    json: bool,
) -> anyhow::Result<i32> {
    let (first, last) = parse_seeds(seeds)?;
    let binding = match domain {
        Some(d) => Some(Binding::for_domain(d)?.ok_or_else(|| {
            anyhow::anyhow!(
                "--domain {d}: no scene binding (bound: {})",
                Binding::domains().map(|v| v.join(", ")).unwrap_or_default()
            )
        })?),
        None => None,
    };
    let scene = match (scene, &binding) {
        (Some(p), _) => Scene::from_file(p)?,
        (None, Some(b)) => b.scene()?,
        (None, None) => Scene::cube_tabletop()?,
    };
    let binding = binding.filter(|_| scene.kitchen.is_some());
    let b = PerceptionBench {
        scene,
        camera: camera.to_string(),
        first,
        last,
        noise: camera_noise.then(CameraNoise::default),
        binding,
    };
    let r = run(&b)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "bench perception: scene {}{} camera {} seeds {} ({}), {} camera noise",
            r.scene,
            r.domain.as_ref().map(|d| format!(" (read for {d})")).unwrap_or_default(),
            r.camera,
            r.seeds,
            last - first + 1,
            if r.camera_noise { "with" } else { "without" }
        );
        println!(
            "{:<16} {:>5} {:>5} {:>5} {:>9} {:>7}",
            "predicate", "tp", "fp", "fn", "precision", "recall"
        );
        for (p, s) in r.by_predicate.iter().chain([(&"overall".to_string(), &r.overall)]) {
            println!(
                "{:<16} {:>5} {:>5} {:>5} {:>9.4} {:>7.4}",
                p, s.true_positives, s.false_positives, s.false_negatives, s.precision, s.recall
            );
        }
        println!(
            "render {:.1} ms mean, {:.1} ms worst; read {:.1} ms mean (physics truth: precision = recall = 1 by definition)",
            r.render_ms_mean, r.render_ms_max, r.perceive_ms_mean
        );
        if r.domain.is_some() {
            println!("{} true facts hidden from the camera (not scored)", r.hidden);
        }
        for f in &r.failures {
            println!("  seed {}: missing {:?} extra {:?}", f.seed, f.missing, f.extra);
        }
    }
    Ok(0)
}

/// `cogent bench perception --seeds A..B [--camera-noise] [--json] [--scene F] [--camera NAME]`.
#[derive(Args, Debug, Clone)]
pub struct PerceptionArgs {
    /// Seeds, both ends included: `100..149` is 50 scenes.
    #[arg(long, default_value = "1000..1049")]
    pub seeds: String,
    /// Add camera noise (blur, pixel and depth noise).
    #[arg(long)]
    pub camera_noise: bool,
    /// Print JSON (`precision`, `recall`, `by_predicate`, timings, failures).
    #[arg(long)]
    pub json: bool,
    /// Scene file (TOML); default: the bundled cube tabletop, or the `--domain`'s scene.
    #[arg(long)]
    pub scene: Option<std::path::PathBuf>,
    /// Read a kitchen through this domain's scene binding (e.g. `beer`), on scenes
    /// rearranged from each seed (doors, items, the base's station).
    #[arg(long)]
    pub domain: Option<String>,
    /// Which camera of the scene.
    #[arg(long, default_value = "overview")]
    pub camera: String,
}

/// Runs `cogent bench perception` from its arguments.
pub fn run_args(a: PerceptionArgs) -> anyhow::Result<i32> {
    run_and_print(
        a.scene.as_deref(),
        a.domain.as_deref(),
        &a.camera,
        &a.seeds,
        a.camera_noise,
        a.json,
    )
}
