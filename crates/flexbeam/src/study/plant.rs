//! `flexbeam linearize`: the plant of a hub body as a state-space model, from the hub torque
//! (and a floating hub's force) to the hub's motion and the beam ends' deflections, at rest or
//! about a steady spin, in the full basis or a modal one whose size the user or the file's own
//! drive chooses.

use crate::analysis::simulation::{DampingUsed, FullModel, SimulationError};
use crate::analysis::statespace::{free_hub_state_space, steady_hub_state_space, StateSpace};
use crate::analysis::vibration::Hanging;
use crate::fe::assembly::{assemble, LinearSystem};
use crate::fe::stiffening::with_stiffening;
use crate::model::motion::HubDrive;
use crate::model::scenario::Scenario;
use crate::model::structure::Structure;
use nalgebra::DVector;

/// The basis a plant is written in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlantBasis {
    /// Every degree of freedom of the structure beside the hub's.
    Full,
    /// The rigid motions and this many flexible modes.
    Modes(usize),
    /// The fewest modes within `tolerance` ([`linearize_auto`]; None: an auto file's
    /// tolerance, else 1e-3).
    Auto { tolerance: Option<f64> },
}

/// `modes` as a user gives it (`--modes`, Python's `modes=`): a count or a name.
#[derive(Clone, Copy, Debug)]
pub enum ModesArg<'a> {
    Count(usize),
    Name(&'a str),
}

/// An argument of `linearize` that is not valid: its name (`modes`, `tolerance`, `omega`) and why.
#[derive(Debug, thiserror::Error)]
#[error("{argument}: {problem}")]
pub struct PlantArgumentError {
    pub argument: &'static str,
    pub problem: String,
}

/// What `linearize` is asked for: the spin to linearise about (rad/s) and the basis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantRequest {
    pub omega: f64,
    pub basis: PlantBasis,
}

impl PlantRequest {
    /// The request from the user's arguments, each checked: `omega` finite, `modes` a count or
    /// "auto" (none: the full basis), `tolerance` only with "auto", finite and positive.
    pub fn new(omega: f64, modes: Option<ModesArg>, tolerance: Option<f64>) -> Result<Self, PlantArgumentError> {
        let bad = |argument, problem: String| Err(PlantArgumentError { argument, problem });
        if !omega.is_finite() {
            return bad("omega", format!("must be a finite number of rad/s, got {omega}"));
        }
        let basis = match modes {
            None => PlantBasis::Full,
            Some(ModesArg::Count(k)) => PlantBasis::Modes(k),
            Some(ModesArg::Name("auto")) => PlantBasis::Auto { tolerance },
            Some(ModesArg::Name(name)) => match name.trim().parse::<usize>() {
                Ok(k) => PlantBasis::Modes(k),
                Err(_) => return bad("modes", format!("a number of modes or auto, got {name:?}")),
            },
        };
        match tolerance {
            Some(_) if !matches!(basis, PlantBasis::Auto { .. }) => bad("tolerance", "only with modes auto".to_owned()),
            Some(t) if !(t.is_finite() && t > 0.0) => bad("tolerance", format!("must be a positive number, got {t}")),
            _ => Ok(PlantRequest { omega, basis }),
        }
    }
}

/// A plant, with the choice of its modes where `auto` made it.
#[derive(Clone, Debug)]
pub struct Plant {
    pub model: StateSpace,
    pub choice: Option<ModesChoice>,
    /// The flexible modes beside the rigid motions (None: the full basis).
    pub modes: Option<usize>,
}

/// The plant `request` asks for: [`linearize`] in the full or a given basis (more modes than
/// the structure has: all it has, and `modes` says so), [`linearize_auto`] for `auto`.
pub fn plant(scenario: &Scenario, request: &PlantRequest) -> Result<Plant, SimulationError> {
    let omega = request.omega;
    match request.basis {
        PlantBasis::Full => Ok(Plant { model: linearize(scenario, omega, None)?, choice: None, modes: None }),
        PlantBasis::Modes(k) => {
            let k = k.min(scenario.dofs());
            Ok(Plant { model: linearize(scenario, omega, Some(k))?, choice: None, modes: Some(k) })
        }
        PlantBasis::Auto { tolerance } => {
            let (model, choice) = linearize_auto(scenario, omega, tolerance)?;
            Ok(Plant { model, modes: Some(choice.modes), choice: Some(choice) })
        }
    }
}

