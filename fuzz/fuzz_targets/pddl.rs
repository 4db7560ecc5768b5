//! The PDDL parser and type checker: the input is split at the first NUL byte into a domain
//! and a problem text; both are parsed and, when they parse, type-checked.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let (dom, prob) = text.split_once('\0').unwrap_or((&text, ""));
    let domain = cogent::pddl::parse_domain(dom);
    let problem = cogent::pddl::parse_problem(if prob.is_empty() { dom } else { prob });
    if let Ok(d) = &domain {
        let _ = cogent::pddl::check_domain(d);
        let _ = cogent::pddl::print_domain(d);
        if let Ok(p) = &problem {
            let _ = cogent::pddl::check_problem(d, p);
            let _ = cogent::pddl::print_problem(p);
        }
    }
});
