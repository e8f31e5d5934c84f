//! The structure as a mesh: the one topology that the linear assembly, the nonlinear model and
//! the output recovery all read (nodes, elements, the DOF map, the parent links, the point
//! masses and the output points).
//!
//! A [`Layout`] is what a user describes: straight beams, each clamped to the hub at a root point
//! or welded rigidly to the free end of an earlier beam, and rigid point masses on them. Meshing
//! it ([`Structure::new`]) walks the beams in their order: a beam mounted on the hub starts at a
//! new clamped node, a beam mounted on a beam starts at that beam's end node (a welded joint is
//! one shared node, so displacement and rotation are continuous across it), and each beam then
//! adds its nodes outwards. Free nodes are numbered in the order they are made, so every node's
//! inboard neighbour (its parent) has a lower number: the mesh is a forest rooted at the hub,
//! and free node `b` owns DOFs `3 b + (0, 1, 2)` = `(u, v, phi)` in the hub frame. A chain from
//! the hub's centre is numbered as before the trees came: node `n` of the chain is free node
//! `n - 1`, and its matrices are banded with five diagonals on each side.

/// Cross-section and material of a beam (paper Table 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// rho, kg/m.
    pub mass_per_length: f64,
    /// E, Pa.
    pub youngs_modulus: f64,
    /// A, m^2.
    pub area: f64,
    /// I, m^4.
    pub second_moment: f64,
}

impl Material {
    /// The paper's Table 1: rho = 1.2 kg/m, E = 70 GPa, A = 4e-4 m^2, I = 2e-7 m^4.
    pub const PAPER: Material =
        Material { mass_per_length: 1.2, youngs_modulus: 7.0e10, area: 4.0e-4, second_moment: 2.0e-7 };

    /// Axial stiffness EA, N.
    pub fn ea(&self) -> f64 {
        self.youngs_modulus * self.area
    }

    /// Bending stiffness EI, N m^2.
    pub fn ei(&self) -> f64 {
        self.youngs_modulus * self.second_moment
    }
}

/// One element: its undeformed placement in the hub frame and its section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Element {
    /// Length l, m.
    pub length: f64,
    /// Axis angle theta from a1, rad.
    pub angle: f64,
    /// Undeformed position of the first node from the hub point A*, hub frame, m.
    pub origin: [f64; 2],
    pub material: Material,
}

/// DOFs per node: u, v (hub components) and the rotation phi.
pub(crate) const NODE_DOFS: usize = 3;

/// A mass within this fraction of a beam's length from a mesh node sits at that node.
pub const SAME_STATION: f64 = 1e-9;

/// One straight beam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    /// Length, m.
    pub length: f64,
    /// Axis angle theta_k from the hub axis a1, counterclockwise, rad.
    pub angle: f64,
    /// Number of equal elements (a point mass inside the beam splits one of them).
    pub elements: usize,
    pub material: Material,
}

/// Where a beam's root is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mount {
    /// Clamped to the hub at this point of the hub frame, m.
    Hub { root: [f64; 2] },
    /// Welded rigidly to the free end of beam k (0-based), an earlier beam.
    Beam(usize),
}

/// A rigid point mass welded to a beam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass {
    /// The beam (0-based).
    pub beam: usize,
    /// Arc length from the beam's root, m.
    pub s: f64,
    /// kg.
    pub mass: f64,
    /// Rotary inertia about the point, kg m^2.
    pub inertia: f64,
}

/// The structure as a user describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub beams: Vec<Beam>,
    /// One per beam.
    pub mounts: Vec<Mount>,
    /// One per beam: names the output columns (`<name>_end_v`, ...).
    pub names: Vec<String>,
    pub masses: Vec<PointMass>,
}

impl Layout {
    /// The paper's chain: beam 1 clamped at the hub's centre, every later beam welded to the free
    /// end of the one before, named beam1, beam2, ..., no point masses.
    pub fn chain(beams: &[Beam]) -> Self {
        Self {
            beams: beams.to_vec(),
            mounts: (0..beams.len())
                .map(|k| if k == 0 { Mount::Hub { root: [0.0, 0.0] } } else { Mount::Beam(k - 1) })
                .collect(),
            names: (1..=beams.len()).map(|k| format!("beam{k}")).collect(),
            masses: Vec::new(),
        }
    }