/// `flexbeam linearize`: the state-space model from the hub torque of a scenario's hub body at
/// rest, in the full basis or in that of the rigid rotation and `modes` flexible modes (about a
/// fixed pivot under gravity, held at its starting angle: [`steady_hub_state_space`]); or about
/// the steady spin `omega` (a fixed pivot, no gravity).
pub fn linearize(scenario: &Scenario, omega: f64, modes: Option<usize>) -> Result<StateSpace, SimulationError> {
    let Some(hub) = &scenario.hub else { return Err(SimulationError::NoHubBody) };
    if omega != 0.0 {
        let refused = if hub.floats() {
            Some("about a fixed pivot only (pivot = \"fixed\"): a free hub's centre is not steady in a spin")
        } else if scenario.motion.gravity != [0.0, 0.0] {
            Some("without gravity only: gravity turns in the frame of a spinning hub, so no state is steady")
        } else {
            None
        };
        if let Some(why) = refused {
            return Err(SimulationError::SpinningPlant(why));
        }
        let full = FullModel::build(scenario)?;
        return steady_hub_state_space(&full.system, &full.structure, hub.inertia, omega, None, modes);
    }
    let mass = hub.free_mass();
    let (structure, system) = at_rest(scenario)?;
    if let Some(hanging) = hanging(scenario, &structure, &system)? {
        return steady_hub_state_space(&system, &structure, hub.inertia, 0.0, Some(&hanging), modes);
    }
    Ok(free_hub_state_space(&system, &structure, hub.inertia, mass, modes)?)
}

/// The reduced plant `linearize --modes auto` chose: the fewest modes whose response to the
/// file's own drive stays within `tolerance` of the full plant's.
#[derive(Clone, Debug)]
pub struct ModesChoice {
    pub modes: usize,
    /// Its error: [`plant_error`].
    pub error: f64,
    /// Relative to each output group's peak ([`plant_error`]).
    pub tolerance: f64,
    /// Every count tried, with its error.
    pub tried: Vec<(usize, f64)>,
}

/// The plant of [`linearize`] on the fewest modes (1, 2, ...) whose response to the file's
/// drive (its torque steps or table, and a floating hub's force), over the run at its step and
/// from rest, stays within `tolerance` of the full plant's ([`plant_error`]; None: an `auto`
/// file's tolerance, else `auto`'s default 1e-3). About a spin the drive is read as a push on
/// the steady spin. A servo's file has no drive of its own.
pub fn linearize_auto(
    scenario: &Scenario,
    omega: f64,
    tolerance: Option<f64>,
) -> Result<(StateSpace, ModesChoice), SimulationError> {
    let Some(hub) = &scenario.hub else { return Err(SimulationError::NoHubBody) };
    if let HubDrive::Servo(_) = hub.drive {
        return Err(SimulationError::ModesAutoServo);
    }
    let full = linearize(scenario, omega, None)?;
    let drive = |t: f64| {
        let torque = match &hub.drive {
            HubDrive::Steps(steps) => HubDrive::steps_torque(steps, t),
            HubDrive::Table(spline) => spline.value(t),
            HubDrive::Servo(_) => unreachable!("refused above"),
        };
        let [fx, fy] = hub.force_at(t);
        if hub.floats() {
            vec![fx, fy, torque]
        } else {
            vec![torque]
        }
    };
    let (dt, steps, every) = (scenario.simulation.dt, scenario.simulation.steps, scenario.output.sample_every);
    // Over each step: the steps' torque held from its start (read at its middle, clear of the
    // switch at its start), a table's linear between its ends.
    let inputs: Vec<(Vec<f64>, Vec<f64>)> = (0..steps)
        .map(|k| {
            let (t0, t1) = (k as f64 * dt, (k + 1) as f64 * dt);
            match &hub.drive {
                HubDrive::Steps(_) => {
                    let u = drive(t0 + 0.5 * dt);
                    (u.clone(), u)
                }
                _ => (drive(t0), drive(t1)),
            }
        })
        .collect();
    let reference = full.response(dt, &inputs, every);
    let tolerance =
        tolerance.or(scenario.auto.as_ref().map(|a| a.tolerance)).unwrap_or(crate::model::defaults::TOLERANCE);
    let mut tried = Vec::new();
    let most = scenario.dofs();
    for modes in 1..most {
        let plant = linearize(scenario, omega, Some(modes))?;
        let error = plant_error(&full.outputs, &reference, &plant.response(dt, &inputs, every));
        tried.push((modes, error));
        if error <= tolerance {
            return Ok((plant, ModesChoice { modes, error, tolerance, tried }));
        }
    }
    // Every mode: the full plant in other coordinates.
    let plant = linearize(scenario, omega, Some(most))?;
    let error = plant_error(&full.outputs, &reference, &plant.response(dt, &inputs, every));
    tried.push((most, error));
    Ok((plant, ModesChoice { modes: most, error, tolerance, tried }))
}

