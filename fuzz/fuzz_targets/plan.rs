//! The plan-file reader, then the validator against the bundled beer and microwave tasks.
#![no_main]
use std::sync::OnceLock;

use cogent::pddl::{Domain, Problem};
use libfuzzer_sys::fuzz_target;

fn tasks() -> &'static Vec<(Domain, Problem)> {
    static T: OnceLock<Vec<(Domain, Problem)>> = OnceLock::new();
    T.get_or_init(|| {
        ["beer", "microwave"]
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
    let text = String::from_utf8_lossy(data);
    if let Ok(steps) = cogent::validate::parse_plan(&text) {
        for (d, p) in tasks() {
            let _ = cogent::validate::validate(d, p, &steps);
        }
    }
});
