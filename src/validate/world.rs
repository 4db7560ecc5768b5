//! The validator's view of a task's universe: objects with their types, predicates, interned
//! ground atoms and states as bitsets over atom ids.

use crate::pddl::{Domain, Problem, TypeHierarchy, TypeSpec, TypedName};
use std::collections::HashMap;

/// An object (problem object or domain constant) by index.
pub(super) type ObjId = u32;

/// A declared predicate.
pub(super) struct PredInfo {
    pub id: u32,
    pub arity: usize,
}

/// Objects, types and predicates of one domain + problem.
pub(super) struct World {
    pub objects: Vec<String>,
    object_ids: HashMap<String, ObjId>,
    /// For each object, the ids of every type it belongs to (its declared types, their
    /// ancestors and `object`), sorted.
    object_types: Vec<Vec<u32>>,
    /// The declared type text of each object, for messages.
    pub object_type_text: Vec<String>,
    type_ids: HashMap<String, u32>,
    /// For each type id, the objects of that type (in declaration order).
    members: Vec<Vec<ObjId>>,
    predicates: HashMap<String, PredInfo>,
    pub pred_names: Vec<String>,
}

/// Renders a type spec as written: `t` or `(either a b)`.
pub(super) fn type_text(spec: &TypeSpec) -> String {
    match spec.0.as_slice() {
        [one] => one.text.clone(),
        [] => "object".to_string(),
        many => {
            let names: Vec<&str> = many.iter().map(|n| n.as_str()).collect();
            format!("(either {})", names.join(" "))
        }
    }
}

impl World {
    /// Builds the universe. Objects declared twice (a constant repeated as an object) are merged,
    /// keeping every type they were given.
    pub fn new(domain: &Domain, problem: &Problem) -> World {
        let mut type_ids: HashMap<String, u32> = HashMap::new();
        let mut type_names: Vec<String> = Vec::new();
        let mut intern_type = |name: &str, ids: &mut HashMap<String, u32>| -> u32 {
            if let Some(&id) = ids.get(name) {
                return id;
            }
            let id = type_names.len() as u32;
            type_names.push(name.to_string());
            ids.insert(name.to_string(), id);
            id
        };
        let object_type = intern_type("object", &mut type_ids);
        for decl in &domain.types {
            intern_type(decl.name.as_str(), &mut type_ids);
            for p in &decl.parent.0 {
                intern_type(p.as_str(), &mut type_ids);
            }
        }
        let hierarchy = TypeHierarchy::new(domain);

        let mut objects = Vec::new();
        let mut object_ids: HashMap<String, ObjId> = HashMap::new();
        let mut declared: Vec<Vec<u32>> = Vec::new();
        let mut object_type_text: Vec<String> = Vec::new();
        let all: Vec<&TypedName> = domain.constants.iter().chain(problem.objects.iter()).collect();
        for tn in all {
            let tys: Vec<u32> =
                tn.ty.0.iter().map(|t| intern_type(t.as_str(), &mut type_ids)).collect();
            let id = match object_ids.get(tn.name.as_str()) {
                Some(&id) => id,
                None => {
                    let id = objects.len() as ObjId;
                    objects.push(tn.name.text.clone());
                    object_ids.insert(tn.name.text.clone(), id);
                    declared.push(Vec::new());
                    object_type_text.push(String::new());
                    id
                }
            };
            let i = id as usize;
            if let Some(d) = declared.get_mut(i) {
                d.extend(tys);
            }
            if let Some(t) = object_type_text.get_mut(i) {
                if t.is_empty() {
                    *t = type_text(&tn.ty);
                }
            }
        }

        let ntypes = type_names.len();
        let mut object_types = Vec::with_capacity(objects.len());
        let mut members: Vec<Vec<ObjId>> = vec![Vec::new(); ntypes];
        for (o, tys) in declared.iter().enumerate() {
            // Every declared type with its ancestors, and `object`.
            let mut v: Vec<u32> = vec![object_type];
            for &t in tys {
                let name = type_names.get(t as usize).map_or("object", |s| s.as_str());
                v.extend(
                    hierarchy.self_and_ancestors(name).iter().filter_map(|a| type_ids.get(*a)),
                );
            }
            v.sort_unstable();
            v.dedup();
            for &t in &v {
                if let Some(m) = members.get_mut(t as usize) {
                    m.push(o as ObjId);
                }
            }
            object_types.push(v);
        }

        let mut predicates = HashMap::new();
        let mut pred_names = Vec::new();
        for p in &domain.predicates {
            if predicates.contains_key(p.name.as_str()) {
                continue;
            }
            let id = pred_names.len() as u32;
            pred_names.push(p.name.text.clone());
            predicates.insert(p.name.text.clone(), PredInfo { id, arity: p.params.len() });
        }

        World {
            objects,
            object_ids,
            object_types,
            object_type_text,
            type_ids,
            members,
            predicates,
            pred_names,
        }
    }

