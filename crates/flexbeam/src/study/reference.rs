//! The geometrically nonlinear reference that `compare accuracy` measures every cheaper model
//! against: the nonlinear model on a fine mesh at steps halving from twice the scenario's,
//! Richardson-extrapolated in the step, with its own error estimated from the runs it is made of.

use std::time::Instant;

use crate::analysis::simulation::{max_lateral_difference, FullModel, Response, SimulationError, Status};
use crate::model::scenario::Scenario;
use crate::study::richardson::Convergence;

/// Element size of the nonlinear reference: 0.25 m converges it to about 0.03 % of the peak
/// against the Exudyn references (measured; 0.5 m gives 0.1 %).
pub(crate) const REFERENCE_ELEMENT_LENGTH: f64 = 0.25;

/// The reference's mesh error credited third order in the element size: the cubic elements
/// converge at 3.3 to 3.9 (docs/validation.md; 3.8 from 0.5 to 0.25 m in this module's test),
/// so that a fifteenth of the difference (h^4) fell short of the error there.
const MESH: Convergence = Convergence { order: 3 };

/// The most halvings of the reference's step or element size after its first runs.
const MAX_REFINEMENTS: usize = 2;

/// The nonlinear reference at one point `k`, with its estimated error.
pub(crate) struct Reference {
    /// Its finest run's scenario (mesh and step).
    pub scenario: Scenario,
    /// The extrapolation of its two finest runs, or its finest run where it is not extrapolated.
    pub response: Response,
    /// Wall-clock of making it (all its runs, on every core), s.
    pub time_s: f64,
    /// The nonlinear runs it took.
    pub runs: usize,
    pub estimate: Estimate,
}

/// The reference's estimated error at the study's point, m: its step's and its mesh's (a
/// seventh of its difference to the reference on half the elements, [`MESH`]); NaN where a
/// companion run was not possible.
#[derive(Clone, Copy, Debug)]
pub struct Estimate {
    pub dt_m: f64,
    pub mesh_m: f64,
    /// Richardson-extrapolated from its two finest steps, its step's error then the change of the
    /// extrapolation from the pair one halving coarser; false: its finest run, the step's error
    /// a third of its difference to the run at twice the step.
    pub extrapolated: bool,
    /// How many times the reference was refined to bring the estimate below its target.
    pub refinements: usize,
}

impl Estimate {
    /// The sum of the two, m.
    pub fn total_m(&self) -> f64 {
        self.dt_m + self.mesh_m
    }
}

/// The nonlinear model of `s` run, and its wall time (build and integration), s.
pub(crate) fn nonlinear_run(s: &Scenario) -> Result<(Response, f64), SimulationError> {
    let start = Instant::now();
    let r = crate::analysis::simulation::simulate_nonlinear(s, &FullModel::build(s)?, &mut |_| {});
    Ok((r, start.elapsed().as_secs_f64()))
}

/// Largest |a - b| of the lateral deflection at point k over the run, m (infinite when either
/// did not run to the end).
pub(crate) fn largest_difference(a: &Response, b: &Response, k: usize) -> f64 {
    if a.status != Status::Ok || b.status != Status::Ok || a.rows.len() != b.rows.len() {
        return f64::INFINITY;
    }
    max_lateral_difference(a, b)[k]
}

/// Richardson's extrapolation of every sample of two runs of a second-order scheme at h and
/// h/2: `r_h/2 + (r_h/2 - r_h) / 3`. None unless both ran to the end.
fn extrapolated(coarse: &Response, fine: &Response) -> Option<Response> {
    if coarse.status != Status::Ok || fine.status != Status::Ok || coarse.rows.len() != fine.rows.len() {
        return None;
    }
    let blend =
        |f: &mut [f64], c: &[f64]| f.iter_mut().zip(c).for_each(|(f, c)| *f = Convergence::TIME.extrapolate(*c, *f));
    let mut r = fine.clone();
    r.rows.iter_mut().zip(&coarse.rows).for_each(|(f, c)| blend(f, c));
    r.loads.iter_mut().zip(&coarse.loads).for_each(|(f, c)| blend(f, c));
    r.hub.iter_mut().zip(&coarse.hub).for_each(|(f, c)| blend(f, c));
    r.shape = None;
    Some(r)
}

