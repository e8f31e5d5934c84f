//! From coordinates to what a user reads: the elastic displacement of each beam end, along that
//! beam's own (undeformed) transverse axis b2 (`_v`) and axis b1 (`_u`), in the rotating hub
//! frame (docs/design.md, "Output recovery").
//!
//! Two recoveries of the same solution:
//! - [`Recovery::Linear`]: the nodal displacement rotated into the beam's axes, as in the paper;
//! - [`Recovery::SecondOrder`] (default): positions rebuilt by walking the structure from the hub and
//!   integrating the rotated, stretched tangent of every element (issue 8). It keeps the
//!   foreshortening that moves the end of beam 1 along its axis and, at an angled joint, across
//!   the outboard beam.

use nalgebra::Vector6;

use crate::fe::element::ChordRule;
use crate::model::scenario::Recovery;
use crate::model::structure::Structure;

/// The deformed structure at some samples: every node's displacement in the hub frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shape {
    /// s.
    pub times: Vec<f64>,
    /// Per frame, per node (the structure's numbering, clamped nodes included): the
    /// displacement `(U, V)` along the hub axes a1, a2, m.
    pub frames: Vec<Vec<[f64; 2]>>,
}

impl Shape {
    /// Records the frame at sample `index` (counted from 0 at t = 0) when it is every
    /// `every`-th; `frame` is only evaluated then.
    pub fn record(&mut self, index: usize, every: usize, t: f64, frame: impl FnOnce() -> Vec<[f64; 2]>) {
        if index.is_multiple_of(every) {
            self.times.push(t);
            self.frames.push(frame());
        }
    }

    /// The largest displacement of any node in any frame, m.
    pub fn largest(&self) -> f64 {
        self.frames.iter().flatten().fold(0.0_f64, |m, d| m.max(d[0].hypot(d[1])))
    }
}

/// The points written to the CSVs (beam ends and point masses), and how to compute them.
#[derive(Clone, Debug)]
pub struct OutputPoints {
    recovery: Recovery,
    /// `beam1_end`, `beam2_end`, ..., then `<beam>_mass<k>`.
    names: Vec<String>,
    /// Each point's node.
    nodes: Vec<usize>,
    /// (cos, sin) of each point's beam angle.
    axes: Vec<[f64; 2]>,
    /// The first DOF of each node, `None` where clamped.
    node_dofs: Vec<Option<usize>>,
    /// Undeformed node positions, m.
    positions: Vec<[f64; 2]>,
    /// Every element with its nodes, global DOFs and second-order kinematics, each after the
    /// element holding its inboard node.
    elements: Vec<([usize; 2], [Option<usize>; 6], ChordRule)>,
}

impl OutputPoints {
    /// The structure's output points: every beam's free end, then the point masses inside beams.
    pub fn beam_ends(structure: &Structure, recovery: Recovery) -> Self {
        let points = structure.output_points();
        Self {
            recovery,
            names: points.iter().map(|p| p.name.clone()).collect(),
            nodes: points.iter().map(|p| p.node).collect(),
            axes: points.iter().map(|p| structure.beams()[p.beam].angle).map(|a| [a.cos(), a.sin()]).collect(),
            node_dofs: (0..structure.nodes().len()).map(|n| structure.node_dofs(n)).collect(),
            positions: structure.nodes().to_vec(),
            elements: structure
                .elements()
                .iter()
                .enumerate()
                .map(|(e, el)| (structure.element_nodes(e), structure.element_dofs(e), el.chord_rule()))
                .collect(),
        }
    }

    /// Point names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Values per sample row (two per point).
    pub fn width(&self) -> usize {
        2 * self.names.len()
    }

    /// Writes `[<point>_v, <point>_u, ...]` for full-model DOFs `q` into `out`.
    pub fn recover(&self, q: &[f64], out: &mut [f64]) {
        match self.recovery {
            Recovery::Linear => {
                for (k, &node) in self.nodes.iter().enumerate() {
                    let d = self.node_dofs[node].expect("output points are free nodes");
                    self.write_point(k, [q[d], q[d + 1]], out);
                }
            }
            Recovery::SecondOrder => {
                let r = self.deformed_positions(q);
                for (k, &node) in self.nodes.iter().enumerate() {
                    let r0 = self.positions[node];
                    self.write_point(k, [r[node][0] - r0[0], r[node][1] - r0[1]], out);
                }
            }
        }
    }

    /// Bounds on each point's lateral displacement, `v = -sin(a) U + cos(a) V` in its beam's
    /// axes, from bounds `e` on the full-model DOFs: `|sin a| e_U + |cos a| e_V` (0 at a
    /// clamped node).
    pub fn lateral_bounds(&self, e: &[f64]) -> Vec<f64> {
        self.nodes
            .iter()
            .zip(&self.axes)
            .map(|(&node, [cos, sin])| self.node_dofs[node].map_or(0.0, |d| sin.abs() * e[d] + cos.abs() * e[d + 1]))
            .collect()
    }