/// The largest difference of `ours` from `full` (outputs named `names`, at the same samples):
/// the hub angle's over its peak, a floating hub centre's over its larger peak, and the beam ends'
/// lateral deflections over the largest of their peaks (`auto`'s tolerance).
pub fn plant_error(names: &[String], full: &[DVector<f64>], ours: &[DVector<f64>]) -> f64 {
    if ours.len() != full.len() || ours.iter().any(|y| y.iter().any(|v| !v.is_finite())) {
        return f64::INFINITY;
    }
    let groups: [&dyn Fn(&str) -> bool; 3] =
        [&|n| n == "hub_theta", &|n| n == "hub_x" || n == "hub_y", &|n| n.ends_with("_v")];
    let mut worst = 0.0_f64;
    for member in groups {
        let rows: Vec<usize> = (0..names.len()).filter(|&i| member(&names[i])).collect();
        let peak = full.iter().flat_map(|y| rows.iter().map(move |&i| y[i].abs())).fold(0.0, f64::max);
        if peak > 0.0 {
            let off = full.iter().zip(ours).flat_map(|(a, b)| rows.iter().map(move |&i| (a[i] - b[i]).abs()));
            worst = worst.max(off.fold(0.0, f64::max) / peak);
        }
    }
    worst
}

/// A hub body's structure and its system at rest, damped as the file says; stiffened under
/// gravity (its weight's axial load), not otherwise (nothing spins).
pub(crate) fn at_rest(scenario: &Scenario) -> Result<(Structure, LinearSystem), SimulationError> {
    let structure = Structure::new(&scenario.layout);
    let mut system = assemble(&structure);
    if scenario.motion.gravity != [0.0, 0.0] {
        system = with_stiffening(&structure, system).map_err(SimulationError::Stiffness)?;
    }
    let damping = scenario.damping.map(|d| DampingUsed::resolve(d, &system)).transpose()?;
    system.damping = damping.map(|d| d.rayleigh.matrix(&system));
    Ok((structure, system))
}

/// A hub about a fixed pivot under gravity, at rest ([`Hanging`]; None: a free hub, whose
/// motions relative to its free fall gravity does not act on, or no gravity).
pub(crate) fn hanging(
    scenario: &Scenario,
    structure: &Structure,
    system: &LinearSystem,
) -> Result<Option<Hanging>, SimulationError> {
    let gravity = scenario.motion.gravity;
    match &scenario.hub {
        Some(hub) if !hub.floats() && gravity != [0.0, 0.0] => {
            Ok(Some(Hanging::of(system, structure, gravity).map_err(SimulationError::Stiffness)?))
        }
        _ => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_is_checked_argument_by_argument() {
        let ok = |modes, tolerance| PlantRequest::new(0.5, modes, tolerance).map(|r| r.basis);
        assert_eq!(ok(None, None).unwrap(), PlantBasis::Full);
        assert_eq!(ok(Some(ModesArg::Count(4)), None).unwrap(), PlantBasis::Modes(4));
        assert_eq!(ok(Some(ModesArg::Name("6")), None).unwrap(), PlantBasis::Modes(6));
        let auto = ok(Some(ModesArg::Name("auto")), Some(1e-2)).unwrap();
        assert_eq!(auto, PlantBasis::Auto { tolerance: Some(1e-2) });
        assert_eq!(ok(Some(ModesArg::Name("auto")), None).unwrap(), PlantBasis::Auto { tolerance: None });
        let refused = |omega, modes, tolerance| PlantRequest::new(omega, modes, tolerance).unwrap_err().argument;
        assert_eq!(refused(f64::NAN, None, None), "omega");
        assert_eq!(refused(f64::INFINITY, Some(ModesArg::Count(2)), None), "omega");
        assert_eq!(refused(0.0, Some(ModesArg::Name("six")), None), "modes");
        assert_eq!(refused(0.0, Some(ModesArg::Count(3)), Some(1e-2)), "tolerance");
        assert_eq!(refused(0.0, None, Some(1e-2)), "tolerance");
        for t in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            assert_eq!(refused(0.0, Some(ModesArg::Name("auto")), Some(t)), "tolerance", "{t}");
        }
    }
}