/// The nonlinear model on one mesh at steps halving from the coarsest (`runs[0]`).
struct Steps {
    runs: Vec<(Scenario, Response)>,
}

impl Steps {
    /// Sorted by step, coarsest first.
    fn new(mut runs: Vec<(Scenario, Response)>) -> Steps {
        runs.sort_by(|a, b| b.0.simulation.dt.total_cmp(&a.0.simulation.dt));
        Steps { runs }
    }

    fn finest(&self) -> &(Scenario, Response) {
        self.runs.last().expect("at least one run")
    }

    /// The extrapolation of the two finest runs, or the finest run; None where there are too few.
    fn combined(&self, extrapolate: bool) -> Option<Response> {
        match (extrapolate, self.runs.len()) {
            (true, n @ 2..) => extrapolated(&self.runs[n - 2].1, &self.runs[n - 1].1),
            (false, n @ 1..) => Some(self.runs[n - 1].1.clone()),
            _ => None,
        }
    }

    /// The extrapolation of the two finest runs where it can be trusted, or the finest run, with
    /// its step's estimated error at point k, m, and whether it is extrapolated.
    ///
    /// The extrapolation is trusted where the three finest runs are second order in their step:
    /// their two differences fall by 3 to 8 (4 is the scheme's order; below 3 the runs are not in
    /// their asymptotic range, above 8 the differences cancel by chance). Its error is then taken
    /// as its whole change from the extrapolation of the pair one halving coarser, which bounds it
    /// wherever the extrapolation's error at least halves with the step.
    fn best(&self, k: usize) -> (Response, f64, bool) {
        let n = self.runs.len();
        let fine = &self.finest().1;
        if n < 3 {
            return (fine.clone(), f64::NAN, false);
        }
        let difference = |i: usize| largest_difference(&self.runs[i - 1].1, &self.runs[i].1, k);
        let (d_coarse, d_fine) = (difference(n - 2), difference(n - 1));
        let pair = |i: usize| extrapolated(&self.runs[i - 1].1, &self.runs[i].1);
        match (second_order(d_coarse, d_fine), pair(n - 1), pair(n - 2)) {
            (true, Some(best), Some(previous)) => {
                let change = largest_difference(&best, &previous, k);
                (best, change, true)
            }
            _ => (fine.clone(), Convergence::TIME.fine_error(d_fine), false),
        }
    }
}

/// Whether two successive differences of runs halving their step fall as a second-order
/// scheme's in its asymptotic range: by 3 to 8 (4 exactly; see [`Steps::best`]).
fn second_order(d_coarse: f64, d_fine: f64) -> bool {
    d_fine.is_finite() && (3.0..=8.0).contains(&(d_coarse / d_fine))
}

/// Runs the nonlinear model on each of `scenarios` on two cores at once, the longest first each
/// to the core with less to do (its cost taken as steps times elements).
fn run_on_two(scenarios: Vec<Scenario>) -> Result<Vec<(Scenario, Response)>, SimulationError> {
    let cost =
        |s: &Scenario| s.simulation.steps as f64 * s.layout.beams.iter().map(|b| b.elements).sum::<usize>() as f64;
    let mut sorted = scenarios;
    sorted.sort_by(|a, b| cost(b).total_cmp(&cost(a)));
    let (mut one, mut other, mut loads) = (Vec::new(), Vec::new(), [0.0, 0.0]);
    for s in sorted {
        let lighter = usize::from(loads[1] < loads[0]);
        loads[lighter] += cost(&s);
        if lighter == 0 { &mut one } else { &mut other }.push(s);
    }
    let run = |list: Vec<Scenario>| -> Result<Vec<(Scenario, Response)>, SimulationError> {
        list.into_iter().map(|s| nonlinear_run(&s).map(|(r, _)| (s, r))).collect()
    };
    let (one, other) = rayon::join(|| run(one), || run(other));
    Ok(one?.into_iter().chain(other?).collect())
}

