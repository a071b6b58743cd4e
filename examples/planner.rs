//! A planner's loop: make candidate via-point sets, evaluate all their summaries in one call,
//! keep the best one that stays in the workspace, then evaluate its dense samples.
//!
//! `cargo run --release --example planner [-- gpu|cpu|auto]`

use gnomon::generate::Generator;
use gnomon::{eval::Sample, Arm, BackendChoice, Evaluator, Plan, RadialLaw, Rules, TimeLaw};

fn main() -> gnomon::Result<()> {
    let choice = match std::env::args().nth(1).as_deref() {
        Some("gpu") => BackendChoice::Gpu,
        Some("cpu") => BackendChoice::Cpu,
        _ => BackendChoice::Auto,
    };
    let arm = Arm::default();
    let evaluator = Evaluator::new(choice, arm)?; // device and pipelines are built once here
    println!("backend: {}", evaluator.describe());

    // 1. Candidates: 20,000 closed loops of 8 via-points inside the reach.
    let generator = Generator {
        closed: true,
        ..Generator::new(2026, 8, &arm)
    };
    let mut plan = Plan::new();
    for i in 0..20_000 {
        let via = generator.set(i)?;
        // An invalid candidate keeps its place with its error as status.
        plan.push(
            &via,
            &Rules::default(),
            RadialLaw::Phi,
            TimeLaw::RestToRest { duration: 8.0 },
        );
    }

    // 2. One call for all summaries (no per-sample data leaves the evaluator).
    let summaries = evaluator.summaries(&plan, 500)?;

    // 3. The best feasible candidate: least energy among those inside the reach.
    let (best, s) = summaries
        .iter()
        .enumerate()
        .filter(|(_, s)| s.l_in_reach && s.phi_in_range)
        .min_by(|a, b| a.1.energy.total_cmp(&b.1.energy))
        .expect("some candidate is feasible");
    println!(
        "{} of {} candidates stay in the workspace; best is set {best}: energy {:.3} J, peak |Q2| {:.3} N m, peak |Q3| {:.3} N",
        summaries.iter().filter(|s| s.l_in_reach && s.phi_in_range).count(),
        summaries.len(),
        s.energy,
        s.peak_force[1],
        s.peak_force[2]
    );

    // 4. Dense samples of the winner into a buffer the planner owns (and can reuse).
    let mut rows = vec![Sample::default(); 2000];
    evaluator
        .samples_into(&plan, &[best], 2000, &mut rows)?
        .check()?;
    let peak = rows.iter().map(|r| r.force[2].abs()).fold(0.0, f64::max);
    println!(
        "dense: {} samples, peak |Q3| {peak:.3} N at 2,000 samples",
        rows.len()
    );
    Ok(())
}
