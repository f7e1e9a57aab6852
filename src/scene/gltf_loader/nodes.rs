//! The node hierarchy of the default scene: its roots, the check that it is a tree, and the
//! depth-first walk that hands each node and its world transform to the per-concept collectors.

use anyhow::{bail, Result};
use glam::DMat4;

/// The default scene's root nodes (or the first scene's; with no scene, every node that is nobody's
/// child), checked to form a forest.
pub(super) fn scene_roots<'a>(name: &str, doc: &'a gltf::Document) -> Result<Vec<gltf::Node<'a>>> {
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            // No scene: every node that is nobody's child is a root.
            let mut is_child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            doc.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    // The glTF node hierarchy is a forest: no node has two parents and roots have none. Checked here, a
    // traversal visits every node at most once, so a file cannot instance a subtree exponentially
    // often (a DAG) or loop (a cycle).
    let mut parents = vec![0usize; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            parents[c.index()] += 1;
        }
    }
    if let Some((i, &p)) = parents.iter().enumerate().find(|&(_, &p)| p > 1) {
        bail!("{name}: node {i} is listed as a child {p} times; glTF nodes have at most one parent (the hierarchy must be a tree)");
    }
    let mut is_root = vec![false; doc.nodes().len()];
    for r in &roots {
        if parents[r.index()] > 0 || std::mem::replace(&mut is_root[r.index()], true) {
            bail!("{name}: node {} is a root of the scene twice or also another node's child; the hierarchy must be a tree", r.index());
        }
    }
    Ok(roots)
}

/// Visit every node below `roots` depth-first (children in their listed order) with its world
/// transform, checked finite.
pub(super) fn walk(
    name: &str,
    roots: Vec<gltf::Node>,
    mut visit: impl FnMut(&gltf::Node, &DMat4) -> Result<()>,
) -> Result<()> {
    let mut stack: Vec<(gltf::Node, DMat4, usize)> = roots.into_iter().rev().map(|n| (n, DMat4::IDENTITY, 0)).collect();
    let mut visited = 0usize;
    while let Some((node, parent, depth)) = stack.pop() {
        visited += 1;
        if depth > 256 || visited > 10_000_000 {
            bail!("{name}: the node hierarchy is cyclic or absurdly deep");
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(|x| x as f64)));
        let world = parent * local;
        if !world.is_finite() {
            bail!("{name}: node {} has a non-finite transform", node.index());
        }
        visit(&node, &world)?;
        for c in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((c, world, depth + 1));
        }
    }
    Ok(())
}
