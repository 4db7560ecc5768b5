//! `cogent perceive DOMAIN PROBLEM [--randomize SEED] [--image OUT.png] [--json] [--scene F]
//! [--camera NAME] [--camera-noise]`: render the scene, read the facts from the pixels, and
//! compare them with the physics truth.
//!
//! Exit codes: 0 the perceived facts equal the truth; 1 they differ; 2 input error.

use crate::cli::exit;
use crate::pddl::load::load_files;
use crate::sim::shoot::capture_for;
use crate::sim::Scene;
use crate::vision::look::{read_shot, ModelReader};
use crate::vision::problem::check_atoms;
use crate::vision::{CameraNoise, Comparison};
use anyhow::{bail, Context};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Render the scene's camera, perceive the facts from the image, and show the difference from
/// the physics truth.
#[derive(Args, Debug)]
pub struct PerceiveArgs {
    /// The domain file (perceived atoms are type-checked against it).
    pub domain: PathBuf,
    /// The problem file (its objects name what the camera may report).
    pub problem: PathBuf,
    /// Perturb the cubes' poses deterministically from this seed first.
    #[arg(long)]
    pub randomize: Option<u64>,
    /// Write the colour image here (PNG; never over an input file).
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Print JSON: `facts`, `truth`, `missing`, `extra` (atoms as strings) and measurements.
    #[arg(long)]
    pub json: bool,
    /// Scene file (TOML); default: the domain's bound kitchen scene, else the bundled cube
    /// tabletop.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Which camera of the scene.
    #[arg(long, default_value = "overview")]
    pub camera: String,
    /// Who reads the image: `offline` (the pixel reader, default), `anthropic` or `openai`
    /// (a vision-language model given the PNG, PERCEIVE_SCENE).
    #[arg(long, default_value = "offline")]
    pub llm: String,
    /// Add camera noise (blur, pixel noise σ 6, depth noise 1.5 mm + 1.5 mm/m²).
    #[arg(long)]
    pub camera_noise: bool,
}

/// Loads a scene file or the bundled cube tabletop.
pub fn load_scene(path: Option<&Path>) -> anyhow::Result<Scene> {
    Ok(match path {
        Some(p) => Scene::from_file(p)?,
        None => Scene::cube_tabletop()?,
    })
}

use crate::vision::look::{readable_predicates, scene_for};

/// Writes `bytes` to `out` through a temporary file in the same folder, refusing to replace
/// any of `inputs`.
pub fn write_atomically(out: &Path, bytes: &[u8], inputs: &[&Path]) -> anyhow::Result<()> {
    if let Ok(o) = out.canonicalize() {
        for i in inputs {
            if i.canonicalize().map(|c| c == o).unwrap_or(false) {
                bail!("refusing to overwrite the input {} with the image", out.display());
            }
        }
    }
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(&dir)
        .with_context(|| format!("cannot write in {}", dir.display()))?;
    tmp.write_all(bytes).with_context(|| format!("cannot write {}", out.display()))?;
    tmp.persist(out).with_context(|| format!("cannot write {}", out.display()))?;
    Ok(())
}

/// Runs `cogent perceive`; returns the exit code.
pub fn run(args: PerceiveArgs) -> anyhow::Result<i32> {
    let (domain, problem) = match load_files(&args.domain, &args.problem) {
        Ok(dp) => dp,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT_ERROR);
        }
    };
    let (scene, binding) = scene_for(&domain, args.scene.as_deref())?;
    if let Err(e) = readable_predicates(&domain, &scene, binding.as_ref()) {
        eprintln!("error: {e}");
        return Ok(exit::INPUT_ERROR);
    }
    let (_world, shot) = capture_for(&scene, binding.as_ref(), args.randomize, &args.camera)?;
    let noise = args.camera_noise.then(|| (CameraNoise::default(), args.randomize.unwrap_or(0)));
    let cancel = crate::search::CancelToken::new();
    let provider = match args.llm.as_str() {
        "offline" => None,
        llm => Some(crate::cli::solve::make_provider(Some(llm), &cancel)?.0),
    };
    let model = provider.as_deref().map(|p| ModelReader { provider: p, attempts: 3 });
    let look = read_shot(&domain, &problem, &scene, binding.as_ref(), &shot, noise, model)?;
    let (seen, read_ms, unknown, assumed) =
        (&look.seen, look.read_ms, &look.unknown, &look.assumed);
    let bad = check_atoms(&domain, &problem, &seen.facts);
    if !bad.is_empty() {
        for (atom, e) in &bad {
            eprintln!("error: perceived {atom} does not fit {}: {e}", args.problem.display());
        }
        return Ok(exit::INPUT_ERROR);
    }
    if let Some(out) = &args.image {
        let mut inputs = vec![args.domain.as_path(), args.problem.as_path()];
        if let Some(s) = &args.scene {
            inputs.push(s.as_path());
        }
        let png = crate::sim::camera::png_bytes(&shot.frame.rgb)?;
        write_atomically(out, &png, &inputs)?;
    }
    let cmp = Comparison::new(&seen.facts, &shot.truth);
    if args.json {
        let v = serde_json::json!({
            "facts": cmp.facts,
            "truth": cmp.truth,
            "missing": cmp.missing,
            "extra": cmp.extra,
            "camera": shot.view.name,
            "width": shot.view.intrinsics.width,
            "height": shot.view.intrinsics.height,
            "randomize": args.randomize,
            "camera_noise": args.camera_noise,
            "image": args.image.as_ref().map(|p| p.display().to_string()),
            "render_ms": shot.render_ms,
            "perceive_ms": read_ms,
            "cubes": seen.cubes,
            "platforms": seen.platforms,
            "hidden": shot.hidden,
            "unknown": unknown,
            "assumed": assumed,
            "fixtures": seen.kitchen.as_ref().map(|k| &k.fixtures),
            "items": seen.kitchen.as_ref().map(|k| &k.items),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "camera {} {}x{}: rendered in {:.1} ms, read in {:.1} ms{}",
            shot.view.name,
            shot.view.intrinsics.width,
            shot.view.intrinsics.height,
            shot.render_ms,
            read_ms,
            if args.camera_noise { " (with camera noise)" } else { "" }
        );
        if let Some(out) = &args.image {
            println!("image: {}", out.display());
        }
        let list = |title: &str, atoms: &[String]| {
            println!("{title} ({}):", atoms.len());
            for a in atoms {
                println!("  {a}");
            }
        };
        list("perceived", &cmp.facts);
        list("physics truth", &cmp.truth);
        list("missing (true, not perceived)", &cmp.missing);
        list("extra (perceived, not true)", &cmp.extra);
        if seen.kitchen.is_some() {
            list("hidden from this camera (true, not scored)", &shot.hidden);
            list("unknown from this image", unknown);
            list("assumed from the problem (not seen)", assumed);
        }
    }
    Ok(if cmp.missing.is_empty() && cmp.extra.is_empty() { exit::OK } else { exit::INVALID })
}
