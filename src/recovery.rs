//! From coordinates to what a user reads: the elastic displacement of each beam end, along that
//! beam's own transverse axis b2 (`_v`) and axis b1 (`_u`), in the rotating hub frame
//! (model.md, "Output quantity").

use crate::structure::Structure;

/// The beam ends written to the CSVs.
#[derive(Clone, Debug)]
pub struct OutputPoints {
    /// `beam1_end`, `beam2_end`, ...
    names: Vec<String>,
    /// (u, v) hub-frame DOFs of each end.
    dofs: Vec<[usize; 2]>,
    /// (cos, sin) of each beam's angle.
    axes: Vec<[f64; 2]>,
}

impl OutputPoints {
    /// The free end of every beam of the chain.
    pub fn beam_ends(structure: &Structure) -> Self {
        let beams = structure.beams();
        Self {
            names: (1..=beams.len()).map(|k| format!("beam{k}_end")).collect(),
            dofs: (0..beams.len()).map(|k| structure.beam_end_dofs(k)).collect(),
            axes: beams.iter().map(|b| [b.angle.cos(), b.angle.sin()]).collect(),
        }
    }

    /// Point names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The CSV header after `t`: `beam1_end_v, beam1_end_u, ...`.
    pub fn columns(&self) -> Vec<String> {
        self.names.iter().flat_map(|n| [format!("{n}_v"), format!("{n}_u")]).collect()
    }

    /// Values per sample row (two per point).
    pub fn width(&self) -> usize {
        2 * self.names.len()
    }

    /// Linear recovery: rotate each end's hub-frame displacement (U, V) into its beam's axes,
    /// `v = -sin(theta) U + cos(theta) V`, `u = cos(theta) U + sin(theta) V`.
    pub fn recover(&self, q: &[f64], out: &mut [f64]) {
        for (k, (dofs, [c, s])) in self.dofs.iter().zip(&self.axes).enumerate() {
            let (u_hub, v_hub) = (q[dofs[0]], q[dofs[1]]);
            out[2 * k] = -s * u_hub + c * v_hub;
            out[2 * k + 1] = c * u_hub + s * v_hub;
        }
    }
}
