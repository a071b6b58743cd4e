//! A batched optimiser on the exact gradients (docs/model.md §13): each set of a plan is a
//! start; its via-points move to minimise a weighted sum of summary fields plus the smooth
//! penalties, under bounds, by PANOC (`optimization_engine`, projected L-BFGS with box and
//! simplex constraints) on every core.
//!
//! The problem ([`Objective`], [`Freedom`], [`Bounds`]), its variables (`variables.rs`: what
//! moves and the convex set it moves in) and the solver ([`Settings`], [`optimize_set`]) are
//! separate, as in optimization_engine and argmin.
//!
//! Variables: theta moves through the gaps between consecutive via-points, each at least
//! [`Bounds::min_gap`]; with the ends fixed the gaps keep their sum (a simplex), so theta stays
//! strictly increasing and the span, hence a closed loop's closure, is kept. phi and l move in
//! boxes: `[0, PHI_MAX]` and the arm's reach, narrowed to `start +- step` where a step is given.
//! A closed set keeps via-point n-1 equal to via-point 0.

mod variables;

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Result};
use crate::grad::{self, Field};
use crate::plan::{Plan, SetInput};
use crate::via::ViaPoints;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use rand::SeedableRng;
use rayon::prelude::*;
use std::cell::RefCell;
pub use variables::Variables;

/// What is minimised: `sum of weight * field`, plus `penalty` times the three penalties
/// (`reach_excess + phi_excess + limit_excess`).
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// `(field, weight)`.
    pub terms: Vec<(Field, f64)>,
    /// The penalties' weight.
    pub penalty: f64,
    /// How the limits (and the reach and phi range) are held.
    pub limits: LimitHandling,
}

/// How the penalties enter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LimitHandling {
    /// With the fixed weight [`Objective::penalty`]: a trade-off.
    #[default]
    Penalty,
    /// As constraints, by the quadratic penalty method: the weight grows tenfold, up to eleven
    /// times, until every penalty is below 1e-12 (optimization_engine's own penalty method
    /// squares its constraint mapping, which would make these squared excesses quartic). A
    /// mean penalty holds the peaks only in the limit: on the paper loop with Q2 <= 7 N m the
    /// limit ratio went from 1.29 to 1.000015 (tests/optimize.rs).
    Constraint,
}

impl Objective {
    /// Parses `field[:weight],...` (weight 1 where not given).
    pub fn parse(list: &str, penalty: f64, limits: LimitHandling) -> Result<Self> {
        let terms = list
            .split(',')
            .map(|t| {
                let (name, weight) = match t.split_once(':') {
                    Some((n, w)) => (n.trim(), w.trim().parse::<f64>().ok()),
                    None => (t.trim(), Some(1.0)),
                };
                match weight {
                    Some(w) if w.is_finite() => Ok((Field::from_name(name)?, w)),
                    _ => Err(bad(
                        "minimize",
                        format!("`{t}`: the weight is not a finite number"),
                    )),
                }
            })
            .collect::<Result<Vec<_>>>()?;
        if !(penalty.is_finite() && penalty >= 0.0) {
            return Err(bad("penalty", format!("{penalty} must be finite and >= 0")));
        }
        Ok(Objective {
            terms,
            penalty,
            limits,
        })
    }

    /// The fields whose gradients it takes: its terms', then the penalties.
    fn fields(&self) -> Vec<Field> {
        let mut f: Vec<Field> = self.terms.iter().map(|&(f, _)| f).collect();
        for p in [Field::ReachExcess, Field::PhiExcess, Field::LimitExcess] {
            if !f.contains(&p) {
                f.push(p);
            }
        }
        f
    }
}

fn bad(option: &'static str, message: String) -> GnomonError {
    InputError::BadOption { option, message }.into()
}

/// Which coordinates move.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Freedom {
    /// theta of the interior via-points.
    pub theta: bool,
    /// phi.
    pub phi: bool,
    /// l.
    pub l: bool,
    /// The first and last via-points move too (their phi and l; theta_0 and the span of an
    /// open set). Default: fixed.
    pub ends: bool,
    /// Single coordinates held at their start on top of the above (`--fix`): a via-point's
    /// theta, phi or l. A fixed interior theta splits the gaps into runs that keep their sums.
    pub fixed: Vec<Fix>,
}