/// The mesh's share of the error of `fine` against `coarse` (half its elements), at point k, m:
/// a seventh of their difference ([`MESH`]), both taken the same way (extrapolated or not).
fn mesh_error(coarse: &Steps, fine: &Steps, extrapolated: bool, k: usize) -> f64 {
    match (coarse.combined(extrapolated), fine.combined(extrapolated)) {
        (Some(c), Some(f)) => MESH.fine_error(largest_difference(&c, &f, k)),
        _ => f64::NAN,
    }
}

/// The reference: the nonlinear model at a fixed step on the finer of the scenario's mesh and
/// 0.25 m elements (beam 1), at twice, once and half the scenario's step (once, half and a
/// quarter where twice it does not divide the run), extrapolated from the two finest
/// ([`Steps::best`]); its mesh's error from the same two finest steps on half the elements.
/// Then, while the estimate is above `target` (relative to the peak), its larger source halved,
/// at most twice.
pub(crate) fn reference(
    base: &Scenario,
    target: impl Fn(&Response, usize) -> f64,
) -> Result<Reference, SimulationError> {
    let start = Instant::now();
    // At least two elements, so that the mesh's error has a half mesh to come from.
    let elements = ((base.layout.beams[0].length / REFERENCE_ELEMENT_LENGTH).ceil() as usize)
        .max(base.layout.beams[0].elements)
        .max(2);
    let fixed = base.with_fixed_step();
    let at = |s: &Scenario, dt: f64| s.with_dt(dt, "simulation.dt").ok();
    let dt = base.simulation.dt;
    let coarsest = if at(&fixed, 2.0 * dt).is_some() { 2.0 * dt } else { dt };
    let levels = [coarsest, coarsest / 2.0, coarsest / 4.0];
    let fine = fixed.with_mesh(elements);
    let half = fixed.with_mesh(elements / 2);
    let fine_runs: Vec<Scenario> = levels.iter().filter_map(|&h| at(&fine, h)).collect();
    let half_runs: Vec<Scenario> = levels[1..].iter().filter_map(|&h| at(&half, h)).collect();
    let mut runs = fine_runs.len() + half_runs.len();
    let all = run_on_two(fine_runs.into_iter().chain(half_runs).collect())?;
    let (fine_all, half_all) = all.into_iter().partition(|(s, _)| s.layout.beams[0].elements == elements);
    let (mut steps, half_steps) = (Steps::new(fine_all), Steps::new(half_all));
    let k = steps.finest().1.main_point();
    let (mut response, dt_m, extrapolated) = steps.best(k);
    let mesh_m = mesh_error(&half_steps, &steps, extrapolated, k);
    let mut e = Estimate { dt_m, mesh_m, extrapolated, refinements: 0 };
    while e.refinements < MAX_REFINEMENTS {
        let (total, budget) = (e.total_m(), target(&response, k) * response.peak_lateral(k));
        if !total.is_finite() || total <= budget {
            break;
        }
        if e.dt_m >= e.mesh_m {
            let (finest, _) = steps.finest();
            let Some(finer) = at(finest, finest.simulation.dt / 2.0) else { break };
            let (r, _) = nonlinear_run(&finer)?;
            steps.runs.push((finer, r));
            runs += 1;
            (response, e.dt_m, e.extrapolated) = steps.best(k);
        } else {
            // The three finest steps on twice the elements.
            let from = steps.runs.len().saturating_sub(3);
            let finer: Vec<Scenario> =
                steps.runs[from..].iter().map(|(s, _)| s.with_mesh(2 * s.layout.beams[0].elements)).collect();
            runs += finer.len();
            let finer = Steps::new(run_on_two(finer)?);
            (response, e.dt_m, e.extrapolated) = finer.best(k);
            e.mesh_m = mesh_error(&steps, &finer, e.extrapolated, k);
            steps = finer;
        }
        e.refinements += 1;
    }
    Ok(Reference {
        scenario: steps.finest().0.clone(),
        response,
        time_s: start.elapsed().as_secs_f64(),
        runs,
        estimate: e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::simulation::Divergence;

    #[test]
    fn only_differences_falling_near_fourfold_are_second_order() {
        assert!(second_order(4.0, 1.0) && second_order(3.0, 1.0) && second_order(8.0, 1.0));
        assert!(!second_order(2.9, 1.0) && !second_order(8.1, 1.0));
        assert!(!second_order(4.0, f64::INFINITY) && !second_order(0.0, 0.0));
    }

    /// Three runs whose deflection at the point is `(1 + 1e-3 e_i) v` (v that of one real run):
    /// with e = 16, 4, 1 the extrapolation is v, its change 0; with e = 4, 2, 1 (first order) the
    /// finest is kept, its error a third of the last difference.
    #[test]
    fn the_best_is_extrapolated_only_from_runs_converging_at_second_order() {
        let (base, _) = nonlinear_run(&offset_beam(1e-2)).unwrap();
        let scenario = offset_beam(1e-2);
        let runs = |e: [f64; 3]| {
            Steps::new(
                e.iter()
                    .enumerate()
                    .map(|(i, e)| {
                        let mut r = base.clone();
                        r.rows.iter_mut().for_each(|row| row[0] *= 1.0 + 1e-3 * e);
                        (scenario.with_dt(1e-2 / f64::from(1 << i), "dt").unwrap(), r)
                    })
                    .collect(),
            )
        };
        let peak = base.peak_lateral(0);
        let (best, change, extrapolated) = runs([16.0, 4.0, 1.0]).best(0);
        assert!(extrapolated && change < 1e-15 * peak, "{change:e}");
        assert!(largest_difference(&best, &base, 0) < 1e-15 * peak);
        let (best, estimate, extrapolated) = runs([4.0, 2.0, 1.0]).best(0);
        assert!(!extrapolated);
        let near = |x: f64, y: f64| (x / y - 1.0).abs() < 1e-9;
        assert!(near(largest_difference(&best, &base, 0), 1e-3 * peak));
        assert!(near(estimate, 1e-3 * peak / 3.0), "{estimate:e}");
    }

    /// A run cut short, or of another length, has no difference to another and no extrapolation.
    #[test]
    fn only_runs_to_the_end_are_compared_or_extrapolated() {
        let (r, _) = nonlinear_run(&offset_beam(1e-2)).unwrap();
        assert!(largest_difference(&r, &r, 0) == 0.0 && extrapolated(&r, &r).is_some());
        let mut short = r.clone();
        short.rows.pop();
        let mut stopped = r.clone();
        stopped.status = Status::Diverged { t: 1.0, reason: Divergence::Unbounded, cause: String::new() };
        for cut in [&short, &stopped] {
            for (a, b) in [(cut, &r), (&r, cut)] {
                assert_eq!(largest_difference(a, b, 0), f64::INFINITY);
                assert!(extrapolated(a, b).is_none());
            }
        }
    }

    /// A 2 m beam rooted 0.5 m off the hub centre at 30 deg to the radius, spun up to 6 rad/s in
    /// 1 s, at step `dt`, sampled every 0.02 s.
    fn offset_beam(dt: f64) -> Scenario {
        let text = format!(
            "[[beam]]\nlength = 2.0\nroot = [0.5, 0.0]\nangle_deg = 30.0\nelements = 2\n\
             [motion]\nprofile = \"spin-up\"\nomega_s = 6.0\nt_s = 1.0\n\
             [simulation]\nt_end = 2.0\ndt = {dt:e}\nmodels = [\"nonlinear\"]\n[output]\nsample_dt = 0.02\n"
        );
        Scenario::from_toml(&text, "r.toml".as_ref(), "r").unwrap()
    }

    /// At a step fine enough that the mesh's share becomes the larger, the reference runs its
    /// three finest steps again on twice the elements, and its mesh estimate (8 against 16
    /// elements) bounds the change to 32 (taken at third order too).
    #[test]
    fn a_reference_whose_mesh_is_its_larger_error_refines_the_mesh() {
        let r = reference(&offset_beam(1e-4), |_, _| 1e-12).unwrap();
        let e = r.estimate;
        assert!(e.extrapolated && e.mesh_m > e.dt_m, "{e:?}");
        // Measured: the step halved first (2.5e-5), then the mesh doubled.
        assert_eq!((e.refinements, r.scenario.layout.beams[0].elements, r.scenario.simulation.dt), (2, 16, 2.5e-5));
        assert_eq!(r.runs, 5 + 1 + 3, "the first five, one finer step, three on the finer mesh");
        let k = r.response.main_point();
        let finer = Steps::new(
            [5e-5, 2.5e-5]
                .iter()
                .map(|&h| r.scenario.with_mesh(32).with_dt(h, "dt").unwrap())
                .map(|s| (s.clone(), nonlinear_run(&s).unwrap().0))
                .collect(),
        );
        let mesh_error = MESH.coarse_error(largest_difference(&r.response, &finer.combined(true).unwrap(), k));
        assert!(mesh_error <= e.mesh_m, "mesh: {mesh_error:e} m against its estimate {:e} m", e.mesh_m);
    }

    /// On the offset beam at 2e-3 s, the reference's estimates bound its true errors,
    /// taken against the same mesh at a sixteenth of its finest step (whose own step error is
    /// 1/256 of the finest run's) and against twice its elements extrapolated the same way.
    #[test]
    fn the_extrapolated_reference_is_within_its_estimate() {
        // Within a loose target (1 % of the peak) its first five runs serve; held to half their
        // estimate, one halving of the step.
        let loose = reference(&offset_beam(2e-3), |_, _| 1e-2).unwrap();
        assert_eq!((loose.estimate.refinements, loose.runs, loose.scenario.simulation.dt), (0, 5, 1e-3));
        let half = 0.5 * loose.estimate.total_m() / loose.response.peak_lateral(loose.response.main_point());
        let once = reference(&offset_beam(2e-3), move |_, _| half).unwrap();
        assert_eq!((once.estimate.refinements, once.runs, once.scenario.simulation.dt), (1, 6, 5e-4));
        let r = reference(&offset_beam(2e-3), |_, _| 1e-12).unwrap();
        let e = r.estimate;
        assert!(e.extrapolated, "{e:?}");
        // Refined twice, in the step (its larger share): from twice 2e-3 down to 2.5e-4.
        assert_eq!((e.refinements, r.scenario.simulation.dt, r.scenario.layout.beams[0].elements), (2, 2.5e-4, 8));
        let k = r.response.main_point();
        let plain = |s: &Scenario| nonlinear_run(s).unwrap().0;
        let converged = plain(&r.scenario.with_dt(2.5e-4 / 16.0, "dt").unwrap());
        let finest = plain(&r.scenario);
        let dt_error = largest_difference(&r.response, &converged, k);
        assert!(dt_error <= e.dt_m, "step: {dt_error:e} m against its estimate {:e} m", e.dt_m);
        // And not far above it (measured 3.7 times: one halving coarser would be some 8 times more).
        assert!(e.dt_m < 6.0 * dt_error, "step: its estimate {:e} m, {dt_error:e} m off", e.dt_m);
        // The extrapolation pays: a tenth of the finest run's own step error at most.
        let finest_error = largest_difference(&finest, &converged, k);
        assert!(dt_error < 0.1 * finest_error, "{dt_error:e} m against the finest run's {finest_error:e} m");
        let twice = Steps::new(
            [5e-4, 2.5e-4]
                .iter()
                .map(|&h| r.scenario.with_mesh(16).with_dt(h, "dt").unwrap())
                .map(|s| (s.clone(), plain(&s)))
                .collect(),
        );
        // The error left at 16 elements taken at third order too: an eighth of the one at 8.
        let mesh_error = MESH.coarse_error(largest_difference(&r.response, &twice.combined(true).unwrap(), k));
        assert!(mesh_error <= e.mesh_m, "mesh: {mesh_error:e} m against its estimate {:e} m", e.mesh_m);
    }
}
