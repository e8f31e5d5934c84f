//! The beam chain as a mesh: nodes, elements and DOF numbering.
//!
//! Beam 1 is clamped to the hub at A*, each later beam is welded rigidly to the free end of the
//! one before (paper Fig. 1). Nodes are numbered along the chain from the hub (node 0, clamped),
//! element `e` joins nodes `e` and `e + 1`, and node `n >= 1` owns DOFs `3 (n - 1) + (0, 1, 2)`
//! = `(u, v, phi)` in the hub frame. A welded joint is one shared node, so displacement and
//! rotation are continuous across it. This numbering keeps every matrix banded with five
//! diagonals on each side.

use crate::element::{Element, Material};

/// DOFs per node: u, v (hub components) and the rotation phi.
pub const NODE_DOFS: usize = 3;

/// Half-bandwidth of every assembled matrix: an element couples DOFs at most 5 apart.
pub const HALF_BANDWIDTH: usize = 2 * NODE_DOFS - 1;

/// One straight beam of the chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    /// Length, m.
    pub length: f64,
    /// Axis angle theta_k from the hub axis a1, counterclockwise, rad.
    pub angle: f64,
    /// Number of equal elements.
    pub elements: usize,
    pub material: Material,
}

/// The meshed chain.
#[derive(Clone, Debug)]
pub struct Structure {
    beams: Vec<Beam>,
    elements: Vec<Element>,
    /// The node at the free end of each beam.
    beam_end_nodes: Vec<usize>,
}

impl Structure {
    /// Meshes the beams in chain order (the list must not be empty).
    pub fn new(beams: &[Beam]) -> Self {
        assert!(!beams.is_empty(), "a structure needs at least one beam");
        let mut elements = Vec::with_capacity(beams.iter().map(|b| b.elements).sum());
        let mut beam_end_nodes = Vec::with_capacity(beams.len());
        let mut root = [0.0, 0.0];
        for beam in beams {
            let l = beam.length / beam.elements as f64;
            let (c, s) = (beam.angle.cos(), beam.angle.sin());
            for i in 0..beam.elements {
                let x = i as f64 * l;
                elements.push(Element {
                    length: l,
                    angle: beam.angle,
                    origin: [root[0] + x * c, root[1] + x * s],
                    material: beam.material,
                });
            }
            root = [root[0] + beam.length * c, root[1] + beam.length * s];
            beam_end_nodes.push(elements.len());
        }
        Self { beams: beams.to_vec(), elements, beam_end_nodes }
    }

    pub fn beams(&self) -> &[Beam] {
        &self.beams
    }

    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// Number of free DOFs (the hub node is clamped).
    pub fn dofs(&self) -> usize {
        NODE_DOFS * self.elements.len()
    }

    /// Global DOF indices of element `e`'s six DOFs; `None` for the clamped hub node.
    pub fn element_dofs(&self, e: usize) -> [Option<usize>; 6] {
        std::array::from_fn(|k| {
            let node = e + k / NODE_DOFS;
            (node > 0).then(|| NODE_DOFS * (node - 1) + k % NODE_DOFS)
        })
    }

    /// The (u, v) DOFs, hub components, of the free end of beam `k` (0-based).
    pub fn beam_end_dofs(&self, k: usize) -> [usize; 2] {
        let node = self.beam_end_nodes[k];
        [NODE_DOFS * (node - 1), NODE_DOFS * (node - 1) + 1]
    }

    /// Total length of the chain, m: the scale for "physically impossible" displacements.
    pub fn total_length(&self) -> f64 {
        self.beams.iter().map(|b| b.length).sum()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.beams.iter().map(|b| b.length * b.material.mass_per_length).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_angle_chain_geometry() {
        let beams = [
            Beam { length: 10.0, angle: 0.0, elements: 4, material: Material::PAPER },
            Beam { length: 1.0, angle: -std::f64::consts::FRAC_PI_2, elements: 2, material: Material::PAPER },
        ];
        let s = Structure::new(&beams);
        assert_eq!(s.dofs(), 18);
        assert_eq!(s.element_dofs(0), [None, None, None, Some(0), Some(1), Some(2)]);
        assert_eq!(s.beam_end_dofs(0), [9, 10]);
        assert_eq!(s.beam_end_dofs(1), [15, 16]);
        let last = s.elements()[5];
        let tip = last.position(last.length);
        assert!((tip[0] - 10.0).abs() < 1e-12 && (tip[1] + 1.0).abs() < 1e-12);
        assert!((s.total_mass() - 13.2).abs() < 1e-12);
    }
}