    /// Every node's displacement `(U, V)` in hub axes for full-model DOFs `q`, by this recovery
    /// (clamped nodes: zero).
    pub(crate) fn node_displacements(&self, q: &[f64]) -> Vec<[f64; 2]> {
        match self.recovery {
            Recovery::Linear => self.node_dofs.iter().map(|d| d.map_or([0.0, 0.0], |d| [q[d], q[d + 1]])).collect(),
            Recovery::SecondOrder => self
                .deformed_positions(q)
                .iter()
                .zip(&self.positions)
                .map(|(r, r0)| [r[0] - r0[0], r[1] - r0[1]])
                .collect(),
        }
    }

    /// Deformed node positions, walking every element outwards from the clamped nodes, which
    /// stay where they are in the hub frame: `r_b = r_a + chord`.
    fn deformed_positions(&self, q: &[f64]) -> Vec<[f64; 2]> {
        let mut r = self.positions.clone();
        for ([a, b], dofs, rule) in &self.elements {
            let d = Vector6::from_fn(|k, _| dofs[k].map_or(0.0, |i| q[i]));
            let chord = rule.chord(&d);
            r[*b] = [r[*a][0] + chord[0], r[*a][1] + chord[1]];
        }
        r
    }

    /// Rotates point k's hub-frame displacement `(U, V)` into its beam's axes:
    /// `v = -sin(theta) U + cos(theta) V`, `u = cos(theta) U + sin(theta) V`.
    fn write_point(&self, k: usize, [u_hub, v_hub]: [f64; 2], out: &mut [f64]) {
        let [c, s] = self.axes[k];
        out[2 * k] = -s * u_hub + c * v_hub;
        out[2 * k + 1] = c * u_hub + s * v_hub;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::structure::Beam;
    use crate::model::structure::Material;

    /// The largest displacement is the longest `(U, V)` of any node in any frame, whatever the
    /// signs: here (-3, -4) m in the first frame, 5 m, beside (1, 0) and (0, -2) in the second.
    /// (The report's and the figure's magnification is chosen from it.)
    #[test]
    fn largest_is_the_longest_displacement_of_any_node_in_any_frame() {
        let mut shape = Shape::default();
        shape.record(0, 1, 0.0, || vec![[0.0, 0.0], [-3.0, -4.0]]);
        shape.record(1, 1, 0.1, || vec![[1.0, 0.0], [0.0, -2.0]]);
        assert_eq!(shape.largest(), 5.0);
        assert_eq!(Shape::default().largest(), 0.0, "no frame, no displacement");
    }

    /// A constant-curvature field v = c x^2, u = 0 (exact in the Hermite interpolation): the
    /// tangent turns by psi = 2 c x, so the end sits at (sin(2cL) / 2c, (1 - cos(2cL)) / 2c) in
    /// the beam's axes; the linear recovery gives (0, c L^2).
    #[test]
    fn constant_curvature_positions_are_exact() {
        let (l, c, angle) = (3.0_f64, 0.05_f64, 30f64.to_radians());
        let s = Structure::chain(&[Beam { length: l, angle, elements: 6, material: Material::PAPER }]);
        let (cs, sn) = (angle.cos(), angle.sin());
        let mut q = vec![0.0; s.dofs()];
        for node in 1..=6 {
            let x = l * node as f64 / 6.0;
            let v = c * x * x;
            let base = 3 * (node - 1);
            q[base] = -sn * v;
            q[base + 1] = cs * v;
            q[base + 2] = 2.0 * c * x;
        }
        let mut out = [0.0; 2];
        OutputPoints::beam_ends(&s, Recovery::SecondOrder).recover(&q, &mut out);
        let k = 2.0 * c;
        let (u_exact, v_exact) = ((k * l).sin() / k - l, (1.0 - (k * l).cos()) / k);
        // 2-point Gauss of cos/sin of a linear angle (slope change 0.05 rad per 0.5 m element):
        // error about l^5 k^4 / 4320 = 7e-10 m per element.
        assert!((out[0] - v_exact).abs() < 1e-8 && (out[1] - u_exact).abs() < 1e-8, "{out:?}");
        // Foreshortening to leading order: -1/2 int v'^2 = -(2/3) c^2 L^3.
        assert!((out[1] + 2.0 / 3.0 * c * c * l.powi(3)).abs() < 0.05 * out[1].abs());
        OutputPoints::beam_ends(&s, Recovery::Linear).recover(&q, &mut out);
        assert!((out[0] - c * l * l).abs() < 1e-14 && out[1].abs() < 1e-14);
        // The shape written for the animation and figures: every node's displacement in hub
        // axes, the same closed forms at x = L n / 6 turned by the beam angle (node 0 clamped).
        let to_hub = |[u, v]: [f64; 2]| [cs * u - sn * v, sn * u + cs * v];
        let linear = OutputPoints::beam_ends(&s, Recovery::Linear).node_displacements(&q);
        let second = OutputPoints::beam_ends(&s, Recovery::SecondOrder).node_displacements(&q);
        for node in 0..=6 {
            let x = l * node as f64 / 6.0;
            let cases = [
                (linear[node], to_hub([0.0, c * x * x]), 1e-14),
                (second[node], to_hub([(k * x).sin() / k - x, (1.0 - (k * x).cos()) / k]), 1e-8),
            ];
            for (got, exact, tolerance) in cases {
                assert!(
                    (got[0] - exact[0]).abs() < tolerance && (got[1] - exact[1]).abs() < tolerance,
                    "node {node}: {got:?} against {exact:?}"
                );
            }
        }
    }
}