    /// Arc lengths of beam k's mesh nodes from its root, m: its equal elements, plus a node at
    /// every point mass that does not sit at one.
    pub fn stations(&self, k: usize) -> Vec<f64> {
        let beam = &self.beams[k];
        let mut s: Vec<f64> = (0..=beam.elements).map(|i| beam.length * i as f64 / beam.elements as f64).collect();
        s.extend(self.extra_stations(k));
        s.sort_by(f64::total_cmp);
        s
    }

    /// The point masses on beam k that do not sit at a node of its equal elements: the stations
    /// they add, m, each once.
    fn extra_stations(&self, k: usize) -> Vec<f64> {
        let beam = &self.beams[k];
        let tolerance = SAME_STATION * beam.length;
        let mut extra: Vec<f64> = Vec::new();
        for m in self.masses.iter().filter(|m| m.beam == k) {
            let grid = (m.s / beam.length * beam.elements as f64).round() * beam.length / beam.elements as f64;
            if (grid - m.s).abs() > tolerance && extra.iter().all(|x| (x - m.s).abs() > tolerance) {
                extra.push(m.s);
            }
        }
        extra
    }

    /// Elements of the mesh (point masses inside beams included).
    pub(crate) fn element_count(&self) -> usize {
        (0..self.beams.len()).map(|k| self.beam_element_count(k)).sum()
    }

    /// Elements of beam k's mesh: its equal ones plus one per station a point mass adds.
    fn beam_element_count(&self, k: usize) -> usize {
        self.beams[k].elements + self.extra_stations(k).len()
    }

    /// The half-bandwidth of the assembled matrices, from the numbering [`Structure::new`] gives
    /// without meshing: elements and their outboard nodes are numbered beam by beam, so element
    /// `e` spans DOFs `3 (e - 1) .. 3 e + 2` inside a beam, and the root element of a beam welded
    /// to beam p reaches back to p's last element: `3 (first_k - last_p) + 2`. (A branch listed
    /// after a long sibling spans all of that sibling.)
    pub(crate) fn half_bandwidth(&self) -> usize {
        let mut first = Vec::with_capacity(self.beams.len());
        let mut next = 0;
        let mut width = NODE_DOFS - 1;
        for k in 0..self.beams.len() {
            first.push(next);
            let count = self.beam_element_count(k);
            if count > 1 {
                width = width.max(2 * NODE_DOFS - 1);
            }
            if let Mount::Beam(p) = self.mounts[k] {
                let last_of_parent = first[p] + self.beam_element_count(p) - 1;
                width = width.max(NODE_DOFS * (next - last_of_parent) + NODE_DOFS - 1);
            }
            next += count;
        }
        width
    }

    /// Free DOFs of the mesh.
    pub fn dofs(&self) -> usize {
        NODE_DOFS * self.element_count()
    }

    /// The root of beam k in the hub frame, m.
    pub fn root(&self, k: usize) -> [f64; 2] {
        match self.mounts[k] {
            Mount::Hub { root } => root,
            Mount::Beam(parent) => self.tip(parent),
        }
    }

    /// The free end of beam k in the hub frame, m.
    pub fn tip(&self, k: usize) -> [f64; 2] {
        let (r, b) = (self.root(k), &self.beams[k]);
        [r[0] + b.length * b.angle.cos(), r[1] + b.length * b.angle.sin()]
    }

    /// The farthest any point of the structure is from the hub's centre, m: the length scale of
    /// its inertia loads and of "physically impossible" displacements.
    pub fn reach(&self) -> f64 {
        (0..self.beams.len())
            .map(|k| {
                let (r, t) = (self.root(k), self.tip(k));
                r[0].hypot(r[1]).max(t[0].hypot(t[1]))
            })
            .fold(0.0, f64::max)
    }

    /// Sum of the beam lengths, m.
    pub fn total_length(&self) -> f64 {
        self.beams.iter().map(|b| b.length).sum()
    }

    /// Total mass, kg: the beams and the point masses.
    pub fn total_mass(&self) -> f64 {
        self.beams.iter().map(|b| b.length * b.material.mass_per_length).sum::<f64>()
            + self.masses.iter().map(|m| m.mass).sum::<f64>()
    }

    /// The length scale of "physically impossible" displacements, m: the larger of the summed
    /// beam length and the reach from the hub's centre.
    pub fn length_scale(&self) -> f64 {
        self.total_length().max(self.reach())
    }
}

/// A point whose displacement is written out: a beam's free end or a point mass inside a beam.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputPoint {
    /// `<beam>_end` or `<beam>_mass<k>` (k counts the masses on that beam, from 1).
    pub name: String,
    pub node: usize,
    /// The beam whose axes the displacement is given in.
    pub beam: usize,
}

