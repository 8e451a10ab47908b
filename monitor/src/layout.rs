//! A deterministic layered layout of the constraint graph: requesters above the agents
//! they constrain, as in the paper's Figures 2, 5 and 6.
//!
//! One layout serves every panel of a report (computed on the union of their edges), so
//! an agent sits at the same place before and after a failure or a negotiation and the
//! eye sees only what changed. Layers are longest paths from the roots once the edges
//! that close a cycle are set aside; within a layer, agents are ordered by the mean
//! position of the agents that constrain them, then by name. Only sorted vectors and
//! `BTreeMap`s are used, so the same graph always gives the same picture.

use std::collections::{BTreeMap, BTreeSet};

/// Where one agent is drawn: its layer (0 at the top) and its horizontal position in
/// `[0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct NodePlace {
    pub name: String,
    pub layer: usize,
    pub x: f64,
}

/// The places of every node, in layer order then left to right.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GraphLayout {
    pub nodes: Vec<NodePlace>,
    pub layers: usize,
}

impl GraphLayout {
    pub fn place(&self, name: &str) -> Option<&NodePlace> {
        self.nodes.iter().find(|n| n.name == name)
    }

    /// The most nodes in one layer.
    pub fn widest_layer(&self) -> usize {
        (0..self.layers)
            .map(|l| self.nodes.iter().filter(|n| n.layer == l).count())
            .max()
            .unwrap_or(0)
    }
}

/// Lays out `nodes` (any order, duplicates ignored) and the `(from, to)` edges between
/// them; `first` (the mission) leads its layer when present.
pub fn layout(nodes: &[String], edges: &[(String, String)], first: &str) -> GraphLayout {
    let mut names: BTreeSet<&str> = nodes.iter().map(String::as_str).collect();
    for (a, b) in edges {
        names.insert(a);
        names.insert(b);
    }
    let order = |a: &&str, b: &&str| (*a != first).cmp(&(*b != first)).then(a.cmp(b));
    let mut names: Vec<&str> = names.into_iter().collect();
    names.sort_by(order);

    let mut succ: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges {
        if a != b {
            succ.entry(a.as_str()).or_default().push(b.as_str());
        }
    }
    for targets in succ.values_mut() {
        targets.sort_by(order);
        targets.dedup();
    }
    let forward = acyclic_edges(&names, &succ);
    let layer = longest_path_layers(&names, &forward);
    let layers = layer.values().max().map_or(0, |l| l + 1);

    // Order each layer by the barycentre of its predecessors in the layers above.
    let mut position: BTreeMap<&str, f64> = BTreeMap::new();
    let mut nodes_out = Vec::with_capacity(names.len());
    for l in 0..layers {
        let mut in_layer: Vec<(f64, &str)> = names
            .iter()
            .filter(|n| layer.get(*n) == Some(&l))
            .map(|n| {
                let preds: Vec<f64> = forward
                    .iter()
                    .filter(|(_, b)| b == n)
                    .filter_map(|(a, _)| position.get(a).copied())
                    .collect();
                let key = if preds.is_empty() {
                    f64::INFINITY
                } else {
                    preds.iter().sum::<f64>() / preds.len() as f64
                };
                (key, *n)
            })
            .collect();
        in_layer.sort_by(|(ka, na), (kb, nb)| ka.total_cmp(kb).then_with(|| order(na, nb)));
        let count = in_layer.len() as f64;
        for (i, (_, name)) in in_layer.into_iter().enumerate() {
            let x = (i as f64 + 0.5) / count;
            position.insert(name, x);
            nodes_out.push(NodePlace {
                name: name.to_string(),
                layer: l,
                x,
            });
        }
    }
    GraphLayout {
        nodes: nodes_out,
        layers,
    }
}

