//! Operator simplification after instantiation: effects that cannot change a state in which
//! the operator applies are dropped, and DNF copies dominated by another disjunct removed.

use super::Map;
use crate::task::{FactId, Operator};

/// Drops effects that cannot change a state in which the operator is applicable: adds of
/// facts already required (when no effect of the operator deletes them; add-wins has already
/// been applied), deletes of facts whose complement is required, and conditional effects left
/// empty.
pub(super) fn simplify_redundant(o: &mut Operator, complement: &[Option<FactId>]) {
    let deleted_somewhere = |o: &Operator, f: FactId| {
        o.del.binary_search(&f).is_ok()
            || o.cond_effects.iter().any(|c| c.del.binary_search(&f).is_ok())
    };
    let is_false = |pre: &[FactId], extra: &[FactId], f: FactId| {
        complement
            .get(f as usize)
            .copied()
            .flatten()
            .is_some_and(|c| pre.binary_search(&c).is_ok() || extra.binary_search(&c).is_ok())
    };
    let redundant_add: Vec<FactId> = o
        .add
        .iter()
        .copied()
        .filter(|&f| o.pre.binary_search(&f).is_ok() && !deleted_somewhere(o, f))
        .collect();
    o.add.retain(|f| redundant_add.binary_search(f).is_err());
    let pre = o.pre.clone();
    o.del.retain(|&f| !is_false(&pre, &[], f));
    let snapshot = o.clone();
    for ce in &mut o.cond_effects {
        let cond = ce.condition.clone();
        ce.add.retain(|&f| {
            !((pre.binary_search(&f).is_ok() || cond.binary_search(&f).is_ok())
                && !deleted_somewhere(&snapshot, f))
        });
        ce.del.retain(|&f| !is_false(&pre, &cond, f));
    }
    o.cond_effects.retain(|c| !c.add.is_empty() || !c.del.is_empty());
}

/// Among operators with the same name, effects and cost, keeps only those whose precondition
/// is not a strict superset of another's (DNF splitting produces such copies); exact
/// duplicates are kept once.
pub(super) fn remove_dominated(ops: &mut Vec<Operator>) {
    let mut by_name: Map<&str, Vec<usize>> = Map::default();
    for (i, o) in ops.iter().enumerate() {
        by_name.entry(o.name.as_str()).or_default().push(i);
    }
    let mut drop = vec![false; ops.len()];
    for idx in by_name.values().filter(|v| v.len() > 1) {
        for (x, &i) in idx.iter().enumerate() {
            for &j in &idx[x + 1..] {
                if drop[i] || drop[j] {
                    continue;
                }
                let (a, b) = (&ops[i], &ops[j]);
                if a.add != b.add
                    || a.del != b.del
                    || a.cond_effects != b.cond_effects
                    || a.cost != b.cost
                {
                    continue;
                }
                let subset =
                    |p: &[FactId], q: &[FactId]| p.iter().all(|f| q.binary_search(f).is_ok());
                if subset(&a.pre, &b.pre) {
                    drop[j] = true;
                } else if subset(&b.pre, &a.pre) {
                    drop[i] = true;
                }
            }
        }
    }
    let mut i = 0;
    ops.retain(|_| {
        i += 1;
        !drop[i - 1]
    });
}
