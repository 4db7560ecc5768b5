//! The type hierarchy of a domain, shared by the checker and by later stages (grounding and
//! validation need "which objects have type T", subtypes included).

use super::ast::{Domain, Name, Problem, TypeSpec, TypedName};
use std::collections::{HashMap, HashSet};

/// Every declared type with all its strict ancestors. `object` is the implicit root; a type
/// declared twice has both parents (multiple inheritance, as in the IPC's storage domain).
#[derive(Clone, Debug, Default)]
pub struct TypeHierarchy {
    ancestors: HashMap<String, HashSet<String>>,
}

impl TypeHierarchy {
    /// Builds the hierarchy of `domain.types`. Cycles are tolerated here (the checker reports
    /// them): a type on a cycle is its own ancestor.
    pub fn new(domain: &Domain) -> Self {
        let mut parents: HashMap<&str, Vec<&str>> = HashMap::new();
        for t in &domain.types {
            parents
                .entry(t.name.as_str())
                .or_default()
                .extend(t.parent.0.iter().map(|p| p.as_str()));
        }
        let mut ancestors = HashMap::with_capacity(parents.len());
        for &t in parents.keys() {
            let mut seen: HashSet<String> = HashSet::new();
            let mut stack: Vec<&str> = parents.get(t).cloned().unwrap_or_default();
            while let Some(p) = stack.pop() {
                if seen.insert(p.to_string()) {
                    if let Some(pp) = parents.get(p) {
                        stack.extend(pp.iter().copied());
                    }
                }
            }
            ancestors.insert(t.to_string(), seen);
        }
        TypeHierarchy { ancestors }
    }

    /// `t` followed by its strict ancestors in name order (`object` is implicit and not listed;
    /// a type on a cycle is listed once).
    pub fn self_and_ancestors<'a>(&'a self, t: &'a str) -> Vec<&'a str> {
        let mut out = vec![t];
        if let Some(a) = self.ancestors.get(t) {
            let mut rest: Vec<&str> = a.iter().map(|s| s.as_str()).filter(|&s| s != t).collect();
            rest.sort_unstable();
            out.extend(rest);
        }
        out
    }

    /// Whether `t` is `object` or a declared type.
    pub fn is_defined(&self, t: &str) -> bool {
        t == "object" || self.ancestors.contains_key(t)
    }

    /// Whether `a` is `b` or one of its descendants (everything is an `object`).
    pub fn is_subtype(&self, a: &str, b: &str) -> bool {
        a == b || b == "object" || self.ancestors.get(a).is_some_and(|s| s.contains(b))
    }

    /// Whether `t` is its own strict ancestor (a cyclic declaration).
    pub fn is_cyclic(&self, t: &str) -> bool {
        self.ancestors.get(t).is_some_and(|s| s.contains(t))
    }

    /// Whether a value of type `arg` always fits `param`: every member of `arg` is a subtype
    /// of some member of `param` (`either` = union).
    pub fn fits(&self, arg: &TypeSpec, param: &TypeSpec) -> bool {
        arg.0.iter().all(|a| param.0.iter().any(|p| self.is_subtype(a.as_str(), p.as_str())))
    }

    /// Whether a value of type `arg` may fit `param`: some member of one is a sub- or
    /// supertype of some member of the other.
    pub fn may_fit(&self, arg: &TypeSpec, param: &TypeSpec) -> bool {
        arg.0.iter().any(|a| {
            param.0.iter().any(|p| {
                self.is_subtype(a.as_str(), p.as_str()) || self.is_subtype(p.as_str(), a.as_str())
            })
        })
    }

    /// The objects of `problem` and constants of `domain` whose type fits `ty`, constants first,
    /// each name once, in declaration order.
    pub fn objects_of<'a>(
        &self,
        ty: &TypeSpec,
        domain: &'a Domain,
        problem: &'a Problem,
    ) -> Vec<&'a Name> {
        let mut seen: HashSet<&str> = HashSet::new();
        let all = domain.constants.iter().chain(problem.objects.iter());
        all.filter(|o: &&'a TypedName| self.fits(&o.ty, ty))
            .filter(|o| seen.insert(o.name.as_str()))
            .map(|o| &o.name)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pddl::{parse_domain, parse_problem};

    #[test]
    fn subtypes_either_and_multiple_parents() {
        let d = parse_domain(
            "(define (domain d) (:requirements :typing)
               (:types place area - object storearea - area area crate - surface)
               (:constants home - place))",
        )
        .unwrap();
        let p = parse_problem(
            "(define (problem p) (:domain d) (:objects s1 - storearea c1 - crate x - object) (:init) (:goal (and)))",
        )
        .unwrap();
        let h = TypeHierarchy::new(&d);
        assert!(h.is_subtype("storearea", "surface"), "via area's second parent");
        assert!(!h.is_subtype("crate", "area"));
        assert_eq!(h.self_and_ancestors("storearea"), ["storearea", "area", "object", "surface"]);
        assert_eq!(h.self_and_ancestors("surface"), ["surface"], "declared only as a parent");
        let surface = TypeSpec::single(Name::synthetic("surface"));
        let names: Vec<_> = h.objects_of(&surface, &d, &p).iter().map(|n| n.as_str()).collect();
        assert_eq!(names, ["s1", "c1"]);
        let either = TypeSpec(vec![Name::synthetic("place"), Name::synthetic("crate")]);
        let names: Vec<_> = h.objects_of(&either, &d, &p).iter().map(|n| n.as_str()).collect();
        assert_eq!(names, ["home", "c1"]);
        let all: Vec<_> =
            h.objects_of(&TypeSpec::object(), &d, &p).iter().map(|n| n.as_str()).collect();
        assert_eq!(all, ["home", "s1", "c1", "x"]);
    }
}