/// The edges that remain once a depth-first search from the nodes in order has set
/// aside the ones that close a cycle.
fn acyclic_edges<'a>(
    names: &[&'a str],
    succ: &BTreeMap<&'a str, Vec<&'a str>>,
) -> Vec<(&'a str, &'a str)> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        OnStack,
        Done,
    }
    let mut mark: BTreeMap<&str, Mark> = names.iter().map(|n| (*n, Mark::New)).collect();
    let mut kept = Vec::new();
    for root in names {
        if mark.get(root) != Some(&Mark::New) {
            continue;
        }
        // Iterative DFS: (node, index of the next successor to visit).
        let mut stack: Vec<(&str, usize)> = vec![(root, 0)];
        mark.insert(root, Mark::OnStack);
        while let Some((node, next)) = stack.pop() {
            let targets = succ.get(node).map(Vec::as_slice).unwrap_or(&[]);
            let Some(&target) = targets.get(next) else {
                mark.insert(node, Mark::Done);
                continue;
            };
            stack.push((node, next + 1));
            match mark.get(target).copied().unwrap_or(Mark::Done) {
                Mark::OnStack => {}
                Mark::Done => kept.push((node, target)),
                Mark::New => {
                    kept.push((node, target));
                    mark.insert(target, Mark::OnStack);
                    stack.push((target, 0));
                }
            }
        }
    }
    kept.sort();
    kept
}

/// Each node's layer: the length of the longest path reaching it (edges are acyclic).
fn longest_path_layers<'a>(
    names: &[&'a str],
    edges: &[(&'a str, &'a str)],
) -> BTreeMap<&'a str, usize> {
    let mut layer: BTreeMap<&str, usize> = names.iter().map(|n| (*n, 0)).collect();
    // Bellman-Ford style relaxation: at most |V| rounds on a DAG.
    for _ in 0..names.len() {
        let mut changed = false;
        for (a, b) in edges {
            let candidate = layer.get(a).copied().unwrap_or(0) + 1;
            if layer.get(b).copied().unwrap_or(0) < candidate {
                layer.insert(b, candidate);
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    layer
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edges(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn requesters_sit_above_what_they_constrain() {
        let e = edges(&[
            ("mission", "pos"),
            ("pos", "3DPath"),
            ("pos", "3DMap"),
            ("3DPath", "3DMap"),
            ("3DMap", "stereo"),
        ]);
        let l = layout(&[], &e, "mission");
        let layer = |n: &str| l.place(n).map(|p| p.layer);
        assert_eq!(layer("mission"), Some(0));
        assert_eq!(layer("pos"), Some(1));
        assert_eq!(layer("3DPath"), Some(2));
        // Longest path: below 3DPath, not beside it.
        assert_eq!(layer("3DMap"), Some(3));
        assert_eq!(layer("stereo"), Some(4));
        assert_eq!(l.layers, 5);
    }

    #[test]
    fn cycles_and_isolated_nodes_are_laid_out() {
        let e = edges(&[("a", "b"), ("b", "c"), ("c", "a")]);
        let l = layout(&["lonely".to_string()], &e, "mission");
        assert_eq!(l.nodes.len(), 4);
        let layer = |n: &str| l.place(n).map(|p| p.layer);
        assert_eq!(layer("a"), Some(0));
        assert_eq!(layer("b"), Some(1));
        assert_eq!(layer("c"), Some(2));
        assert_eq!(layer("lonely"), Some(0));
        assert!(l.nodes.iter().all(|n| (0.0..=1.0).contains(&n.x)));
    }

    #[test]
    fn the_layout_ignores_the_order_of_its_input() {
        let e = edges(&[
            ("mission", "pos"),
            ("pos", "2DMap"),
            ("pos", "3DMap"),
            ("2DMap", "laser2D"),
        ]);
        let mut reversed = e.clone();
        reversed.reverse();
        assert_eq!(
            layout(&[], &e, "mission"),
            layout(&[], &reversed, "mission")
        );
        // Children are ordered under their parents: laser2D under 2DMap, left of 3DMap's.
        let l = layout(&[], &e, "mission");
        assert_eq!(l.widest_layer(), 2);
        let x = |n: &str| l.place(n).map(|p| p.x).unwrap_or(-1.0);
        assert!(x("2DMap") < x("3DMap"));
    }
}