/// Coordinates of one via-point held at their start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fix {
    /// The via-point (0-based; a closed set's last is its first).
    pub via_point: usize,
    /// Which of (theta, phi, l) are held.
    pub coords: [bool; 3],
}

impl Fix {
    /// Parses `--fix`'s list: `K` (all of via-point K) or `K:coord[+coord...]` (theta, phi, l),
    /// comma separated, e.g. `3,5:phi,7:theta+l`.
    pub fn parse_list(list: &str) -> Result<Vec<Fix>> {
        list.split(',')
            .filter(|t| !t.trim().is_empty())
            .map(|t| {
                let (k, coords) = match t.split_once(':') {
                    Some((k, c)) => (k, Some(c)),
                    None => (t, None),
                };
                let via_point = k.trim().parse::<usize>().map_err(|_| {
                    bad(
                        "fix",
                        format!("`{t}`: `{}` is not a via-point index", k.trim()),
                    )
                })?;
                let coords = match coords {
                    None => [true; 3],
                    Some(c) => {
                        Fix::coords(c.split('+')).map_err(|m| bad("fix", format!("`{t}`: {m}")))?
                    }
                };
                Ok(Fix { via_point, coords })
            })
            .collect()
    }

    /// Which of (theta, phi, l) the names say.
    pub fn coords<'a>(
        names: impl IntoIterator<Item = &'a str>,
    ) -> std::result::Result<[bool; 3], String> {
        let mut c = [false; 3];
        for name in names {
            match name.trim() {
                "theta" => c[0] = true,
                "phi" => c[1] = true,
                "l" => c[2] = true,
                other => return Err(format!("`{other}` is not theta, phi or l")),
            }
        }
        Ok(c)
    }
}

impl Default for Freedom {
    fn default() -> Self {
        Freedom {
            theta: true,
            phi: true,
            l: true,
            ends: false,
            fixed: vec![],
        }
    }
}

/// Bounds beyond the model's own (`phi in [0, PHI_MAX]`, l in the arm's reach, theta
/// increasing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// theta within `start +- theta_step` (rad), held by a penalty (see [`Bounds::theta_range`]).
    pub theta_step: Option<f64>,
    /// theta within this range too (rad), for every via-point. theta moves through its gaps,
    /// where a box on theta is not a box: its bounds enter as a penalty,
    /// `sum max(0, theta_i - hi_i)^2 + max(0, lo_i - theta_i)^2`, with the weight of the
    /// others ([`Objective::penalty`]), which grows until it vanishes under
    /// [`LimitHandling::Constraint`].
    pub theta_range: Option<(f64, f64)>,
    /// phi within `start +- phi_step` (rad).
    pub phi_step: Option<f64>,
    /// l within `start +- l_step` (m).
    pub l_step: Option<f64>,
    /// phi within this range too (rad), for every moving via-point.
    pub phi_range: Option<(f64, f64)>,
    /// l within this range too (m).
    pub l_range: Option<(f64, f64)>,
    /// The least theta gap between consecutive via-points (rad).
    pub min_gap: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            theta_step: None,
            theta_range: None,
            phi_step: None,
            l_step: None,
            phi_range: None,
            l_range: None,
            min_gap: 0.02,
        }
    }
}

/// The solver's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Samples per evaluation.
    pub samples: usize,
    /// PANOC's iteration limit per start.
    pub max_iterations: usize,
    /// PANOC's tolerance on the fixed-point residual.
    pub tolerance: f64,
    /// Perturbed starts per set besides the set itself.
    pub starts: usize,
    /// Seed of the perturbations.
    pub seed: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            samples: 1000,
            max_iterations: 100,
            // The energy and the peaks are only piecewise smooth (docs/model.md §13): a
            // tighter residual costs many iterations for digits that do not change (on the
            // paper loop 1e-6 took 495 evaluations to 7.8159 J, 1e-4 took 20 to 7.8160 J).
            tolerance: 1e-4,
            starts: 0,
            seed: 0,
        }
    }
}

