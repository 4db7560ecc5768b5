//! The fix JSON reader and the applier, on the bundled flawed microwave and beer tasks.
#![no_main]
use std::sync::OnceLock;

use cogent::pddl::patch::FixSet;
use cogent::pddl::{Domain, Problem};
use libfuzzer_sys::fuzz_target;

fn tasks() -> &'static Vec<(Domain, Problem)> {
    static T: OnceLock<Vec<(Domain, Problem)>> = OnceLock::new();
    T.get_or_init(|| {
        ["microwave-flawed", "beer"]
            .iter()
            .filter_map(|d| {
                let root =
                    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../domains").join(d);
                cogent::pddl::load_files(&root.join("domain.pddl"), &root.join("problem.pddl")).ok()
            })
            .collect()
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(fixes) = serde_json::from_str::<FixSet>(text) else { return };
    for f in &fixes.fixes {
        let _ = f.summary();
    }
    for (d, p) in tasks() {
        if let Ok((d2, p2)) = cogent::pddl::patch::apply(d, p, &fixes) {
            let _ = cogent::pddl::patch::diff((d, p), (&d2, &p2));
        }
    }
});