/// The meshed structure.
#[derive(Clone, Debug)]
pub struct Structure {
    layout: Layout,
    elements: Vec<Element>,
    /// The (inboard, outboard) nodes of each element.
    connectivity: Vec<[usize; 2]>,
    /// Undeformed position of each node, hub frame, m.
    nodes: Vec<[f64; 2]>,
    /// The free node number of each node; `None` for a node clamped to the hub.
    free: Vec<Option<usize>>,
    /// The node of each point mass.
    mass_nodes: Vec<usize>,
    points: Vec<OutputPoint>,
    /// The first (root) element of each beam.
    root_elements: Vec<usize>,
}

impl Structure {
    /// Meshes a layout whose beams are mounted on the hub or on earlier beams (the scenario's
    /// validation ensures it; anything else panics).
    pub fn new(layout: &Layout) -> Self {
        assert!(!layout.beams.is_empty(), "a structure needs at least one beam");
        let mut s = Self {
            layout: layout.clone(),
            elements: Vec::new(),
            connectivity: Vec::new(),
            nodes: Vec::new(),
            free: Vec::new(),
            mass_nodes: vec![0; layout.masses.len()],
            points: Vec::new(),
            root_elements: Vec::with_capacity(layout.beams.len()),
        };
        let mut end_nodes: Vec<usize> = Vec::with_capacity(layout.beams.len());
        for k in 0..layout.beams.len() {
            let first = match layout.mounts[k] {
                Mount::Hub { root } => {
                    s.nodes.push(root);
                    s.free.push(None);
                    s.nodes.len() - 1
                }
                Mount::Beam(parent) => {
                    assert!(parent < k, "beam {} is mounted on a later beam", k + 1);
                    end_nodes[parent]
                }
            };
            let stations = layout.stations(k);
            let nodes_at = s.mesh_beam(k, first, &stations);
            s.place_masses(k, &stations, &nodes_at);
            end_nodes.push(nodes_at[nodes_at.len() - 1]);
        }
        s.points = s.list_output_points(&end_nodes);
        s
    }

    /// Beam k's elements and nodes from node `first` (its root) along the beam's axis, one node
    /// at each of its `stations` s ([`Layout::stations`]): `x = x_root + s (cos theta, sin
    /// theta)`, each new node free. The nodes at the stations, root first.
    fn mesh_beam(&mut self, k: usize, first: usize, stations: &[f64]) -> Vec<usize> {
        let beam = &self.layout.beams[k];
        let root = self.nodes[first];
        let (c, sn) = (beam.angle.cos(), beam.angle.sin());
        let mut nodes_at = vec![first];
        self.root_elements.push(self.elements.len());
        for pair in stations.windows(2) {
            self.elements.push(Element {
                length: pair[1] - pair[0],
                angle: beam.angle,
                origin: [root[0] + pair[0] * c, root[1] + pair[0] * sn],
                material: beam.material,
            });
            self.nodes.push([root[0] + pair[1] * c, root[1] + pair[1] * sn]);
            // Each element adds one free node, its outboard one: free nodes are numbered as elements.
            self.free.push(Some(self.elements.len() - 1));
            self.connectivity.push([nodes_at[nodes_at.len() - 1], self.nodes.len() - 1]);
            nodes_at.push(self.nodes.len() - 1);
        }
        nodes_at
    }

    /// Each point mass on beam k at the node of the station nearest to it (`nodes_at[i]` is the
    /// node at `stations[i]`).
    fn place_masses(&mut self, k: usize, stations: &[f64], nodes_at: &[usize]) {
        for (m, mass) in self.layout.masses.iter().enumerate().filter(|(_, m)| m.beam == k) {
            let nearest = (0..stations.len())
                .min_by(|&a, &b| (stations[a] - mass.s).abs().total_cmp(&(stations[b] - mass.s).abs()));
            self.mass_nodes[m] = nodes_at[nearest.expect("a beam has nodes")];
        }
    }