/// How one set's optimisation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// PANOC's residual fell below the tolerance.
    Converged,
    /// The iteration limit came first (the best point so far is kept).
    IterationLimit,
    /// The set could not be a start: invalid, without gradients, or outside its bounds.
    InfeasibleStart(String),
}

impl Outcome {
    /// Its name in outputs.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::IterationLimit => "iteration-limit",
            Outcome::InfeasibleStart(_) => "infeasible-start",
        }
    }
}

/// One set's result.
#[derive(Clone, Debug)]
pub struct Optimized {
    /// The best via-points found (the start's where it could not move).
    pub via: ViaPoints,
    /// The objective there, and at the set as given.
    pub objective: f64,
    /// The objective of the set as given (NaN for an infeasible start).
    pub start_objective: f64,
    /// How it ended (for the best start).
    pub outcome: Outcome,
    /// PANOC iterations of the best start.
    pub iterations: usize,
    /// Evaluations (a value with its gradient is one) over all starts.
    pub evaluations: usize,
    /// Which start won (0: the set itself).
    pub start: usize,
}

/// One set's problem: its input, the arm and the objective.
struct SetProblem<'a> {
    input: &'a SetInput,
    arm: &'a Arm,
    objective: &'a Objective,
    fields: Vec<Field>,
    samples: usize,
    /// Each via-point's theta box (empty: none), held by a penalty.
    theta_box: Vec<(f64, f64)>,
}

/// Each via-point's theta box from the start and the bounds (empty where none is given), or
/// why there is none.
fn theta_box(theta: &[f64], bounds: &Bounds) -> std::result::Result<Vec<(f64, f64)>, String> {
    if bounds.theta_step.is_none() && bounds.theta_range.is_none() {
        return Ok(vec![]);
    }
    let step = bounds.theta_step.unwrap_or(f64::INFINITY);
    let (lo, hi) = bounds
        .theta_range
        .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    if step.is_nan() || step < 0.0 || lo.is_nan() || hi.is_nan() || lo > hi {
        return Err(format!(
            "the theta bounds (step {step}, range [{lo}, {hi}]) are empty"
        ));
    }
    Ok(theta
        .iter()
        .map(|&t| ((t - step).max(lo), (t + step).min(hi)))
        .collect())
}

impl SetProblem<'_> {
    /// The objective and its gradient with respect to the via-points, at `via`, with
    /// penalty weight `mu`.
    /// Returns the penalties too: the three summary ones and the theta box's.
    fn evaluate(&self, via: &ViaPoints, mu: f64) -> Result<(f64, Vec<[f64; 3]>, [f64; 4])> {
        let mut plan = Plan::with_arm(self.arm);
        let i = &self.input;
        plan.try_push(via, &i.rules, i.law, i.time)?;
        let g = grad::set_gradient(&plan, 0, self.arm, self.samples, &self.fields);
        if let crate::eval::Status::Invalid { message, .. } = &g.status {
            return Err(bad("minimize", message.clone()));
        }
        let n = via.len();
        let (mut value, mut gradient) = (0.0, vec![[0.0; 3]; n]);
        let mut add = |k: usize, w: f64| {
            value += w * g.values[k];
            for (a, b) in gradient.iter_mut().zip(&g.via[k]) {
                for c in 0..3 {
                    a[c] += w * b[c];
                }
            }
        };
        for &(field, w) in &self.objective.terms {
            add(
                self.fields
                    .iter()
                    .position(|&f| f == field)
                    .expect("listed"),
                w,
            );
        }
        let mut penalties: [f64; 4] = std::array::from_fn(|j| match j {
            3 => 0.0,
            _ => g.values[self.fields.len() - 3 + j],
        });
        if mu > 0.0 {
            for j in 0..3 {
                add(self.fields.len() - 3 + j, mu);
            }
        }
        // The theta box: squared excesses over each via-point's bounds.
        for (i, (&t, &(lo, hi))) in via.theta().iter().zip(&self.theta_box).enumerate() {
            let (over, under) = ((t - hi).max(0.0), (lo - t).max(0.0));
            penalties[3] += over * over + under * under;
            gradient[i][0] += mu * 2.0 * (over - under);
        }
        value += mu * penalties[3];
        if !value.is_finite() || gradient.iter().flatten().any(|x| !x.is_finite()) {
            return Err(bad("minimize", "the objective is not finite here".into()));
        }
        Ok((value, gradient, penalties))
    }
}

