//! Perception by a vision-language model (PERCEIVE_SCENE): the colour image, downscaled so its
//! longer side is at most [`MAX_IMAGE_SIDE`] pixels, goes to the provider as a PNG with the
//! domain's perceivable predicates, its types and the problem's objects in the text. Every atom
//! of the reply is type-checked against the domain and must use a perceivable predicate;
//! otherwise the reply is retried with the error appended, like every other mode.

use super::problem::check_atoms;
use crate::llm::reply::PerceiveSceneReply;
use crate::llm::{complete_typed_logged, Exchange, ImageInput, LlmError, Mode, Provider};
use crate::pddl::printer::print_typed_list;
use crate::pddl::{Domain, Problem};
use image::imageops::FilterType;

/// Longest image side sent to a model (pixels).
pub const MAX_IMAGE_SIDE: u32 = 512;

/// The image as sent: downscaled to the cap (never up), PNG-encoded.
pub fn capped_png(rgb: &image::RgbImage) -> Result<(Vec<u8>, u32, u32), String> {
    let (w, h) = rgb.dimensions();
    let longest = w.max(h);
    let img = if longest > MAX_IMAGE_SIDE {
        let f = MAX_IMAGE_SIDE as f64 / longest as f64;
        let (nw, nh) =
            (((w as f64 * f).round() as u32).max(1), ((h as f64 * f).round() as u32).max(1));
        image::imageops::resize(rgb, nw, nh, FilterType::Triangle)
    } else {
        rgb.clone()
    };
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).map_err(|e| e.to_string())?;
    Ok((out.into_inner(), img.width(), img.height()))
}

/// Asks `provider` for the facts `rgb` shows, over `predicates` (the scene's perceivable ones).
pub fn perceive_with_model(
    provider: &dyn Provider,
    rgb: &image::RgbImage,
    domain: &Domain,
    problem: &Problem,
    predicates: &[String],
    max_attempts: u32,
) -> Result<(Vec<String>, Vec<Exchange>), LlmError> {
    let other = |what: String| LlmError::Other { provider: "perceive-scene".into(), what };
    let (png, w, h) = capped_png(rgb).map_err(other)?;
    let preds: Vec<String> = domain
        .predicates
        .iter()
        .filter(|p| predicates.iter().any(|q| q.eq_ignore_ascii_case(p.name.as_str())))
        .map(|p| format!("- `({} {})`", p.name.as_str(), print_typed_list(&p.params)))
        .collect();
    let types: Vec<String> =
        domain.types.iter().map(|t| format!("`{}`", t.name.as_str())).collect();
    let mut objects = print_typed_list(&problem.objects);
    if !domain.constants.is_empty() {
        objects = format!("{objects} {}", print_typed_list(&domain.constants));
    }
    let rendered = crate::llm::prompt::render(
        Mode::PerceiveScene,
        &[
            ("predicates", &preds.join("\n")),
            ("types", &types.join(", ")),
            ("objects", &objects),
            ("image_size", &format!("{w}x{h}")),
        ],
    )
    .map_err(|e| other(e.to_string()))?;
    let mut req = rendered.request();
    req.images = vec![ImageInput::png(&png, w, h)];
    let (d, p) = (domain.clone(), problem.clone());
    let allowed: Vec<String> = predicates.iter().map(|s| s.to_lowercase()).collect();
    let check = move |r: &PerceiveSceneReply| -> Result<(), String> {
        let mut errors = Vec::new();
        for f in &r.facts {
            let pred = f
                .trim()
                .trim_start_matches('(')
                .split([' ', ')'])
                .next()
                .unwrap_or("")
                .to_lowercase();
            if !allowed.contains(&pred) {
                errors.push(format!(
                    "{f}: {pred} is not a perceivable predicate (use {})",
                    allowed.join(", ")
                ));
            }
        }
        for (atom, e) in check_atoms(&d, &p, &r.facts) {
            errors.push(format!("{atom}: {e}"));
        }
        if errors.is_empty() {
            Ok(())
        } else {
            Err(errors.join("; "))
        }
    };
    let mut log = Vec::new();
    let reply = complete_typed_logged(provider, &req, max_attempts, check, &mut log)?;
    let mut facts: Vec<String> = reply
        .facts
        .iter()
        .map(|f| {
            format!(
                "({})",
                f.trim()
                    .trim_start_matches('(')
                    .trim_end_matches(')')
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" ")
                    .to_lowercase()
            )
        })
        .collect();
    facts.sort();
    facts.dedup();
    Ok((facts, log))
}
