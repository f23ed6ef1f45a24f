//! The layered tissue of the muscle-constraint face model (Fig. 1 of the paper).
//!
//! Per surface vertex i there are three nodes: the epidermal node `i`, the fascia node
//! `n + i` and the skull node `2n + i` (n surface vertices), the last two offset inward
//! along the vertex normal by the dermal-fatty and the muscle-layer thickness. Per triangle
//! there are two prism elements (epidermis over fascia, fascia over skull). Springs by layer:
//! epidermal (surface edges), dermal-fatty (epidermis to fascia: vertical and two
//! cross-braces per edge), fascia (fascia edges), muscle layer (fascia to skull: vertical and
//! cross-braces). Skull nodes are never moved by the solver; the jaw moves them kinematically.

use crate::geometry::prism_volume;
use crate::host::{CM_PER_M, Element, Layer, NodeStatic, Spring};
use crate::mesh::SurfaceMesh;
use crate::params::TissueParams;
use glam::Vec3;

/// Which layer a spring belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpringLayer {
    /// Along the skin surface.
    Epidermal,
    /// Epidermis to fascia.
    DermalFatty,
    /// Along the fascia sheet.
    Fascia,
    /// Fascia to skull.
    MuscleLayer,
}

/// The built tissue: nodes, springs, elements and the adjacency each node gathers over.
#[derive(Clone, Debug)]
pub struct Tissue {
    /// The surface it was built from.
    pub surface: SurfaceMesh,
    /// Its parameters.
    pub params: TissueParams,
    /// Rest positions of all 3n nodes (cm).
    pub rest_positions_cm: Vec<[f32; 3]>,
    /// Outward unit normal per surface vertex (also the skull normal under it).
    pub normals: Vec<[f32; 3]>,
    /// All springs.
    pub springs: Vec<Spring>,
    /// Layer of each spring.
    pub spring_layers: Vec<SpringLayer>,
    /// All prism elements.
    pub elements: Vec<Element>,
    /// Per-node constants.
    pub node_static: Vec<NodeStatic>,
    /// `[spring offsets (3n+1) | spring links | element offsets (3n+1) | element links]`.
    pub topology: Vec<u32>,
    /// Where the spring links start in `topology`.
    pub spring_links_offset: u32,
    /// Where the element offsets start in `topology`.
    pub element_links_offset: u32,
}

/// A tissue that would not be stable with these parameters.
#[derive(Debug, thiserror::Error)]
#[error(
    "the dynamics are unstable at node {node}: 100·dt²·D/m = {ratio:.2} must stay below 2 (lower time_step_s or raise the node masses)"
)]
pub struct StabilityError {
    /// Worst node.
    pub node: usize,
    /// Its stability ratio.
    pub ratio: f32,
}

