//! A bounding-volume hierarchy over axis-aligned boxes (one per particle): the path tracer's
//! acceleration structure, so that a ray meets only the particles near it among tens of thousands.
//! Built by median splits on the longest axis of the box centres (fast to build, good enough for
//! the near-uniform particle lattice); traversed with a small explicit stack.

use glam::Vec3;

/// Boxes per leaf at most.
const LEAF_SIZE: usize = 4;

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    const EMPTY: Self = Self { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    fn union(self, other: Self) -> Self {
        Self { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// The ray's parameter interval inside the box (slab test), clipped to `[0, t_max]`; `None`
    /// when it misses. `inv_dir` is the componentwise inverse of the direction.
    fn hit(&self, origin: Vec3, inv_dir: Vec3, t_max: f32) -> Option<f32> {
        let t0 = (self.min - origin) * inv_dir;
        let t1 = (self.max - origin) * inv_dir;
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element().min(t_max);
        // NaN (0 · ∞ on a slab face) compares false and keeps the box: conservative.
        (near <= far || near.is_nan() || far.is_nan()).then_some(near)
    }
}

/// One node: a box and either two children (`count == 0`, left child right after the node,
/// right child at `offset`) or a leaf of `count` items starting at `offset` in `Bvh::items`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Aabb,
    offset: u32,
    count: u32,
}

/// The hierarchy: nodes in depth-first order and the item indices the leaves refer to.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<u32>,
}

impl Bvh {
    /// The hierarchy over `boxes` (item `i` is `boxes[i]`).
    #[must_use]
    pub fn build(boxes: &[Aabb]) -> Self {
        let mut items: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1);
        if !boxes.is_empty() {
            build_node(boxes, &mut items, 0, &mut nodes);
        }
        Self { nodes, items }
    }

    /// Calls `visit(item)` for every item whose box the ray `origin + t·dir`, `0 ≤ t ≤ t_max`,
    /// meets (boxes only: the caller tests the item itself).
    pub fn for_each_hit(&self, origin: Vec3, dir: Vec3, t_max: f32, mut visit: impl FnMut(u32)) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_dir = dir.recip();
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top];
            let node = &self.nodes[index as usize];
            if node.bounds.hit(origin, inv_dir, t_max).is_none() {
                continue;
            }
            if node.count > 0 {
                let start = node.offset as usize;
                for &item in &self.items[start..start + node.count as usize] {
                    visit(item);
                }
            } else {
                // Children: the left one right after this node, the right one at `offset`.
                stack[top] = index + 1;
                stack[top + 1] = node.offset;
                top += 2;
            }
        }
    }
}

/// Builds the subtree over `items` (a slice of the whole item list starting at `first`) and
/// returns its node index.
fn build_node(boxes: &[Aabb], items: &mut [u32], first: u32, nodes: &mut Vec<Node>) -> u32 {
    let bounds = items.iter().fold(Aabb::EMPTY, |b, &i| b.union(boxes[i as usize]));
    let index = nodes.len() as u32;
    nodes.push(Node { bounds, offset: first, count: items.len() as u32 });
    if items.len() <= LEAF_SIZE {
        return index;
    }
    let centres = items.iter().fold(Aabb::EMPTY, |b, &i| {
        let c = boxes[i as usize].centre();
        b.union(Aabb { min: c, max: c })
    });
    let extent = centres.max - centres.min;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |&a, &b| {
        boxes[a as usize].centre()[axis].total_cmp(&boxes[b as usize].centre()[axis])
    });
    let (left, right) = items.split_at_mut(mid);
    build_node(boxes, left, first, nodes);
    let right_index = build_node(boxes, right, first + mid as u32, nodes);
    nodes[index as usize].count = 0;
    nodes[index as usize].offset = right_index;
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every box the ray meets is visited (checked against testing all boxes).
    #[test]
    fn visits_every_box_the_ray_meets() {
        let mut state = 7u64;
        let mut next = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let boxes: Vec<Aabb> = (0..500)
            .map(|_| {
                let c = Vec3::new(next(), next(), next()) * 100.0;
                let h = Vec3::new(next(), next(), next()) * 5.0 + 0.1;
                Aabb { min: c - h, max: c + h }
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        for _ in 0..200 {
            let origin = Vec3::new(next(), next(), next()) * 120.0 - 10.0;
            let dir = (Vec3::new(next(), next(), next()) - 0.5).normalize();
            let t_max = next() * 150.0;
            let mut seen = vec![false; boxes.len()];
            bvh.for_each_hit(origin, dir, t_max, |i| seen[i as usize] = true);
            for (i, b) in boxes.iter().enumerate() {
                if b.hit(origin, dir.recip(), t_max).is_some() {
                    assert!(seen[i], "box {i} missed");
                }
            }
        }
    }
}