/// Optimises every set of `plan` (planned for `arm`) on all cores; a set that cannot start
/// keeps its place with [`Outcome::InfeasibleStart`].
pub fn optimize(
    plan: &Plan,
    arm: &Arm,
    objective: &Objective,
    freedom: &Freedom,
    bounds: Bounds,
    settings: Settings,
) -> Vec<Result<Optimized>> {
    let problem = (objective, freedom, bounds, settings);
    optimize_each(plan, arm, problem, |_| {})
}

/// [`optimize`], calling `done(set)` as each set finishes (from any thread: a progress bar).
pub fn optimize_each(
    plan: &Plan,
    arm: &Arm,
    (objective, freedom, bounds, settings): (&Objective, &Freedom, Bounds, Settings),
    done: impl Fn(usize) + Sync,
) -> Vec<Result<Optimized>> {
    (0..plan.len())
        .into_par_iter()
        .with_max_len(1)
        .map(|set| {
            let r = match plan.input(set) {
                Some(input) => optimize_set(
                    plan.label(set),
                    &input,
                    arm,
                    objective,
                    freedom,
                    bounds,
                    settings,
                ),
                None => Err(plan
                    .status(set)
                    .cloned()
                    .unwrap_or_else(|| bad("minimize", "the set was not planned".into()))),
            };
            done(set);
            r
        })
        .collect()
}