    /// The output points: each beam's free end (`end_nodes`), then, beam by beam, each point
    /// mass that is not at its beam's end.
    fn list_output_points(&self, end_nodes: &[usize]) -> Vec<OutputPoint> {
        let names = &self.layout.names;
        let mut points: Vec<OutputPoint> = names
            .iter()
            .enumerate()
            .map(|(k, name)| OutputPoint { name: format!("{name}_end"), node: end_nodes[k], beam: k })
            .collect();
        for (k, name) in names.iter().enumerate() {
            for (i, (m, _)) in self.layout.masses.iter().enumerate().filter(|(_, m)| m.beam == k).enumerate() {
                if self.mass_nodes[m] != end_nodes[k] {
                    points.push(OutputPoint {
                        name: format!("{name}_mass{}", i + 1),
                        node: self.mass_nodes[m],
                        beam: k,
                    });
                }
            }
        }
        points
    }

    /// The paper's chain of `beams` (see [`Layout::chain`]).
    pub fn chain(beams: &[Beam]) -> Self {
        Self::new(&Layout::chain(beams))
    }

    pub fn beams(&self) -> &[Beam] {
        &self.layout.beams
    }

    /// The beams' names, in beam order (`beam1`, ... unless the file names them).
    pub fn beam_names(&self) -> &[String] {
        &self.layout.names
    }

    /// The element at beam k's root, where its section loads are taken.
    pub(crate) fn root_element(&self, k: usize) -> usize {
        self.root_elements[k]
    }

    /// Beam k's elements, root first (each beam's elements are numbered together).
    pub fn beam_elements(&self, k: usize) -> std::ops::Range<usize> {
        self.root_elements[k]..self.root_elements.get(k + 1).copied().unwrap_or(self.elements.len())
    }

    /// The beam that beam k is welded to; `None` for a beam on the hub.
    pub(crate) fn parent_beam(&self, k: usize) -> Option<usize> {
        match self.layout.mounts[k] {
            Mount::Hub { .. } => None,
            Mount::Beam(p) => Some(p),
        }
    }

    /// Beam k's root node.
    pub(crate) fn root_node(&self, k: usize) -> usize {
        self.connectivity[self.root_elements[k]][0]
    }

    /// Beam k's nodes from its root to its free end.
    pub fn beam_nodes(&self, k: usize) -> Vec<usize> {
        std::iter::once(self.root_node(k)).chain(self.beam_elements(k).map(|e| self.connectivity[e][1])).collect()
    }

    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// The (inboard, outboard) nodes of element e.
    pub(crate) fn element_nodes(&self, e: usize) -> [usize; 2] {
        self.connectivity[e]
    }

    /// Undeformed node positions, hub frame, m.
    pub fn nodes(&self) -> &[[f64; 2]] {
        &self.nodes
    }

    /// The first of a node's three DOFs; `None` for a node clamped to the hub.
    pub(crate) fn node_dofs(&self, node: usize) -> Option<usize> {
        self.free[node].map(|b| NODE_DOFS * b)
    }

    /// Number of free DOFs (the nodes clamped to the hub have none).
    pub fn dofs(&self) -> usize {
        NODE_DOFS * self.elements.len()
    }

    /// Global DOF indices of element `e`'s six DOFs; `None` for a clamped node's.
    pub(crate) fn element_dofs(&self, e: usize) -> [Option<usize>; 6] {
        let nodes = self.connectivity[e];
        std::array::from_fn(|k| self.node_dofs(nodes[k / NODE_DOFS]).map(|d| d + k % NODE_DOFS))
    }

    /// The half-bandwidth of the assembled matrices ([`Layout::half_bandwidth`]).
    pub(crate) fn half_bandwidth(&self) -> usize {
        self.layout.half_bandwidth()
    }

    /// The point masses with their nodes.
    pub fn masses(&self) -> impl Iterator<Item = (&PointMass, usize)> {
        self.layout.masses.iter().zip(self.mass_nodes.iter().copied())
    }

    /// The points written to the CSVs: every beam's free end, in beam order, then the point
    /// masses that are not at a beam's end.
    pub fn output_points(&self) -> &[OutputPoint] {
        &self.points
    }