    pub fn object(&self, name: &str) -> Option<ObjId> {
        self.object_ids.get(name).copied()
    }

    pub fn object_name(&self, id: ObjId) -> &str {
        self.objects.get(id as usize).map_or("?", |s| s.as_str())
    }

    pub fn predicate(&self, name: &str) -> Option<&PredInfo> {
        self.predicates.get(name)
    }

    pub fn pred_name(&self, id: u32) -> &str {
        self.pred_names.get(id as usize).map_or("?", |s| s.as_str())
    }

    /// The type ids of a spec, or the first unknown type name.
    pub fn resolve_types(&self, spec: &TypeSpec) -> Result<Vec<u32>, String> {
        if spec.0.is_empty() {
            return Ok(self.type_ids.get("object").copied().into_iter().collect());
        }
        spec.0
            .iter()
            .map(|t| self.type_ids.get(t.as_str()).copied().ok_or_else(|| t.text.clone()))
            .collect()
    }

    /// True iff `obj` belongs to one of `types`.
    pub fn is_of(&self, obj: ObjId, types: &[u32]) -> bool {
        match self.object_types.get(obj as usize) {
            Some(have) => types.iter().any(|t| have.binary_search(t).is_ok()),
            None => false,
        }
    }

    /// Every object of one of `types`, without duplicates, in declaration order.
    pub fn objects_of(&self, types: &[u32]) -> Vec<ObjId> {
        let mut out: Vec<ObjId> = Vec::new();
        for t in types {
            if let Some(m) = self.members.get(*t as usize) {
                out.extend(m.iter().copied());
            }
        }
        if types.len() > 1 {
            out.sort_unstable();
            out.dedup();
        }
        out
    }
}

/// Interned ground atoms. A key is `[predicate, arg1, ..., argn]`.
#[derive(Default)]
pub(super) struct Atoms {
    ids: HashMap<Box<[u32]>, u32>,
    keys: Vec<Box<[u32]>>,
}

impl Atoms {
    pub fn get(&self, key: &[u32]) -> Option<u32> {
        self.ids.get(key).copied()
    }

    pub fn intern(&mut self, key: &[u32]) -> u32 {
        if let Some(&id) = self.ids.get(key) {
            return id;
        }
        let id = self.keys.len() as u32;
        let boxed: Box<[u32]> = key.into();
        self.keys.push(boxed.clone());
        self.ids.insert(boxed, id);
        id
    }

    pub fn key(&self, id: u32) -> &[u32] {
        self.keys.get(id as usize).map_or(&[], |k| k)
    }
}

/// Renders a key `[pred, args...]` as `(pred a b)`.
pub(super) fn render_key(world: &World, key: &[u32]) -> String {
    let mut s = String::from("(");
    if let Some((p, args)) = key.split_first() {
        s.push_str(world.pred_name(*p));
        for a in args {
            s.push(' ');
            s.push_str(world.object_name(*a));
        }
    }
    s.push(')');
    s
}

/// A state: the set of true atoms, as a bitset over atom ids.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(super) struct State {
    bits: Vec<u64>,
}

impl State {
    pub fn contains(&self, id: u32) -> bool {
        let (w, b) = ((id / 64) as usize, id % 64);
        self.bits.get(w).is_some_and(|x| x & (1 << b) != 0)
    }

    pub fn insert(&mut self, id: u32) {
        let (w, b) = ((id / 64) as usize, id % 64);
        if self.bits.len() <= w {
            self.bits.resize(w + 1, 0);
        }
        if let Some(x) = self.bits.get_mut(w) {
            *x |= 1 << b;
        }
    }

    pub fn remove(&mut self, id: u32) {
        let (w, b) = ((id / 64) as usize, id % 64);
        if let Some(x) = self.bits.get_mut(w) {
            *x &= !(1 << b);
        }
    }

    /// The ids of the true atoms, ascending.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        self.bits.iter().enumerate().flat_map(|(w, &x)| {
            (0..64u32).filter(move |b| x & (1 << b) != 0).map(move |b| w as u32 * 64 + b)
        })
    }
}
