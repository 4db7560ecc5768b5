//! `cogent perceive DOMAIN PROBLEM [--randomize SEED] [--image OUT.png] [--json] [--scene F]
//! [--camera NAME] [--camera-noise]`: render the scene, read the facts from the pixels, and
//! compare them with the physics truth.
//!
//! Exit codes: 0 the perceived facts equal the truth; 1 they differ; 2 input error.

use crate::cli::exit;
use crate::pddl::load::load_files;
use crate::sim::shoot::{capture, capture_bound};
use crate::sim::{Binding, Scene};
use crate::vision::problem::{assumed_facts, check_atoms};
use crate::vision::{read_frame_with_odometry, CameraNoise, Comparison, SceneModel};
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

/// The scene `perceive` reads for `domain`: `--scene`, else the domain's bound kitchen scene,
/// else the cube tabletop; with the binding a kitchen is read through.
pub fn scene_for(
    domain: &crate::pddl::Domain,
    path: Option<&Path>,
) -> anyhow::Result<(Scene, Option<Binding>)> {
    let binding = Binding::for_domain(domain.name.as_str())?;
    let scene = match (path, &binding) {
        (Some(p), _) => Scene::from_file(p)?,
        (None, Some(b)) if b.scene()?.kitchen.is_some() => b.scene()?,
        (None, _) => Scene::cube_tabletop()?,
    };
    // A binding reads only the kitchen it is for.
    let binding = binding
        .filter(|b| scene.kitchen.is_some() && b.scene.trim_end_matches(".toml") == scene.name);
    Ok((scene, binding))
}

/// The predicates an image of `scene` can give (through `binding` in a kitchen).
pub fn scene_predicates(scene: &Scene, binding: Option<&Binding>) -> Vec<String> {
    match binding {
        Some(b) if scene.kitchen.is_some() => {
            b.facts.iter().filter(|f| f.rule.from_pixels()).map(|f| f.predicate.clone()).collect()
        }
        _ => scene.perception.predicates().into_iter().map(|s| s.to_string()).collect(),
    }
}

/// The scene's perceivable predicates that `domain` has; an error when there is none (the
/// camera would read nothing the domain can use, so a "perceived" state would be made up).
pub fn readable_predicates(
    domain: &crate::pddl::Domain,
    scene: &Scene,
    binding: Option<&Binding>,
) -> anyhow::Result<Vec<String>> {
    let seen = scene_predicates(scene, binding);
    let out: Vec<String> = domain
        .predicates
        .iter()
        .map(|p| p.name.as_str().to_lowercase())
        .filter(|p| seen.iter().any(|s| s.eq_ignore_ascii_case(p)))
        .collect();
    if out.is_empty() {
        bail!(
            "scene {}: its cameras read {} and domain {} has none of them, so nothing can be \
             perceived for it (the pixel reader reads cubes and platforms, and a kitchen through \
             the scene binding of the domain it is read for)",
            scene.name,
            if seen.is_empty() { "no predicate".to_string() } else { seen.join(", ") },
            domain.name
        );
    }
    Ok(out)
}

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
    let (model, shot) = match &binding {
        Some(b) => (
            SceneModel::for_binding(&scene, b)?,
            capture_bound(b, &scene, args.randomize, &args.camera)?.1,
        ),
        None => (SceneModel::from_scene(&scene)?, capture(&scene, args.randomize, &args.camera)?.1),
    };
    let noise = args.camera_noise.then(|| (CameraNoise::default(), args.randomize.unwrap_or(0)));
    let (mut seen, mut read_ms) =
        read_frame_with_odometry(&shot.frame, &shot.view, &model, noise, shot.odometry)?;
    if args.llm != "offline" {
        let cancel = crate::search::CancelToken::new();
        let (provider, _) = crate::cli::solve::make_provider(Some(&args.llm), &cancel)?;
        let predicates = scene_predicates(&scene, binding.as_ref());
        let t0 = std::time::Instant::now();
        let (facts, _) = crate::vision::vlm::perceive_with_model(
            provider.as_ref(),
            &shot.frame.rgb,
            &domain,
            &problem,
            &predicates,
            3,
        )?;
        read_ms = t0.elapsed().as_secs_f64() * 1e3;
        seen.facts = facts;
    }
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
    // What the image cannot tell, and the problem's facts kept for it (the prior, not seen).
    let unknown: Vec<String> = seen
        .kitchen
        .iter()
        .flat_map(|k| &k.unknown)
        .map(|u| match &u.object {
            Some(o) => format!("({} {o} ...): {}", u.predicate, u.why),
            None => format!("({} ...): {}", u.predicate, u.why),
        })
        .collect();
    let replaced = scene_predicates(&scene, binding.as_ref());
    let assumed = assumed_facts(&problem, &replaced, |a| seen.knows(a));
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
            list("unknown from this image", &unknown);
            list("assumed from the problem (not seen)", &assumed);
        }
    }
    Ok(if cmp.missing.is_empty() && cmp.extra.is_empty() { exit::OK } else { exit::INVALID })
}