/// Optimises one set (`set` seeds its perturbed starts).
pub fn optimize_set(
    set: usize,
    input: &SetInput,
    arm: &Arm,
    objective: &Objective,
    freedom: &Freedom,
    bounds: Bounds,
    settings: Settings,
) -> Result<Optimized> {
    if settings.samples < 2 {
        return Err(InputError::TooFewSamples {
            value: settings.samples,
        }
        .into());
    }
    let boxes = theta_box(input.via.theta(), &bounds);
    let problem = SetProblem {
        input,
        arm,
        objective,
        fields: objective.fields(),
        samples: settings.samples,
        theta_box: boxes.clone().unwrap_or_default(),
    };
    let infeasible = |why: String| Optimized {
        via: input.via.clone(),
        objective: f64::NAN,
        start_objective: f64::NAN,
        outcome: Outcome::InfeasibleStart(why),
        iterations: 0,
        evaluations: 0,
        start: 0,
    };
    if let Some(why) = grad_refusal(input) {
        return Ok(infeasible(why.into()));
    }
    if let Err(why) = boxes {
        return Ok(infeasible(why));
    }
    let vars = match Variables::new(&input.via, arm, freedom, bounds) {
        Ok(v) => v,
        Err(why) => return Ok(infeasible(why)),
    };
    let mu0 = objective.penalty;
    let start_objective = match problem.evaluate(&input.via, mu0) {
        Ok((v, ..)) => v,
        Err(e) => return Ok(infeasible(e.to_string())),
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
        settings.seed ^ (set as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    let mut best: Option<(f64, Vec<f64>, Outcome, usize, usize)> = None;
    let mut evaluations = 0;
    for start in 0..=settings.starts {
        let mut x = vars.start();
        if start > 0 {
            vars.perturb(&mut x, &mut rng);
        }
        let (x, value, outcome, iterations, evals) = solve(&problem, &vars, x, settings);
        evaluations += evals;
        if value.is_finite() && best.as_ref().is_none_or(|b| value < b.0) {
            best = Some((value, x, outcome, iterations, start));
        }
    }
    let Some((value, x, outcome, iterations, start)) = best else {
        return Ok(Optimized {
            evaluations,
            ..infeasible("no start could be evaluated".into())
        });
    };
    let via = vars.via(&x).map_err(|e| e.in_set(set))?;
    // The objective as reported is without the penalty method's grown weight.
    let objective_value = problem
        .evaluate(&via, mu0)
        .map(|(v, ..)| v)
        .unwrap_or(value);
    Ok(Optimized {
        via,
        objective: objective_value,
        start_objective,
        outcome,
        iterations,
        evaluations,
        start,
    })
}

fn grad_refusal(input: &SetInput) -> Option<&'static str> {
    match input.time {
        crate::time::TimeLaw::TimeOptimal(_) => Some(
            "under the time-optimal law only the duration has gradients (docs/model.md §13), and \
             the objective's penalties need the others: optimise under a formula law or \
             via-times",
        ),
        _ => None,
    }
}

/// A point, the objective there and its gradient in `x`.
type Evaluated = (Vec<f64>, f64, Vec<f64>);

/// PANOC from `x` (projected first); under [`LimitHandling::Constraint`] the penalty weight
/// grows until the penalties vanish. Returns the point, its objective (at the last weight),
/// the outcome, the iterations and the evaluations.
fn solve(
    problem: &SetProblem<'_>,
    vars: &Variables,
    mut x: Vec<f64>,
    settings: Settings,
) -> (Vec<f64>, f64, Outcome, usize, usize) {
    let evaluations = std::cell::Cell::new(0usize);
    let mut mu = problem.objective.penalty;
    let rounds = match problem.objective.limits {
        LimitHandling::Penalty => 1,
        LimitHandling::Constraint => 12,
    };
    let (mut value, mut outcome, mut iterations) = (f64::NAN, Outcome::IterationLimit, 0);
    for round in 0..rounds {
        if x.is_empty() {
            value = problem
                .evaluate(&vars.via(&x).expect("the start"), mu)
                .map_or(f64::NAN, |v| v.0);
            outcome = Outcome::Converged;
            break;
        }
        // The last point's value and gradient, shared by PANOC's separate cost and gradient
        // calls (one evaluation serves both).
        let last: RefCell<Option<Evaluated>> = RefCell::new(None);
        let eval = |u: &[f64]| -> std::result::Result<(f64, Vec<f64>), SolverError> {
            if let Some((x0, v, g)) = last.borrow().as_ref() {
                if x0 == u {
                    return Ok((*v, g.clone()));
                }
            }
            evaluations.set(evaluations.get() + 1);
            let via = vars.via(u).map_err(|_| SolverError::Cost("via-points"))?;
            let (v, gp, _) = problem
                .evaluate(&via, mu)
                .map_err(|_| SolverError::Cost("evaluation"))?;
            let g = vars.gradient(&gp);
            *last.borrow_mut() = Some((u.to_vec(), v, g.clone()));
            Ok((v, g))
        };
        let cost = |u: &[f64], c: &mut f64| -> std::result::Result<(), SolverError> {
            *c = eval(u)?.0;
            Ok(())
        };
        let grad = |u: &[f64], g: &mut [f64]| -> std::result::Result<(), SolverError> {
            g.copy_from_slice(&eval(u)?.1);
            Ok(())
        };
        let constraints = vars.constraints();
        let p = Problem::new(&constraints, grad, cost);
        let mut cache = PANOCCache::new(x.len(), settings.tolerance, 10);
        let mut panoc = PANOCOptimizer::new(p, &mut cache).with_max_iter(settings.max_iterations);
        match panoc.solve(&mut x) {
            Ok(status) => {
                value = status.cost_value();
                iterations += status.iterations();
                outcome = if status.has_converged() {
                    Outcome::Converged
                } else {
                    Outcome::IterationLimit
                };
            }
            Err(_) => {
                value = eval(&x).map_or(f64::NAN, |v| v.0);
                outcome = Outcome::IterationLimit;
            }
        }
        if round + 1 < rounds {
            let pen = vars
                .via(&x)
                .ok()
                .and_then(|v| problem.evaluate(&v, mu).ok())
                .map_or([f64::INFINITY; 4], |r| r.2);
            if pen.iter().all(|&p| p <= 1e-12) {
                break;
            }
            mu = if mu > 0.0 { mu * 10.0 } else { 1.0 };
        }
    }
    (x, value, outcome, iterations, evaluations.get())
}
