//! Mesh topology the muscles need: neighbours, geodesic (edge-path) distances, the mouth
//! opening's two lip chains and the left/right vertex correspondence.

use glam::Vec3;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use tissue::SurfaceMesh;

/// Neighbours and edge lengths of a surface mesh.
#[derive(Clone, Debug)]
pub struct Topology {
    /// Per vertex its neighbours and the edge length to each (cm).
    pub neighbours: Vec<Vec<(u32, f32)>>,
    /// Boundary loops (edges used by one triangle), each as an ordered vertex cycle.
    pub boundary_loops: Vec<Vec<u32>>,
}

#[derive(PartialEq)]
struct Visit(f32, u32);
impl Eq for Visit {}
impl PartialOrd for Visit {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Visit {
    fn cmp(&self, other: &Self) -> Ordering {
        // Smallest distance first; ties by vertex for determinism.
        other.0.total_cmp(&self.0).then_with(|| other.1.cmp(&self.1))
    }
}

impl Topology {
    /// Builds the topology of `mesh`.
    pub fn new(mesh: &SurfaceMesh) -> Self {
        let n = mesh.vertex_count();
        let p = |i: u32| Vec3::from(mesh.positions_cm[i as usize]);
        let mut neighbours = vec![Vec::new(); n];
        for [a, b] in mesh.edges() {
            let length = (p(a) - p(b)).length();
            neighbours[a as usize].push((b, length));
            neighbours[b as usize].push((a, length));
        }
        // An edge on the boundary is used by exactly one triangle; keep its direction so the
        // loops can be walked.
        let mut uses = std::collections::HashMap::<[u32; 2], (u32, [u32; 2])>::new();
        for t in &mesh.triangles {
            for [a, b] in [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]] {
                let entry = uses.entry([a.min(b), a.max(b)]).or_insert((0, [a, b]));
                entry.0 += 1;
            }
        }
        let mut next = std::collections::BTreeMap::<u32, u32>::new();
        for (count, [a, b]) in uses.into_values() {
            if count == 1 {
                next.insert(a, b);
            }
        }
        let mut boundary_loops = Vec::new();
        while let Some((&start, _)) = next.iter().next() {
            let mut cycle = vec![start];
            let mut at = next.remove(&start).expect("present");
            while at != start {
                cycle.push(at);
                match next.remove(&at) {
                    Some(b) => at = b,
                    None => break,
                }
            }
            boundary_loops.push(cycle);
        }
        Self { neighbours, boundary_loops }
    }

    /// Edge-path distances (cm) from `sources`, up to `limit_cm`; `f32::INFINITY` beyond.
    /// Holes in the mesh (eyes, mouth) are walked around, not across.
    pub fn geodesic_from(&self, sources: &[u32], limit_cm: f32) -> Vec<f32> {
        let mut distance = vec![f32::INFINITY; self.neighbours.len()];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            distance[s as usize] = 0.0;
            heap.push(Visit(0.0, s));
        }
        while let Some(Visit(d, v)) = heap.pop() {
            if d > distance[v as usize] {
                continue;
            }
            for &(w, length) in &self.neighbours[v as usize] {
                let dw = d + length;
                if dw < distance[w as usize] && dw <= limit_cm {
                    distance[w as usize] = dw;
                    heap.push(Visit(dw, w));
                }
            }
        }
        distance
    }

    /// The boundary loop that contains `vertex`, if any.
    pub fn loop_containing(&self, vertex: u32) -> Option<&[u32]> {
        self.boundary_loops.iter().find(|l| l.contains(&vertex)).map(|l| l.as_slice())
    }
}

/// The mouth opening split at its corners into the upper and the lower lip's inner edge.
#[derive(Clone, Debug, PartialEq)]
pub struct LipChains {
    /// Corner vertices: subject's right (x < 0), then left.
    pub corners: [u32; 2],
    /// The upper lip's inner edge, corners excluded.
    pub upper: Vec<u32>,
    /// The lower lip's inner edge, corners excluded.
    pub lower: Vec<u32>,
}

impl LipChains {
    /// Splits the hole containing `upper_vertex` (and `lower_vertex`) at its leftmost and
    /// rightmost vertices. None when they are not on one hole, or on the same chain.
    pub fn find(topology: &Topology, mesh: &SurfaceMesh, upper_vertex: u32, lower_vertex: u32) -> Option<Self> {
        let cycle = topology.loop_containing(upper_vertex)?;
        if !cycle.contains(&lower_vertex) {
            return None;
        }
        let x = |v: u32| mesh.positions_cm[v as usize][0];
        let right = (0..cycle.len()).min_by(|&a, &b| x(cycle[a]).total_cmp(&x(cycle[b])))?;
        let left = (0..cycle.len()).max_by(|&a, &b| x(cycle[a]).total_cmp(&x(cycle[b])))?;
        let walk = |from: usize, to: usize| {
            let mut chain = Vec::new();
            let mut i = (from + 1) % cycle.len();
            while i != to {
                chain.push(cycle[i]);
                i = (i + 1) % cycle.len();
            }
            chain
        };
        let (a, b) = (walk(right, left), walk(left, right));
        let (upper, lower) = if a.contains(&upper_vertex) { (a, b) } else { (b, a) };
        if !upper.contains(&upper_vertex) || !lower.contains(&lower_vertex) {
            return None;
        }
        Some(Self { corners: [cycle[right], cycle[left]], upper, lower })
    }
}

/// For each vertex the vertex nearest its mirror image in the plane x = 0, and the largest
/// distance between a mirror image and the vertex matched to it (cm): the mesh's asymmetry.
pub fn mirror_map(mesh: &SurfaceMesh) -> (Vec<u32>, f32) {
    let points: Vec<Vec3> = mesh.positions_cm.iter().map(|&p| Vec3::from(p)).collect();
    let mut worst = 0.0f32;
    let map = points
        .iter()
        .map(|p| {
            let image = Vec3::new(-p.x, p.y, p.z);
            let (best, d) = points
                .iter()
                .enumerate()
                .map(|(j, q)| (j as u32, q.distance(image)))
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                .expect("a mesh has vertices");
            worst = worst.max(d);
            best
        })
        .collect();
    (map, worst)
}