    /// [`Layout::length_scale`], m.
    pub fn length_scale(&self) -> f64 {
        self.layout.length_scale()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.layout.total_mass()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bandwidth counted from the layout is the widest DOF span of the mesh's elements, in
    /// a tree of three levels with a branch listed after a long sibling, a point mass splitting
    /// an element, and a second hub root.
    #[test]
    fn the_layout_bandwidth_is_the_meshes() {
        let beam = |elements| Beam { length: 2.0, angle: 0.3, elements, material: Material::PAPER };
        let layout = Layout {
            beams: vec![beam(3), beam(7), beam(2), beam(1), beam(4)],
            mounts: vec![
                Mount::Hub { root: [0.0, 0.0] },
                Mount::Beam(0),
                Mount::Beam(0),
                Mount::Beam(2),
                Mount::Hub { root: [1.0, 0.0] },
            ],
            names: (1..=5).map(|k| format!("b{k}")).collect(),
            masses: vec![PointMass { beam: 1, s: 0.3, mass: 1.0, inertia: 0.0 }],
        };
        let structure = Structure::new(&layout);
        let widest = (0..structure.elements().len())
            .map(|e| {
                let d: Vec<usize> = structure.element_dofs(e).into_iter().flatten().collect();
                d.iter().max().unwrap() - d.iter().min().unwrap()
            })
            .max()
            .unwrap();
        // Beam 3's root element reaches back over beam 2's eight elements (seven and the mass's).
        assert_eq!(widest, NODE_DOFS * 9 + 2);
        assert_eq!(layout.half_bandwidth(), widest);
        assert_eq!(Layout::chain(&[beam(1)]).half_bandwidth(), 2);
        assert_eq!(Layout::chain(&[beam(1), beam(1)]).half_bandwidth(), 5);
    }

    /// A mass within `SAME_STATION` of the beam's length from a node sits at that node (no
    /// element of a few nanometres); one just beyond it splits its element.
    #[test]
    fn a_mass_at_a_node_within_the_tolerance_adds_no_element() {
        let beam = Beam { length: 10.0, angle: 0.0, elements: 4, material: crate::model::structure::Material::PAPER };
        let with_mass_at = |s: f64| Layout {
            masses: vec![PointMass { beam: 0, s, mass: 1.0, inertia: 0.0 }],
            ..Layout::chain(&[beam])
        };
        let tolerance = SAME_STATION * beam.length;
        assert_eq!(with_mass_at(2.5 + 0.5 * tolerance).element_count(), 4);
        assert_eq!(with_mass_at(2.5 - 0.5 * tolerance).element_count(), 4);
        assert_eq!(with_mass_at(2.5 + 2.0 * tolerance).element_count(), 5);
        assert_eq!(with_mass_at(2.5 + 0.5 * tolerance).stations(0), [0.0, 2.5, 5.0, 7.5, 10.0]);
    }

    /// The reach is the farthest beam end from the hub's centre: a 2 m beam along a2 from
    /// (0, 1) ends at (0, 3), and a 1 m beam welded to it at -90 deg back at (0, 2).
    #[test]
    fn the_reach_is_the_farthest_beam_end() {
        let beam = |length: f64, angle_deg: f64| Beam {
            length,
            angle: angle_deg.to_radians(),
            elements: 2,
            material: crate::model::structure::Material::PAPER,
        };
        let layout = Layout {
            beams: vec![beam(2.0, 90.0), beam(1.0, -90.0)],
            mounts: vec![Mount::Hub { root: [0.0, 1.0] }, Mount::Beam(0)],
            names: vec!["up".into(), "down".into()],
            masses: vec![],
        };
        let tip = layout.tip(1);
        assert!(tip[0].abs() < 1e-12 && (tip[1] - 2.0).abs() < 1e-12, "{tip:?}");
        assert!((layout.reach() - 3.0).abs() < 1e-12, "{}", layout.reach());
        // The right angle: 11 m of beam reach 10.05 m; the length scale is the larger.
        let right_angle = Layout::chain(&[beam(10.0, 0.0), beam(1.0, -90.0)]);
        assert!((right_angle.reach() - 101.0f64.sqrt()).abs() < 1e-12);
        assert!((right_angle.total_length() - 11.0).abs() < 1e-12 && (right_angle.length_scale() - 11.0).abs() < 1e-12);
    }

    /// Masses off the element grid each split the mesh once: two at different stations add two
    /// nodes, two at one station (within the tolerance) one, each mass at its own node.
    #[test]
    fn masses_off_the_grid_add_one_node_per_station() {
        let beam = Beam { length: 10.0, angle: 0.0, elements: 4, material: crate::model::structure::Material::PAPER };
        let with_masses = |at: &[f64]| Layout {
            masses: at.iter().map(|&s| PointMass { beam: 0, s, mass: 1.0, inertia: 0.0 }).collect(),
            ..Layout::chain(&[beam])
        };
        let two = with_masses(&[1.0, 6.0]);
        assert_eq!(two.stations(0), [0.0, 1.0, 2.5, 5.0, 6.0, 7.5, 10.0]);
        let structure = Structure::new(&two);
        let at: Vec<f64> = structure.masses().map(|(_, node)| structure.nodes()[node][0]).collect();
        assert_eq!(at, [1.0, 6.0]);
        let one = with_masses(&[6.0, 6.0 + 0.5 * SAME_STATION * beam.length]);
        assert_eq!(one.stations(0), [0.0, 2.5, 5.0, 6.0, 7.5, 10.0]);
    }

    #[test]
    fn right_angle_chain_geometry() {
        let beams = [
            Beam { length: 10.0, angle: 0.0, elements: 4, material: Material::PAPER },
            Beam { length: 1.0, angle: -std::f64::consts::FRAC_PI_2, elements: 2, material: Material::PAPER },
        ];
        let s = Structure::chain(&beams);
        assert_eq!(s.dofs(), 18);
        assert_eq!(s.half_bandwidth(), 5);
        assert_eq!(s.element_dofs(0), [None, None, None, Some(0), Some(1), Some(2)]);
        assert_eq!(s.element_dofs(4), [Some(9), Some(10), Some(11), Some(12), Some(13), Some(14)]);
        let ends: Vec<Option<usize>> = s.output_points().iter().map(|p| s.node_dofs(p.node)).collect();
        assert_eq!(ends, [Some(9), Some(15)]);
        let last = s.elements()[5];
        let tip = last.position(last.length);
        assert!((tip[0] - 10.0).abs() < 1e-12 && (tip[1] + 1.0).abs() < 1e-12);
        assert!((s.total_mass() - 13.2).abs() < 1e-12);
        let names: Vec<&str> = s.output_points().iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["beam1_end", "beam2_end"]);
    }