impl Tissue {
    /// Builds the layered tissue under a surface.
    pub fn build(surface: SurfaceMesh, params: TissueParams) -> Result<Self, StabilityError> {
        let n = surface.vertex_count();
        let normals = surface.vertex_normals();
        let mut rest_positions_cm = Vec::with_capacity(3 * n);
        let depths = [
            0.0,
            params.dermal_fatty_thickness_cm,
            params.dermal_fatty_thickness_cm + params.muscle_layer_thickness_cm,
        ];
        for depth in depths {
            for (p, normal) in surface.positions_cm.iter().zip(&normals) {
                rest_positions_cm.push((Vec3::from(*p) - depth * Vec3::from(*normal)).to_array());
            }
        }
        let edges = surface.edges();
        let mut springs = Vec::new();
        let mut spring_layers = Vec::new();
        let nu = n as u32;
        let mut add = |a: u32, b: u32, stiffness: f32, layer: SpringLayer| {
            let rest_vector = Vec3::from(rest_positions_cm[b as usize]) - Vec3::from(rest_positions_cm[a as usize]);
            springs.push(Spring {
                a,
                b,
                rest_length_cm: rest_vector.length(),
                rest_vector_cm: rest_vector.to_array(),
                stiffness_n_per_cm: stiffness,
                stiff_stiffness_n_per_cm: stiffness * params.biphasic_ratio,
                strain_threshold: params.biphasic_strain_threshold,
                _pad: [0; 3],
            });
            spring_layers.push(layer);
        };
        for &[a, b] in &edges {
            add(a, b, params.epidermal_stiffness_n_per_cm, SpringLayer::Epidermal);
            add(nu + a, nu + b, params.fascia_stiffness_n_per_cm, SpringLayer::Fascia);
        }
        let dermal = params.dermal_fatty_stiffness_n_per_cm;
        let muscle = params.muscle_layer_stiffness_n_per_cm;
        for i in 0..nu {
            add(i, nu + i, dermal, SpringLayer::DermalFatty);
            add(nu + i, 2 * nu + i, muscle, SpringLayer::MuscleLayer);
        }
        for &[a, b] in &edges {
            add(a, nu + b, dermal, SpringLayer::DermalFatty);
            add(b, nu + a, dermal, SpringLayer::DermalFatty);
            add(nu + a, 2 * nu + b, muscle, SpringLayer::MuscleLayer);
            add(nu + b, 2 * nu + a, muscle, SpringLayer::MuscleLayer);
        }

        let mut elements = Vec::with_capacity(2 * surface.triangles.len());
        for layer in 0..2u32 {
            for t in &surface.triangles {
                let outer = t.map(|i| layer * nu + i);
                let inner = t.map(|i| (layer + 1) * nu + i);
                let nodes = [outer[0], outer[1], outer[2], inner[0], inner[1], inner[2]];
                let corners = nodes.map(|i| Vec3::from(rest_positions_cm[i as usize]));
                elements.push(Element {
                    nodes,
                    rest_volume_cm3: prism_volume(corners).0,
                    stiffness_n_per_cm2: params.volume_stiffness_n_per_cm2,
                });
            }
        }

        let layer_of = |i: usize| match i / n {
            0 => Layer::Epidermal,
            1 => Layer::Fascia,
            _ => Layer::Skull,
        };
        let node_count = 3 * n;
        // The dynamics are stable while CM_PER_M dt² D / m < 2 with D the stiffest tangent
        // stiffness a node can have: every spring on its stiff branch.
        let mut static_stiffness = vec![0.0f32; node_count];
        let mut stiffest = vec![0.0f32; node_count];
        for s in &springs {
            stiffest[s.a as usize] += s.stiff_stiffness_n_per_cm;
            stiffest[s.b as usize] += s.stiff_stiffness_n_per_cm;
        }
        for e in &elements {
            let corners = e.nodes.map(|i| Vec3::from(rest_positions_cm[i as usize]));
            // The volume term couples all six corners (stiffness k ∇V ∇Vᵀ / |V0| at rest):
            // each corner's row sum, |∇_i V| Σ_j |∇_j V| k / |V0|, bounds its share (Gershgorin),
            // which keeps the Jacobi step stable for the mode that moves all corners together.
            let gradients = prism_volume(corners).1.map(|g| g.length());
            let total: f32 = gradients.iter().sum();
            for (k, &node) in e.nodes.iter().enumerate() {
                static_stiffness[node as usize] +=
                    e.stiffness_n_per_cm2 * gradients[k] * total / e.rest_volume_cm3.abs();
            }
        }
        let mut node_static = Vec::with_capacity(node_count);
        for (i, stiffness) in static_stiffness.iter().enumerate() {
            let layer = layer_of(i);
            let (mass_kg, restoration_n_per_cm) = match layer {
                Layer::Epidermal => (params.epidermal_node_mass_kg, params.epidermal_restoration_n_per_cm),
                Layer::Fascia => (params.fascia_node_mass_kg, params.fascia_restoration_n_per_cm),
                Layer::Skull => (1.0, 0.0),
            };
            node_static.push(NodeStatic {
                rest_position_cm: rest_positions_cm[i],
                mass_kg,
                static_stiffness_n_per_cm: stiffness + restoration_n_per_cm,
                restoration_n_per_cm,
                layer: layer as u32,
                _pad: 0,
            });
        }
        if let Some((node, ratio)) = node_static
            .iter()
            .enumerate()
            .filter(|(_, s)| s.layer != Layer::Skull as u32)
            .map(|(i, s)| {
                let worst_n_per_cm = s.static_stiffness_n_per_cm + stiffest[i];
                (i, CM_PER_M * params.time_step_s * params.time_step_s * worst_n_per_cm / s.mass_kg)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            && ratio >= 2.0
        {
            return Err(StabilityError { node, ratio });
        }

        // Adjacency in CSR form: each node gathers over its springs and elements.
        let mut spring_lists = vec![Vec::new(); node_count];
        for (index, s) in springs.iter().enumerate() {
            let index = index as u32;
            spring_lists[s.a as usize].push(index * 2);
            spring_lists[s.b as usize].push(index * 2 + 1);
        }
        let mut element_lists = vec![Vec::new(); node_count];
        for (index, e) in elements.iter().enumerate() {
            for (corner, &node) in e.nodes.iter().enumerate() {
                element_lists[node as usize].push(index as u32 * 8 + corner as u32);
            }
        }
        let mut topology = Vec::new();
        let spring_links_offset = node_count as u32 + 1;
        push_csr(&mut topology, &spring_lists);
        let element_links_offset = topology.len() as u32;
        push_csr(&mut topology, &element_lists);

        Ok(Self {
            surface,
            params,
            rest_positions_cm,
            normals,
            springs,
            spring_layers,
            elements,
            node_static,
            topology,
            spring_links_offset,
            element_links_offset,
        })
    }

    /// Surface vertices n.
    pub fn surface_count(&self) -> usize {
        self.surface.vertex_count()
    }

    /// All nodes, 3n.
    pub fn node_count(&self) -> usize {
        self.rest_positions_cm.len()
    }

    /// The epidermal node of surface vertex `v`.
    pub fn epidermal(&self, v: usize) -> usize {
        v
    }

    /// The fascia node under surface vertex `v`.
    pub fn fascia(&self, v: usize) -> usize {
        self.surface_count() + v
    }

    /// The skull node under surface vertex `v`.
    pub fn skull(&self, v: usize) -> usize {
        2 * self.surface_count() + v
    }

    /// The layer of node `i`.
    pub fn layer(&self, i: usize) -> Layer {
        match self.node_static[i].layer {
            0 => Layer::Epidermal,
            1 => Layer::Fascia,
            _ => Layer::Skull,
        }
    }

    /// Volume of element `e` at the given node positions (cm³, signed like its rest volume).
    pub fn element_volume_cm3(&self, e: usize, positions_cm: &[[f32; 4]]) -> f32 {
        let corners = self.elements[e].nodes.map(|i| Vec3::from_slice(&positions_cm[i as usize][..3]));
        prism_volume(corners).0
    }
}

fn push_csr(out: &mut Vec<u32>, lists: &[Vec<u32>]) {
    let mut offset = 0u32;
    out.push(0);
    for list in lists {
        offset += list.len() as u32;
        out.push(offset);
    }
    for list in lists {
        out.extend_from_slice(list);
    }
}