    /// The band is the widest element's DOF span: 2 (one node's three DOFs) where no element
    /// has two free nodes, as in a cantilever of one element.
    #[test]
    fn one_clamped_element_has_the_band_of_its_free_node() {
        let beam = Beam { length: 2.0, angle: 0.0, elements: 1, material: Material::PAPER };
        let s = Structure::chain(&[beam]);
        assert_eq!((s.dofs(), s.half_bandwidth()), (3, 2));
        assert_eq!(Structure::chain(&[Beam { elements: 2, ..beam }]).half_bandwidth(), 5);
    }

    /// A T at the end of an arm at hub radius 2 m, a mass inside the left branch (splitting an
    /// element) and one at the right branch's end.
    #[test]
    fn tree_with_offset_root_and_masses() {
        let beam = |length: f64, angle_deg: f64, elements| Beam {
            length,
            angle: angle_deg.to_radians(),
            elements,
            material: Material::PAPER,
        };
        let layout = Layout {
            beams: vec![beam(6.0, 0.0, 3), beam(2.0, 90.0, 2), beam(1.0, -90.0, 1)],
            mounts: vec![Mount::Hub { root: [2.0, 0.0] }, Mount::Beam(0), Mount::Beam(0)],
            names: vec!["arm".into(), "left".into(), "right".into()],
            masses: vec![
                PointMass { beam: 1, s: 0.5, mass: 1.0, inertia: 0.0 },
                PointMass { beam: 2, s: 1.0, mass: 2.0, inertia: 0.1 },
            ],
        };
        assert_eq!(layout.element_count(), 7);
        let s = Structure::new(&layout);
        assert_eq!(s.dofs(), 21);
        // Nodes: 0 clamped at (2, 0); 1..3 the arm; 4..6 the left branch (its root is node 3);
        // 7 the right branch's end. Left and right both start at the arm's end, free node 2.
        assert_eq!(s.element_nodes(3), [3, 4]);
        assert_eq!(s.element_nodes(6), [3, 7]);
        assert_eq!(s.element_dofs(6)[0], Some(6));
        assert_eq!(s.element_dofs(6)[3], Some(18));
        assert_eq!(s.half_bandwidth(), 14);
        let end = s.nodes()[7];
        assert!((end[0] - 8.0).abs() < 1e-12 && (end[1] + 1.0).abs() < 1e-12);
        assert!((s.elements()[3].length - 0.5).abs() < 1e-12 && (s.elements()[4].length - 0.5).abs() < 1e-12);
        let names: Vec<&str> = s.output_points().iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["arm_end", "left_end", "right_end", "left_mass1"]);
        assert_eq!(s.output_points()[3].node, 4);
        assert!((layout.reach() - 8.0f64.hypot(2.0)).abs() < 1e-12);
        assert!((s.total_mass() - (1.2 * 9.0 + 3.0)).abs() < 1e-12);
    }
}
